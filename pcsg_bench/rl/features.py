"""``UrbanFeaturesExtractor``: the SB3 features extractor of the RL observation.

One small CNN per image (``rgb``, ``lidar_bev``) and an MLP for the vector, concatenated. SB3's
default for a ``Dict`` space (``CombinedExtractor``) runs NatureCNN (8×8 stride-4 first layer
and a 3,136→512 or, at 128², 9,216→512 linear layer) per image; this one pools to a fixed
4×4 grid first, so the same network serves the ``small`` and ``paper`` presets and stays cheap
on a CPU (PPO evaluates it on every env step and every minibatch).
"""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from pcsg_bench.rl.observation import IMAGE_KEYS

__all__ = ["UrbanFeaturesExtractor"]

#: Channels of the convolutions of each image branch: a 5×5 stride-4 one (1 m cells on the
#: ``small`` BEV), then 3×3 stride-2 ones. PPO runs the branch forward and backward ten times per
#: sample on a CPU; this is ~6 M multiply-adds per ``small`` observation, a tenth of a stack of
#: four stride-2 3×3 convolutions (32-64-64-128).
CNN_CHANNELS = (16, 32, 64)
#: Side of the grid each image branch pools to before its linear layer [cells].
POOL_SIZE = 4


def _image_branch(in_channels: int, out_dim: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, c in enumerate(CNN_CHANNELS):
        kernel, stride = (5, 4) if i == 0 else (3, 2)
        layers += [nn.Conv2d(in_channels, c, kernel, stride=stride, padding=kernel // 2), nn.ReLU()]
        in_channels = c
    layers += [
        nn.AdaptiveAvgPool2d(POOL_SIZE),
        nn.Flatten(),
        nn.Linear(in_channels * POOL_SIZE * POOL_SIZE, out_dim),
        nn.ReLU(),
    ]
    return nn.Sequential(*layers)


class UrbanFeaturesExtractor(BaseFeaturesExtractor):
    """CNN per image + MLP for the vector → one feature vector.

    Args:
        observation_space: The :class:`~pcsg_bench.rl.observation.ObservationAdapter` space.
        image_dim: Output features of each image branch.
        vector_dim: Output features of the vector MLP (two layers).
    """

    def __init__(
        self, observation_space: spaces.Dict, image_dim: int = 128, vector_dim: int = 64
    ) -> None:
        images = [k for k in IMAGE_KEYS if k in observation_space.spaces]
        super().__init__(observation_space, features_dim=image_dim * len(images) + vector_dim)
        self.images = nn.ModuleDict(
            {k: _image_branch(observation_space[k].shape[0], image_dim) for k in images}
        )
        size = observation_space["vector"].shape[0]
        self.vector = nn.Sequential(
            nn.Linear(size, vector_dim), nn.ReLU(), nn.Linear(vector_dim, vector_dim), nn.ReLU()
        )

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        # SB3 has already divided the uint8 images by 255 (``normalize_images``).
        parts = [branch(observations[k]) for k, branch in self.images.items()]
        parts.append(self.vector(observations["vector"]))
        return torch.cat(parts, dim=1)
