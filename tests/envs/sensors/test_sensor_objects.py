"""The object labels: ``boxes``, ``density_map`` and ``is_junction`` on tiny, exactly placed scenes."""

import math

import numpy as np
import pytest

from pcsg_bench.envs.actors.base import CYCLIST_DIMENSIONS, ActorKind
from pcsg_bench.envs.road.frame import world_to_ego
from pcsg_bench.envs.sensors.objects import (
    BOX_COMPONENTS,
    DENSITY_CHANNELS,
    MAX_BOXES,
    box_label,
    density_label,
    gather_objects,
    junction_label,
    wrap_angle,
)
from pcsg_bench.envs.sensors.scene import (
    NUM_BANDS,
    SEG_OBJECT,
    SolidKind,
    SolidRow,
    Solids,
    gather_frame,
)
from pcsg_bench.envs.sensors.suite import SensorSuite
from tests.conftest import center_junction
from tests.envs.sensors.sensor_scenes import APPROACH_LANE, add_box, quiet_world, to_world

X, Y, LENGTH, WIDTH, YAW, SPEED, CLASS = range(len(BOX_COMPONENTS))


def place_pedestrian(world, x, y, heading_rel, speed):
    """A scripted pedestrian at ego-frame (x, y), walking at ``heading_rel`` from the ego's heading."""
    h = world.ego.heading + heading_rel
    start = to_world(world, x, y)
    end = (start[0] + 10 * math.cos(h), start[1] + 10 * math.sin(h))
    return world.pedestrians.spawn_scripted(start, end, speed)


def test_boxes_of_a_vehicle_a_pedestrian_a_cyclist_and_an_obstacle():
    world = quiet_world("signal", ego_s=20.0)
    ego = world.ego
    car = world.traffic.new_vehicle(APPROACH_LANE, 40.0, speed=6.5)
    place_pedestrian(world, 8.0, -4.0, math.pi / 2, 1.3)
    # A scenario cyclist: a scripted walker turned into a bike (as VehicleTurningRoute does).
    bike = place_pedestrian(world, 25.0, 6.0, -3.0, 4.0)
    bike.kind = ActorKind.CYCLIST
    bike.LENGTH, bike.WIDTH, bike.height = CYCLIST_DIMENSIONS
    add_box(world, 5.0, 3.0, 1.0, 0.8, 0.6, "debris")
    # Outside the window: behind the ego, too far left, beyond 32 m.
    add_box(world, -3.0, 0.0, 1.0, 1.0, 1.0, "debris")
    add_box(world, 10.0, 16.5, 1.0, 1.0, 1.0, "debris")
    add_box(world, 32.5, 0.0, 1.0, 1.0, 1.0, "debris")
    boxes = SensorSuite("small").labels(world, extra=True)["boxes"]
    assert boxes.dtype == np.float32 and boxes.shape == (MAX_BOXES, 7)
    car_xy = world_to_ego(np.array(car.position), ego.rear_axle, ego.heading)
    # Nearest first: debris (5.8 m), pedestrian (8.9 m), car (21.4 m), cyclist (25.7 m).
    expected = [
        [5.0, 3.0, 1.0, 0.8, 0.0, 0.0, 3],
        [8.0, -4.0, 0.5, 0.5, math.pi / 2, 1.3, 2],
        [car_xy[0], car_xy[1], car.LENGTH, car.WIDTH, 0.0, 6.5, 0],
        [25.0, 6.0, *CYCLIST_DIMENSIONS[:2], -3.0, 4.0, 1],
    ]
    np.testing.assert_allclose(boxes[:4], expected, atol=1e-5)
    assert car_xy[0] == pytest.approx(20.0 + ego.spec.rear_axle_offset)
    assert np.isnan(boxes[4:]).all()  # no more objects: NaN rows


def test_boxes_yaw_is_relative_and_wrapped():
    world = quiet_world("signal", ego_s=20.0)
    for k, rel in enumerate((math.pi, -math.pi + 0.25, 3 * math.pi / 2)):
        place_pedestrian(world, 6.0 + 3 * k, 0.0, rel, 1.0)
    boxes = SensorSuite("small").labels(world, extra=True)["boxes"]
    np.testing.assert_allclose(boxes[:3, YAW], [math.pi, -math.pi + 0.25, -math.pi / 2], atol=1e-5)
    assert np.all(boxes[:3, YAW] > -math.pi) and np.all(boxes[:3, YAW] <= np.float32(math.pi))
    assert wrap_angle(-math.pi) == pytest.approx(math.pi) and wrap_angle(7.0) == pytest.approx(
        7.0 - 2 * math.pi
    )


def test_more_than_max_boxes_keeps_the_nearest():
    world = quiet_world("signal", ego_s=20.0)
    # 40 cones on a grid ahead, at distances 1..40 m off to the left (a sidewalk full of cones).
    for k in range(40):
        add_box(world, 2.0 + 0.7 * k, 5.0 + (k % 3) * 3.0, 0.3, 0.3, 0.5, "cone")
    boxes = SensorSuite("small").labels(world, extra=True)["boxes"]
    assert not np.isnan(boxes).any()  # all 32 rows hold cones
    dist = np.hypot(boxes[:, X], boxes[:, Y])
    assert np.all(np.diff(dist) >= 0)
    xs = np.array([2.0 + 0.7 * k for k in range(40)])
    ys = np.array([5.0 + (k % 3) * 3.0 for k in range(40)])
    inside = (xs <= 32.0) & (ys <= 16.0)
    nearest = np.sort(np.hypot(xs, ys)[inside])[:MAX_BOXES]
    np.testing.assert_allclose(dist, nearest, atol=1e-4)
    assert np.all(boxes[:, CLASS] == 3) and np.all(boxes[:, SPEED] == 0)


def test_parked_cars_are_static_objects():
    world = quiet_world("signal", ego_s=20.0)
    frame = gather_frame(world)
    wx, wy = to_world(world, 12.0, -3.0)
    parked = SolidRow(
        wx,
        wy,
        world.ego.heading + math.pi,
        2.3,
        0.95,
        1.5,
        SolidKind.PARKED_CAR,
        SEG_OBJECT,
        (0.3, 0.8, 1.3),
        tuple(np.zeros(3) for _ in range(NUM_BANDS)),
        3_000_000,
    )
    local = Solids.concat([Solids.from_rows([parked]), frame.dynamic]).to_ego(
        frame.origin, frame.yaw
    )
    objects = gather_objects(frame, local, 32.0, 16.0)
    boxes = box_label(objects, 32.0)
    np.testing.assert_allclose(boxes[0], [12.0, -3.0, 4.6, 1.9, math.pi, 0.0, 3], atol=1e-5)
    assert np.isnan(boxes[1:]).all()


def test_density_map_cells_and_offsets():
    world = quiet_world("signal", ego_s=20.0)
    place_pedestrian(world, 8.3, -3.6, math.pi / 2, 1.2)
    # Two objects in the cell x in [12, 13), y in [2, 3): the one nearer its centre wins.
    add_box(world, 12.45, 2.6, 0.4, 0.4, 0.5, "cone")
    add_box(world, 12.05, 2.95, 0.4, 0.4, 0.5, "cone")
    # Outside the 20 m x ±10 m window (but inside the boxes' window).
    add_box(world, 21.0, 0.0, 1.0, 1.0, 1.0, "debris")
    add_box(world, 5.0, 10.5, 1.0, 1.0, 1.0, "debris")
    lab = SensorSuite("paper").labels(world, extra=True)
    dm = lab["density_map"]
    assert dm.dtype == np.float32 and dm.shape == (20, 20, len(DENSITY_CHANNELS))
    occupied = np.argwhere(dm[..., 0] > 0)
    # Row 0 is x in [19, 20) (row = 19 - floor(x)); column 0 is y in [9, 10) (col = 9 - floor(y)).
    assert sorted(map(tuple, occupied)) == [(7, 7), (11, 13)]
    np.testing.assert_allclose(
        dm[11, 13], [1.0, 8.3 - 8.5, -3.6 - (-3.5), math.pi / 2, 0.5, 0.5, 1.2], atol=1e-5
    )
    np.testing.assert_allclose(dm[7, 7], [1.0, 12.45 - 12.5, 2.6 - 2.5, 0, 0.4, 0.4, 0], atol=1e-5)
    empty = np.ones((20, 20), bool)
    empty[7, 7] = empty[11, 13] = False
    assert np.all(dm[empty] == 0)
    # The same object list as the boxes: both cones and the pedestrian are boxes too.
    assert np.isfinite(lab["boxes"][:, 0]).sum() == 5
    # density_label reads only the list: an empty one gives an empty map.
    empty_list = gather_objects(gather_frame(quiet_world()), Solids.empty(), 32.0, 16.0)
    assert not density_label(empty_list).any()


def test_is_junction_inside_a_junction_and_on_a_road():
    world = quiet_world("signal", ego_s=20.0)
    assert world.town.lane_info[APPROACH_LANE].kind == "road"
    assert junction_label(world) == 0
    assert SensorSuite("small").labels(world, extra=True)["is_junction"] == 0
    junction = center_junction(world.town)
    connector = junction.connectors[0]
    assert world.town.lane_info[connector].kind == "connector"
    world.spawn_ego(connector, 0.5 * world.town.table.length[connector])
    lab = SensorSuite("small").labels(world, extra=True)
    assert lab["is_junction"].dtype == np.uint8 and lab["is_junction"].shape == ()
    assert lab["is_junction"] == 1
    # Just before the stop line (its centre 1 m short of the junction square) it is 0 again.
    approach = quiet_world("signal", ego_s=81.0 - 1.0 - 0.5 * world.ego.LENGTH)
    assert junction_label(approach) == 0


def test_without_extra_the_labels_are_the_old_ones():
    world = quiet_world("signal", ego_s=20.0)
    suite = SensorSuite("small")
    base = suite.labels(world)
    extra = suite.labels(world, extra=True)
    assert set(extra) - set(base) == {"depth", "boxes", "density_map", "is_junction"}
    for key in base:
        assert np.array_equal(base[key], extra[key], equal_nan=True), key
