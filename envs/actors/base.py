"""The actors of the world: background vehicles and cyclists, pedestrians, static obstacles.

Each is a highway-env road object (so highway-env's geometry helpers, polygons and ``Road``
containers work on them) extended with the state the urban traffic logic needs. Background
vehicles move along lanes: their position is the lane's centre line at ``(s, lateral)``, which keeps
them exactly in lane through curves and junctions at 10 Hz without a lateral controller.

What the rest of the world reads of them is typed by three protocols, each a subset of the next
one's implementers: :class:`Actor` (everything with a footprint: these classes, the ego and the
town's layout solids), :class:`RoadUser` (an actor with a speed: everything but the layout) and
:class:`JunctionUser` (a road user in the junctions' right-of-way order: background vehicles and
the ego).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.objects import Obstacle, RoadObject

__all__ = [
    "CYCLIST_DIMENSIONS",
    "Actor",
    "ActorKind",
    "BackgroundVehicle",
    "Dimensions",
    "JunctionUser",
    "Pedestrian",
    "RoadUser",
    "StaticObstacle",
]


class Dimensions(NamedTuple):
    """The size of an actor [m]."""

    length: float
    width: float
    height: float


CYCLIST_DIMENSIONS = Dimensions(1.8, 0.7, 1.7)  # a bicycle with its rider


class ActorKind:
    """Actor type names used in events, sensors and labels."""

    CAR = "vehicle"
    CYCLIST = "cyclist"
    PEDESTRIAN = "pedestrian"
    OBSTACLE = "static"  # cones, broken-down and parked cars: layout collisions
    LAYOUT = "layout"  # buildings, poles
    FLAT = "flat"  # flat props lying on the road (debris): seen, driven over, never touched
    EGO = "ego"


@runtime_checkable
class Actor(Protocol):
    """Anything with a footprint in the world: collisions, sensors and events read these.

    Attributes:
        actor_id: Unique id within the episode (ego = 0).
        kind: An :class:`ActorKind` name.
        position: Footprint centre (x, y) [m].
        heading: Yaw of the footprint's long side [rad].
        LENGTH: Footprint length [m] (highway-env's name).
        WIDTH: Footprint width [m].
        diagonal: Footprint diagonal [m] (bounding-circle tests).
        height: Height [m] (sensors).
    """

    actor_id: int
    kind: str
    position: np.ndarray
    heading: float
    LENGTH: float
    WIDTH: float
    diagonal: float
    height: float


@runtime_checkable
class RoadUser(Actor, Protocol):
    """An actor on the road network: vehicles, cyclists, pedestrians, the ego, static obstacles.

    Attributes:
        speed: Speed along its heading [m/s] (0 for static obstacles).
    """

    speed: float


@runtime_checkable
class JunctionUser(RoadUser, Protocol):
    """A road user in the junctions' right-of-way order: background vehicles and the ego.

    Attributes:
        stopped_since: Standing still since [s] (ties between vehicles waiting at their lines).
        stop_served_at: Time its current stop sign was served [s] (``None``: not served).
        junction_entry_time: Time it entered the junction it is in [s] (``None``: not in one).
    """

    stopped_since: float | None
    stop_served_at: float | None
    junction_entry_time: float | None


class BackgroundVehicle(IDMVehicle):
    """A car or cyclist driven by the IDM along lanes, with the urban rules of :mod:`traffic`.

    The longitudinal model is highway-env's IDM (its ``COMFORT_ACC_MAX``, ``COMFORT_ACC_MIN``,
    ``TIME_WANTED`` and ``DELTA``) evaluated on bumper-to-bumper gaps along the planned path, with
    stop lines, yielding points and pedestrians as virtual leaders.

    Args:
        actor_id: Unique id within the episode.
        kind: ``ActorKind.CAR`` or ``ActorKind.CYCLIST``.
        lane: Lane uid.
        s: Longitudinal coordinate of the centre on the lane [m].
        speed: Initial speed [m/s].
        desired_speed: Free-road speed [m/s].
        length: Length [m].
        width: Width [m].
        height: Height [m] (sensors).
        lateral: Lateral offset from the lane centre, positive left [m].
    """

    JAM_GAP = 2.0  # [m] bumper gap kept when stopped behind a vehicle
    STOP_GAP = 0.6  # [m] bumper gap kept to a stop line
    MAX_DECEL = 8.0  # [m/s2] emergency braking

    def __init__(
        self,
        actor_id: int,
        kind: str,
        lane: int,
        s: float,
        speed: float,
        desired_speed: float,
        length: float,
        width: float,
        height: float,
        lateral: float = 0.0,
    ) -> None:
        # ``road=None`` skips highway-env's full closest-lane scan; the world attaches the road.
        super().__init__(
            None, (0.0, 0.0), 0.0, speed, target_speed=desired_speed, enable_lane_change=False
        )
        self.actor_id = actor_id
        self.kind = kind
        self.LENGTH = float(length)
        self.WIDTH = float(width)
        self.diagonal = math.hypot(self.LENGTH, self.WIDTH)
        self.height = float(height)
        self.lane_uid = lane
        self.s = float(s)
        self.lateral = float(lateral)
        self.lateral_target = float(lateral)
        self.prev_lane: int | None = None  # lane being left during a lane change
        self.next_connector: int | None = None  # planned movement at the next junction
        self.junction_entry_time: float | None = None
        self.stop_served_at: float | None = None  # time the current stop sign was served
        self.stopped_since: float | None = None
        self.yellow_choice: tuple[int, int, bool] | None = None  # (junction, cycle, go)
        self.crashed_until = -1.0
        self.accel = 0.0
        self.lane_change_cooldown = 0.0
        self.static_wait_since: float | None = None  # standing behind a static obstacle since [s]
        # The lane change in progress: (lane left, target lane, lateral shift, connector before).
        self.lane_change_undo: tuple[int, int, float, int | None] | None = None
        self.ignores_rules = (
            False  # scenario vehicles: no lights, signs or yielding, blind to the ego
        )
        # A scenario's flow car (LB2.0's ActorFlow): it keeps its speed, seeing no one.
        self.constant_speed = False

    @property
    def half_length(self) -> float:
        """Half the vehicle length [m]."""
        return 0.5 * self.LENGTH

    def pose(self) -> tuple[float, float, float]:
        """World ``(x, y, heading)``."""
        return float(self.position[0]), float(self.position[1]), float(self.heading)

    def set_pose(self, x: float, y: float, heading: float) -> None:
        """Write the world pose (called by the traffic manager after each step)."""
        self.position[0] = x
        self.position[1] = y
        self.heading = heading

    def act(self, action: dict | str | None = None) -> None:
        """Store the acceleration computed by the traffic manager (highway-env's act/step split)."""
        if isinstance(action, dict) and "acceleration" in action:
            self.accel = float(action["acceleration"])
            self.action = {"steering": 0.0, "acceleration": self.accel}

    def step(self, dt: float) -> None:
        """Advance along the lane with the stored acceleration; never reverses.

        Lane transitions and the world pose are handled by the traffic manager, which knows the
        lane table; this only integrates speed and longitudinal position.
        """
        a = self.accel
        v = self.speed
        if v + a * dt < 0.0:
            # Stops within the step: cover v²/2|a| and hold, never reverse.
            ds = v * v / (2.0 * -a) if a < 0 else 0.0
            self.speed = 0.0
        else:
            ds = v * dt + 0.5 * a * dt * dt
            self.speed = v + a * dt
        self.s += ds
        self.timer += dt


class Pedestrian(RoadObject):
    """A pedestrian walking the sidewalk network and crossing at crosswalks.

    Args:
        actor_id: Unique id within the episode.
        edge: Pedestrian-network edge the walker is on.
        forward: Whether it walks from the edge's node ``a`` to ``b``.
        d: Distance walked along the edge [m].
        speed: Walking speed [m/s].
        offset: Lateral offset from the sidewalk centre line, positive left of travel [m].
    """

    LENGTH = 0.5
    WIDTH = 0.5
    HEIGHT = 1.8

    def __init__(
        self, actor_id: int, edge: int, forward: bool, d: float, speed: float, offset: float
    ) -> None:
        super().__init__(None, (0.0, 0.0), 0.0, speed)
        self.actor_id = actor_id
        self.kind = ActorKind.PEDESTRIAN
        self.height = self.HEIGHT
        self.edge = edge
        self.forward = forward
        self.d = float(d)
        self.walk_speed = float(speed)
        self.offset = float(offset)
        self.waiting = False  # waiting at a curb for the walk signal or a gap
        self.crossing = False  # on a crosswalk
        self.jaywalk: tuple[np.ndarray, np.ndarray] | None = (
            None  # scripted straight walk (scenarios)
        )
        self.down_until = -1.0  # knocked down after a collision
        self.collidable = True


class StaticObstacle(Obstacle):
    """A static obstacle: a parked car, debris, a traffic cone, a barrier.

    Args:
        actor_id: Unique id within the episode.
        position: Centre (x, y) [m].
        heading: Yaw [rad].
        length: Footprint length [m].
        width: Footprint width [m].
        height: Height [m].
        label: What it is (``"parked_car"``, ``"debris"``, ``"cone"``...).
    """

    def __init__(
        self,
        actor_id: int,
        position: tuple[float, float],
        heading: float,
        length: float,
        width: float,
        height: float,
        label: str,
    ) -> None:
        super().__init__(None, position, heading, 0.0)
        self.actor_id = actor_id
        self.kind = ActorKind.OBSTACLE
        self.label = label
        self.LENGTH = float(length)
        self.WIDTH = float(width)
        self.diagonal = math.hypot(self.LENGTH, self.WIDTH)
        self.height = float(height)
