"""Training throughput of one process against DDP processes at the same global batch.

Trains the model (``pcsg`` ``small`` by default) on a dataset for ``--epochs`` epochs without
validation, in four set-ups, all with the same global batch (``--batch-size``, split over the
processes): one process on ``--threads`` threads (all the cores); one process on one thread (the
per-core baseline); ``--processes`` gloo processes on one thread each, with synchronised batch
norm (the default: one process's maths); the same with each process's own batch-norm statistics
(``--no-sync-batch-norm``). The figure of a set-up is the ``train_samples_per_s`` of its last
epoch (the first one also pays the warm-up; under DDP it is over all processes), best of
``--rounds`` runs: on a shared VM other work only ever adds time.

Usage: ``python benchmarks/ddp_speed.py --data DATASET [--processes 2] [--batch-size 32]`` (and
any other ``pcsg-bench train`` flag; default: 2 epochs, no validation)
(a dataset: ``pcsg-bench collect --suite training --frames 600 --out DATASET --workers 2``).
Prints one line per set-up, then as its LAST line one JSON object with ``samples_per_s_<setup>``
and ``ddp_speedup`` (DDP over one process on all threads), ``ddp_speedup_per_core`` (DDP over
one process on one thread, divided by the processes) and ``ddp_local_bn_speedup`` (DDP with
per-process batch norm over one process on all threads).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from pcsg_bench.agents.train_config import TrainConfig
from pcsg_bench.agents.training import train
from pcsg_bench.cli.config_flags import add_config_arguments, config_from_args

#: The config fields each set-up sets.
SETUP_FIELDS = ("threads", "ddp", "sync_batch_norm", "resume")


def measure(config: TrainConfig, rounds: int) -> float:
    """Best last-epoch ``train_samples_per_s`` of ``rounds`` fresh runs of ``config``."""
    best = 0.0
    for _ in range(rounds):
        with tempfile.TemporaryDirectory(prefix="ddp-speed-") as tmp:
            run = TrainConfig.from_dict({**config.to_dict(), "out": str(Path(tmp) / "run")})
            train(run)
            last = (Path(run.out) / "metrics.jsonl").read_text().splitlines()[-1]
            best = max(best, float(json.loads(last)["train_samples_per_s"]))
    return best


def main() -> None:
    """Run the four set-ups and print the JSON line."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # The run's own flags (pcsg-bench train's), but those the set-ups choose.
    add_config_arguments(p, TrainConfig, exclude=(*SETUP_FIELDS, "out", "model_overrides"))
    p.set_defaults(epochs=2, val_towns=(), progress=False)
    p.add_argument("--processes", type=int, default=2, help="DDP processes")
    p.add_argument("--threads", type=int, default=2, help="threads of the one-process run")
    p.add_argument("--rounds", type=int, default=3, help="runs per set-up (best kept)")
    args = p.parse_args()
    base = config_from_args(TrainConfig, {**vars(args), "out": "unused"})
    setups = {
        f"1proc_{args.threads}threads": {"threads": args.threads},
        "1proc_1thread": {"threads": 1},
        f"{args.processes}proc_1thread": {"threads": 1, "ddp": args.processes},
        f"{args.processes}proc_1thread_local_bn": {
            "threads": 1,
            "ddp": args.processes,
            "sync_batch_norm": False,
        },
    }
    result: dict[str, float] = {}
    for name, fields in setups.items():
        config = TrainConfig.from_dict({**base.to_dict(), **fields})
        result[f"samples_per_s_{name}"] = round(measure(config, args.rounds), 2)
        print(f"{name}: {result[f'samples_per_s_{name}']:.2f} samples/s", flush=True)
    single, one, ddp, local = (result[f"samples_per_s_{name}"] for name in setups)
    result["ddp_speedup"] = round(ddp / single, 3)
    result["ddp_speedup_per_core"] = round(ddp / one / args.processes, 3)
    result["ddp_local_bn_speedup"] = round(local / single, 3)
    print(json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main()
