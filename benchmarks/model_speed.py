"""Size and CPU speed of every trainable model kind at the ``paper`` and ``small`` presets.

Inference: batch 1, ``torch.set_num_threads(1)``, eval mode, ``no_grad``, full forward (all heads),
median over repeats after warm-up. Training: 2 threads, forward + full loss + backward + AdamW
step on synthetic batches that hold every label the model's loss reads (``docs/contracts.md``),
samples/s from the median step time. Each figure is the best of ``--rounds`` such medians: on a
shared VM the same measurement varies by ±25 % within minutes, and that variation only ever adds
time (other work taking the cores), so the best round is the model's own cost (``timeit``'s
advice). The paper presets are measured with few iterations (they are slow on a CPU).

Usage: ``python benchmarks/model_speed.py [--models pcsg transfuser] [--presets small]``.
Prints one line per model and preset, then as its LAST line one JSON object with
``params_<model>_<preset>``, ``infer_ms_<model>_<preset>`` and
``train_samples_per_s_<model>_<preset>`` for each one measured.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable

import torch
from torch import nn

from pcsg_bench.agents.backbones import count_parameters
from pcsg_bench.agents.model_config import MODEL_PRESETS, ModelConfig
from pcsg_bench.agents.model_kinds import MODEL_KINDS
from pcsg_bench.agents.pcsg.synthetic import synthetic_batch
from pcsg_bench.agents.precision import cpu_has_native_bf16, resolve_precision
from pcsg_bench.agents.train_config import PRECISIONS
from pcsg_bench.agents.training import precision_forward
from pcsg_bench.dataset.schema import EXTRA_LABELS


def _batch(config: ModelConfig, batch_size: int, gen: torch.Generator) -> tuple[dict, dict]:
    extra = any(k in EXTRA_LABELS for k in config.label_features())
    return synthetic_batch(config.sensors, batch_size, gen, extra_labels=extra)


def measure_inference(model: nn.Module, config: ModelConfig, warmup: int, repeats: int) -> float:
    """Median forward time [ms] at batch 1 on one thread."""
    torch.set_num_threads(1)
    obs, _ = _batch(config, 1, torch.Generator().manual_seed(0))
    model.eval()
    times = []
    with torch.no_grad():
        for i in range(warmup + repeats):
            t0 = time.perf_counter()
            model(obs)
            if i >= warmup:
                times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def measure_training(
    model: nn.Module,
    config: ModelConfig,
    loss_fn: Callable,
    batch_size: int,
    warmup: int,
    repeats: int,
    precision: str = "fp32",
) -> float:
    """Training throughput [samples/s] on two threads (alternating two synthetic batches).

    The forward pass runs as ``pcsg-bench train --precision`` runs it.
    """
    torch.set_num_threads(2)
    gen = torch.Generator().manual_seed(1)
    batches = [_batch(config, batch_size, gen) for _ in range(2)]
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    model.train()
    times = []
    for i in range(warmup + repeats):
        obs, labels = batches[i % len(batches)]
        t0 = time.perf_counter()
        total, _ = loss_fn(precision_forward(model, obs, precision), labels)
        opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        if i >= warmup:
            times.append(time.perf_counter() - t0)
    return batch_size / statistics.median(times)


def main() -> None:
    """Run the measurements and print the JSON line."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=list(MODEL_KINDS), choices=list(MODEL_KINDS))
    p.add_argument("--presets", nargs="+", default=["paper", "small"], choices=MODEL_PRESETS)
    p.add_argument("--small-train-batch", type=int, default=32, help="samples per step")
    p.add_argument("--paper-train-batch", type=int, default=4, help="samples per step")
    p.add_argument("--small-repeats", type=int, default=50, help="timed inference runs")
    p.add_argument("--paper-repeats", type=int, default=3, help="timed inference runs")
    p.add_argument("--rounds", type=int, default=3, help="measurements per figure (best kept)")
    p.add_argument(
        "--precision",
        default="fp32",
        choices=PRECISIONS,
        help="training forward arithmetic (auto: bf16 only where the CPU has it natively)",
    )
    args = p.parse_args()
    args.precision = resolve_precision(args.precision, "cpu")
    print(f"precision: {args.precision} (native bf16 on this CPU: {cpu_has_native_bf16()})")
    result: dict[str, float | int | str] = {"precision": args.precision}
    for kind_name in args.models:
        kind = MODEL_KINDS[kind_name]
        for preset in args.presets:
            torch.manual_seed(0)
            config = kind.config_cls.preset(preset)
            model = kind.model_cls(config)
            loss_fn = kind.loss_cls(config)
            if preset == "paper":  # one round of few iterations: minutes per step on a CPU
                rounds, repeats, infer_warmup = 1, args.paper_repeats, 1
                batch, warmup, steps = args.paper_train_batch, 1, 2
            else:
                rounds, repeats, infer_warmup = max(1, args.rounds), args.small_repeats, 10
                batch, warmup, steps = args.small_train_batch, 3, 8
            infer = min(
                measure_inference(model, config, infer_warmup, repeats) for _ in range(rounds)
            )
            train = max(
                measure_training(model, config, loss_fn, batch, warmup, steps, args.precision)
                for _ in range(rounds)
            )
            key = f"{kind_name}_{preset}"
            params = count_parameters(model)
            result[f"params_{key}"] = params
            result[f"infer_ms_{key}"] = round(infer, 2)
            result[f"train_samples_per_s_{key}"] = round(train, 1)
            print(
                f"{kind.title} {preset}: {params / 1e6:.2f} M params, inference {infer:.2f} "
                f"ms/frame (batch 1, 1 thread), training {train:.1f} samples/s (2 threads, "
                f"batch {batch}, {args.precision})",
                flush=True,
            )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
