"""Table III's inference time: seconds per frame of a checkpoint, measured as the paper does."""

from __future__ import annotations

import time
from pathlib import Path

__all__ = ["INFERENCE_FRAMES", "WARMUP_FRAMES", "inference_seconds_per_frame"]

#: Frames averaged (the paper: "averaging the elapsed time for 100 individual frames").
INFERENCE_FRAMES = 100
#: Frames run before timing (allocations, oneDNN kernel choice).
WARMUP_FRAMES = 10


def inference_seconds_per_frame(checkpoint: str | Path) -> tuple[int, float]:
    """The network's parameter count and its mean forward time [s] of one frame.

    Batch 1, eval mode, no gradients, one torch thread (the evaluation's workers run one
    thread each), on a synthetic frame of the model's sensor preset: the network's cost, not
    the controller's or the simulation's.
    """
    import torch

    from pcsg_bench.agents.backbones import count_parameters
    from pcsg_bench.agents.checkpoint import load_checkpoint
    from pcsg_bench.agents.pcsg.synthetic import synthetic_batch

    model, config, _ = load_checkpoint(checkpoint)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        obs, _ = synthetic_batch(config.sensors, 1, torch.Generator().manual_seed(0))
        model.eval()
        with torch.no_grad():
            for _ in range(WARMUP_FRAMES):
                model(obs)
            t0 = time.perf_counter()
            for _ in range(INFERENCE_FRAMES):
                model(obs)
            seconds = (time.perf_counter() - t0) / INFERENCE_FRAMES
    finally:
        torch.set_num_threads(threads)
    return count_parameters(model), seconds
