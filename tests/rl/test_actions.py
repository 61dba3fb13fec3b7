"""The RL action: [steer, accel] never presses throttle and brake together."""

from __future__ import annotations

import numpy as np
import pytest

from pcsg_bench.rl.actions import ActionAdapter
from pcsg_bench.rl.env_config import RLEnvConfig


@pytest.mark.parametrize(
    ("action", "expected"),
    [
        ([0.3, 0.6], [0.3, 0.6, 0.0]),
        ([-0.2, -0.4], [-0.2, 0.0, 0.4]),
        ([0.0, 0.0], [0.0, 0.0, 0.0]),
        ([2.0, -3.0], [1.0, 0.0, 1.0]),  # clipped to the box first
    ],
)
def test_accel_maps_the_sign_to_throttle_or_brake(action, expected):
    out = ActionAdapter(RLEnvConfig(action="accel"))(np.array(action))
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-7)


def test_raw_passes_the_env_action_through_clipped():
    adapter = ActionAdapter(RLEnvConfig(action="raw"))
    assert adapter.action_space.shape == (3,)
    np.testing.assert_allclose(adapter([0.5, 1.5, -1.0]), [0.5, 1.0, 0.0])
