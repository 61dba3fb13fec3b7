"""The ego vehicle: a kinematic bicycle driven by CARLA-style ``[steer, throttle, brake]``.

The ego is a highway-env ``Vehicle`` whose dynamics are replaced by a rear-axle kinematic bicycle
with a Lincoln MKZ's dimensions (CARLA's leaderboard ego) and documented limits:

* steering: ``steer`` in [-1, 1] maps linearly to a front-wheel angle of up to
  ``max_wheel_angle`` (positive steer turns right, as CARLA);
* longitudinal: ``throttle`` gives up to ``max_accel`` at standstill, fading linearly to zero at
  ``top_speed``; ``brake`` gives up to ``max_brake`` deceleration; rolling resistance and drag
  slow a coasting car. Both pedals may be pressed: the accelerations add.
* speed is floored at 0 (no reverse gear in the action space), so hard braking never makes the
  car roll backwards.

The state is integrated with ``substeps`` Euler steps per env step (20 Hz at the default 10 Hz env
step, like CARLA's leaderboard). ``position`` is the centre of the footprint (highway-env's
convention, used for collisions); :attr:`EgoVehicle.rear_axle` is the ego-frame origin.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from highway_env.vehicle.kinematics import Vehicle

from pcsg_bench.envs.actors.base import ActorKind
from pcsg_bench.envs.road.frame import wheel_angle_from_steer

__all__ = ["EgoSpec", "EgoVehicle"]


@dataclass(frozen=True)
class EgoSpec:
    """Ego vehicle dimensions and limits.

    Attributes:
        length: Footprint length [m] (Lincoln MKZ 2017).
        width: Footprint width [m].
        height: Height [m].
        wheelbase: Distance between the axles [m].
        rear_axle_offset: Distance from the footprint centre back to the rear axle [m].
        max_wheel_angle_deg: Front-wheel angle at full steer [deg].
        max_accel: Acceleration at full throttle from standstill [m/s2].
        top_speed: Speed at which full throttle no longer accelerates [m/s].
        max_brake: Deceleration at full brake [m/s2].
        rolling_resistance: Constant deceleration while moving [m/s2].
        drag: Quadratic drag coefficient [1/m] (deceleration = drag * v²).
        substeps: Integration steps per env step.
    """

    length: float = 4.9
    width: float = 2.1
    height: float = 1.5
    wheelbase: float = 2.85
    rear_axle_offset: float = 1.4
    max_wheel_angle_deg: float = 40.0
    max_accel: float = 3.5
    top_speed: float = 25.0
    max_brake: float = 8.0
    rolling_resistance: float = 0.1
    drag: float = 0.0006
    substeps: int = 2

    def __post_init__(self) -> None:
        for name in (
            "length",
            "width",
            "height",
            "wheelbase",
            "max_accel",
            "top_speed",
            "max_brake",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"EgoSpec.{name} must be positive")
        if not 0 < self.max_wheel_angle_deg < 80:
            raise ValueError("EgoSpec.max_wheel_angle_deg must be in (0, 80)")
        if not 0 <= self.rear_axle_offset < self.length / 2:
            raise ValueError("EgoSpec.rear_axle_offset must lie within the rear half of the car")
        if self.substeps < 1:
            raise ValueError("EgoSpec.substeps must be >= 1")
        if self.rolling_resistance < 0 or self.drag < 0:
            raise ValueError("EgoSpec resistances must be >= 0")

    def to_dict(self) -> dict:
        """JSON-serialisable form."""
        return asdict(self)


class EgoVehicle(Vehicle):
    """The ego car (highway-env ``Vehicle`` with CARLA-style controls).

    Args:
        spec: Dimensions and limits.
        position: Footprint centre (x, y) [m].
        heading: Yaw [rad].
        speed: Initial speed [m/s].
    """

    def __init__(
        self, spec: EgoSpec, position: tuple[float, float], heading: float, speed: float = 0.0
    ) -> None:
        # ``road=None`` skips highway-env's full closest-lane scan; the world attaches the road.
        super().__init__(None, position, heading, speed)
        self.spec = spec
        self.LENGTH = spec.length
        self.WIDTH = spec.width
        self.diagonal = math.hypot(spec.length, spec.width)
        self.height = spec.height
        self.actor_id = 0
        self.kind = ActorKind.EGO
        self.control = (0.0, 0.0, 0.0)  # last applied [steer, throttle, brake]
        self.accel = 0.0
        self.yaw_rate = 0.0
        self.odometer = 0.0
        self.stopped_since: float | None = None  # standing still since [s] (for right-of-way ties)
        # The ego is a JunctionUser outside the background traffic's reservation order: it never
        # holds a served stop sign or an entry time there (traffic yields to it by position).
        self.stop_served_at: float | None = None
        self.junction_entry_time: float | None = None

    @property
    def rear_axle(self) -> tuple[float, float]:
        """World position of the rear-axle centre (the ego-frame origin) [m]."""
        d = self.spec.rear_axle_offset
        return (
            float(self.position[0] - d * math.cos(self.heading)),
            float(self.position[1] - d * math.sin(self.heading)),
        )

    def apply_control(self, steer: float, throttle: float, brake: float) -> None:
        """Set the controls used by the next :meth:`step` (already validated and clipped)."""
        self.control = (float(steer), float(throttle), float(brake))
        self.action = {
            "steering": wheel_angle_from_steer(steer, math.radians(self.spec.max_wheel_angle_deg)),
            "acceleration": self.longitudinal_accel(self.speed),
        }

    def longitudinal_accel(self, speed: float) -> float:
        """Acceleration [m/s2] the current pedals give at ``speed``."""
        spec = self.spec
        _, throttle, brake = self.control
        drive = throttle * spec.max_accel * max(0.0, 1.0 - speed / spec.top_speed)
        resist = (spec.rolling_resistance + spec.drag * speed * speed) if speed > 0 else 0.0
        return drive - brake * spec.max_brake - resist

    def step(self, dt: float) -> None:
        """Integrate the rear-axle kinematic bicycle for ``dt`` seconds in ``substeps`` steps."""
        spec = self.spec
        n = spec.substeps
        h = dt / n
        delta = self.action["steering"]
        tan_delta = math.tan(delta)
        d = spec.rear_axle_offset
        rx, ry = self.rear_axle
        yaw = self.heading
        v = self.speed
        dist = 0.0
        for _ in range(n):
            a = self.longitudinal_accel(v)
            v_next = v + a * h
            if v_next < 0.0:
                # Stops within the sub-step: cover v²/2|a|, never reverse.
                travel = v * v / (2.0 * -a) if a < 0 else 0.0
                v_next = 0.0
            else:
                travel = 0.5 * (v + v_next) * h
            rx += travel * math.cos(yaw)
            ry += travel * math.sin(yaw)
            yaw += travel * tan_delta / spec.wheelbase
            dist += travel
            v = v_next
        self.yaw_rate = (yaw - self.heading) / dt
        self.accel = (v - self.speed) / dt
        self.heading = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        self.speed = v
        self.odometer += dist
        self.position[0] = rx + d * math.cos(self.heading)
        self.position[1] = ry + d * math.sin(self.heading)
