"""The static scene: the town's props as solids, in the order and with the ids sensors rely on."""

import numpy as np

from pcsg_bench.envs.road.town_model import (
    BUILDING_ID_BASE,
    PARKED_CAR_HEIGHT,
    PARKED_CAR_ID_BASE,
    POLE_ID_BASE,
)
from pcsg_bench.envs.sensors.scene import SolidKind, StaticScene
from tests.conftest import tiny_town


def test_static_solids_are_the_buildings_poles_and_parked_cars_in_order():
    town = tiny_town("signal")
    solids = StaticScene(town, ground_px_per_m=1.0).solids
    b, p, c = town.buildings, town.poles, town.parked_cars
    assert len(b) and len(p)
    assert len(solids) == len(b) + len(p) + len(c)
    nb, np_ = len(b), len(p)
    assert (solids.kind[:nb] == SolidKind.BUILDING).all()
    assert (solids.kind[nb : nb + np_] == SolidKind.POLE).all()
    assert (solids.kind[nb + np_ :] == SolidKind.PARKED_CAR).all()
    np.testing.assert_array_equal(solids.x[:nb], b.cx)
    np.testing.assert_array_equal(solids.height[:nb], b.height)
    np.testing.assert_array_equal(solids.half_length[nb : nb + np_], p.radius)
    np.testing.assert_array_equal(solids.half_width[nb : nb + np_], p.radius)
    np.testing.assert_array_equal(solids.ident[:nb], BUILDING_ID_BASE + np.arange(nb))
    np.testing.assert_array_equal(solids.ident[nb : nb + np_], POLE_ID_BASE + np.arange(np_))
    assert (solids.ident[nb + np_ :] >= PARKED_CAR_ID_BASE).all()
    assert (solids.height[nb + np_ :] == PARKED_CAR_HEIGHT).all()
    # Every building's bands rise from the ground to below its roof.
    assert (np.diff(solids.band_z[:nb], axis=1) > 0).all()
    assert (solids.band_z[:nb, -1] < b.height).all()
