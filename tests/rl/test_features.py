"""The features extractor reads every observation key and trains end to end."""

from __future__ import annotations

import torch

from pcsg_bench.rl.env_config import RLEnvConfig
from pcsg_bench.rl.features import UrbanFeaturesExtractor
from pcsg_bench.rl.observation import ObservationAdapter


def _batch(space, n: int) -> dict[str, torch.Tensor]:
    return {k: torch.rand(n, *s.shape) for k, s in space.spaces.items()}


def test_output_size_and_gradients_reach_every_branch():
    for preset, stack in (("small", 1), ("paper", 2)):
        space = ObservationAdapter(RLEnvConfig(sensors=preset, frame_stack=stack)).observation_space
        fe = UrbanFeaturesExtractor(space, image_dim=32, vector_dim=16)
        out = fe(_batch(space, 3))
        assert out.shape == (3, fe.features_dim) == (3, 2 * 32 + 16)
        out.sum().backward()
        for name, p in fe.named_parameters():
            assert p.grad is not None and torch.isfinite(p.grad).all(), name


def test_vector_only():
    space = ObservationAdapter(RLEnvConfig(sensors=None)).observation_space
    fe = UrbanFeaturesExtractor(space)
    assert fe.features_dim == 64
    assert fe(_batch(space, 2)).shape == (2, 64)
