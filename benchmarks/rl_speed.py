"""RL training speed: PPO steps/s of ``rl train`` with ``DummyVecEnv`` and ``SubprocVecEnv``.

For each sensor setting (none, ``small``) a PPO model as ``pcsg-bench rl train`` builds it
(``pcsg_bench.rl.training``: the RL view, ``UrbanFeaturesExtractor``, the run's defaults) learns on
``--envs`` training envs; after a warm-up rollout, the best of ``--repeats`` blocks of
``--steps`` steps counts (rollouts and PPO updates together: what a run's wall time is made of).
Ratios are against ``DummyVecEnv`` measured in the same process. The last line is one JSON object.

Usage: ``python benchmarks/rl_speed.py [--envs 2] [--steps 2048] [--repeats 2]``
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

SENSORS = {"none": None, "small": "small"}
VEC_KINDS = ("dummy", "subproc")


def measure(sensors: str | None, vec: str, envs: int, steps: int, repeats: int) -> float:
    """Best-of-``repeats`` training steps/s of one configuration."""
    import torch
    from stable_baselines3.common.logger import configure

    from pcsg_bench.rl.train_config import RLTrainConfig
    from pcsg_bench.rl.training import _new_model, make_training_envs

    with tempfile.TemporaryDirectory() as out:
        config = RLTrainConfig(out=out, sensors=sensors, vec=vec, envs=envs, eval_every=0)
        torch.set_num_threads(config.threads)
        venv = make_training_envs(config, config.env_config())
        try:
            model = _new_model(config, venv)
            model.set_logger(configure(None, []))
            model.learn(config.n_steps * envs)  # warm-up: first resets, allocation
            best = 0.0
            for _ in range(repeats):
                t0 = time.perf_counter()
                model.learn(steps, reset_num_timesteps=False)
                best = max(best, steps / (time.perf_counter() - t0))
        finally:
            venv.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--steps", type=int, default=2048)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    result: dict[str, float] = {}
    for name, sensors in SENSORS.items():
        for vec in VEC_KINDS:
            result[f"steps_per_s_{name}_{vec}"] = measure(
                sensors, vec, args.envs, args.steps, args.repeats
            )
            print(f"sensors {name:5s} {vec:8s} {result[f'steps_per_s_{name}_{vec}']:7.1f} steps/s")
        ratio = result[f"steps_per_s_{name}_subproc"] / result[f"steps_per_s_{name}_dummy"]
        result[f"subproc_over_dummy_{name}"] = ratio
        print(f"sensors {name:5s} subproc / dummy = {ratio:.2f}")
    print(json.dumps({k: round(v, 3) for k, v in result.items()}))


if __name__ == "__main__":
    main()
