"""Waypoints → [steer, throttle, brake]: the TransFuser (2021) PID controller used by P-CSG.

Lateral: the aim point is the mean of the first two predicted waypoints; the steering error is the
angle to it divided by 90° (positive = aim to the RIGHT), fed to the turn PID (1.25/0.75/0.3,
window 2 s).
Longitudinal: desired speed v̂ = 2·‖w1 − w0‖ (= ‖w1 − w0‖ / 0.5 s); brake when v̂ < 0.4 m/s or
speed / v̂ > 1.1; otherwise throttle = speed PID (5.0/0.5/1.0) on clip(v̂ − speed, 0, 0.25),
clipped to [0, 0.75]; throttle is 0 while braking.

Deviations from TransFuser's controller (``docs/agents.md`` §Controller), each a closed-loop
defect of the original at a standstill or at the brake threshold:

* No steering error while standing (speed < ``standstill_speed``) or when the aim point is closer
  than ``min_aim_distance``: a standing model predicts waypoints around the rear axle, whose angle
  is arbitrary (±150° measured), and steering locked at ±1 for a whole stop fills the turn PID's
  integral; the car then jumps out of its lane when it moves off.
* The turn PID is reset when the car moves off again, so no error from before the stop remains.
* Brake hysteresis: a brake for overspeed (speed / v̂ > ``brake_ratio``) is held until the speed is
  down to ``brake_release_ratio`` × v̂, instead of alternating brake and throttle about the threshold.

Frames: waypoints are in our ego frame (x forward, y LEFT), while the action's steer follows CARLA
(POSITIVE = RIGHT). The angle to the aim point measured clockwise from forward is
atan2(−y, x), so a point to the right (y < 0) gives a positive error and a positive steer.

Each PID keeps the last ``n`` errors in a window pre-filled with zeros (as TransFuser does, so
the integral ramps up over the first ``n`` steps): integral = mean of the window, derivative =
difference of its last two entries. The expert (:mod:`pcsg_bench.expert.autopilot`) steers and
keeps its speed with the same :class:`PIDController`.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["STEER_ERROR_SCALE", "ControllerConfig", "PIDController", "WaypointController"]

STEER_ERROR_SCALE = 90.0  # [deg] TransFuser's steering error: the angle to the aim point / 90°


class PIDController:
    """Discrete PID with a moving-window integral.

    Args:
        k_p: Proportional gain.
        k_i: Integral gain (on the window mean).
        k_d: Derivative gain (on the last difference, per step).
        n: Window length [steps].
        python_mean: Take the window mean as Python's ``sum(window) / n`` instead of
            ``numpy.mean`` (pairwise summation). Both are the mean; they differ in the last bits,
            and the expert's driving (and so every recorded dataset) was defined with the former.
    """

    def __init__(
        self,
        k_p: float = 1.0,
        k_i: float = 0.0,
        k_d: float = 0.0,
        n: int = 20,
        python_mean: bool = False,
    ) -> None:
        if n < 2:
            raise ValueError(f"PID window n must be >= 2 steps, got {n}")
        self.k_p, self.k_i, self.k_d, self.n = float(k_p), float(k_i), float(k_d), int(n)
        self.python_mean = bool(python_mean)
        self._window: deque[float] = deque([0.0] * self.n, maxlen=self.n)

    def reset(self) -> None:
        """Clear the error history (window back to zeros)."""
        self._window = deque([0.0] * self.n, maxlen=self.n)

    @property
    def integral(self) -> float:
        """Mean of the error window."""
        if self.python_mean:
            return sum(self._window) / self.n
        return float(np.mean(self._window))

    @property
    def derivative(self) -> float:
        """Last error minus the one before."""
        return self._window[-1] - self._window[-2]

    def step(self, error: float) -> float:
        """Append ``error`` and return K_P·e + K_I·mean(window) + K_D·(e_t − e_{t−1})."""
        if not math.isfinite(error):
            raise ValueError(f"PID error must be finite, got {error}")
        self._window.append(float(error))
        return self.k_p * error + self.k_i * self.integral + self.k_d * self.derivative


@dataclass(frozen=True)
class ControllerConfig:
    """TransFuser 2021 controller constants.

    Attributes:
        turn_kp: Turn PID proportional gain [-].
        turn_ki: Turn PID integral gain [-].
        turn_kd: Turn PID derivative gain [-].
        turn_n: Turn PID window [steps]: TransFuser's n = 40 at CARLA's 20 Hz is a 2 s window;
            the env steps at 10 Hz, so 20 steps keep those 2 s.
        speed_kp: Speed PID proportional gain [1/(m/s)].
        speed_ki: Speed PID integral gain [1/(m/s)].
        speed_kd: Speed PID derivative gain [1/(m/s)].
        speed_n: Speed PID window [steps] (2 s at 10 Hz, as ``turn_n``).
        waypoint_dt: Time between predicted waypoints [s]; v̂ = ‖w1 − w0‖ / dt.
        brake_speed: Brake when the desired speed is below this [m/s].
        brake_ratio: Brake when speed / desired speed exceeds this [-].
        clip_delta: Upper clip of the speed error fed to the speed PID [m/s].
        max_throttle: Throttle cap [-].
        standstill_speed: Below this speed the steering error is 0 and the car counts as
            standing (the turn PID resets when it moves off again) [m/s].
        min_aim_distance: An aim point closer than this gives no steering error [m].
        brake_release_ratio: An overspeed brake is held until speed / v̂ falls to this [-];
            ``brake_ratio`` turns it off (TransFuser's behaviour).
    """

    turn_kp: float = 1.25
    turn_ki: float = 0.75
    turn_kd: float = 0.3
    turn_n: int = 20
    speed_kp: float = 5.0
    speed_ki: float = 0.5
    speed_kd: float = 1.0
    speed_n: int = 20
    waypoint_dt: float = 0.5
    brake_speed: float = 0.4
    brake_ratio: float = 1.1
    clip_delta: float = 0.25
    max_throttle: float = 0.75
    standstill_speed: float = 0.1
    min_aim_distance: float = 0.5
    brake_release_ratio: float = 1.0

    def __post_init__(self) -> None:
        if self.turn_n < 2 or self.speed_n < 2:
            raise ValueError("ControllerConfig PID windows must be >= 2 steps")
        if not self.waypoint_dt > 0:
            raise ValueError(f"ControllerConfig.waypoint_dt must be > 0 s: {self.waypoint_dt}")
        if self.brake_speed < 0 or not self.brake_ratio > 0 or self.clip_delta < 0:
            raise ValueError("ControllerConfig brake_speed/clip_delta >= 0 and brake_ratio > 0")
        if self.standstill_speed < 0 or self.min_aim_distance < 0:
            raise ValueError("ControllerConfig standstill_speed and min_aim_distance must be >= 0")
        if not 0 < self.brake_release_ratio <= self.brake_ratio:
            raise ValueError(
                "ControllerConfig.brake_release_ratio must be in (0, brake_ratio]: "
                f"{self.brake_release_ratio}"
            )
        if not 0 <= self.max_throttle <= 1:
            raise ValueError(
                f"ControllerConfig.max_throttle must be in [0, 1]: {self.max_throttle}"
            )

    @classmethod
    def transfuser(cls) -> ControllerConfig:
        """TransFuser 2021's controller exactly: without this module's three deviations (it
        steers while standing and at any aim point, and releases an overspeed brake at once)."""
        return cls(standstill_speed=0.0, min_aim_distance=0.0, brake_release_ratio=cls.brake_ratio)

    def to_dict(self) -> dict:
        """JSON-serialisable dict."""
        return asdict(self)


class WaypointController:
    """Turns predicted waypoints into a CARLA-style action (see the module docstring).

    Args:
        config: Controller constants (TransFuser 2021 defaults).
    """

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = config or ControllerConfig()
        c = self.config
        self.turn_pid = PIDController(c.turn_kp, c.turn_ki, c.turn_kd, c.turn_n)
        self.speed_pid = PIDController(c.speed_kp, c.speed_ki, c.speed_kd, c.speed_n)
        self.last: dict[str, float] = {}
        self._standing = True
        self._overspeed_brake = False

    def reset(self) -> None:
        """Forget both PIDs' history (call at the start of every route)."""
        self.turn_pid.reset()
        self.speed_pid.reset()
        self.last = {}
        self._standing = True
        self._overspeed_brake = False

    def desired_speed(self, waypoints: np.ndarray) -> float:
        """The waypoints' desired speed v̂ = ‖w1 − w0‖ / waypoint_dt [m/s]."""
        wp = np.asarray(waypoints, dtype=np.float64)
        return float(np.linalg.norm(wp[1] - wp[0])) / self.config.waypoint_dt

    def control(
        self,
        waypoints: np.ndarray,
        speed: float,
        target_speed: float | None = None,
        min_speed: float | None = None,
    ) -> np.ndarray:
        """One control step.

        Args:
            waypoints: (T>=2, 2) predicted waypoints [m], ego frame (x forward, y left).
            speed: Current ego speed [m/s].
            target_speed: Optional cap on the desired speed [m/s] (a safety controller's);
                the desired speed becomes min(v̂, max(target_speed, 0)), so 0 brakes. None
                (default) = v̂ unchanged.
            min_speed: Optional floor on the desired speed [m/s] (a creeping rule's,
                :mod:`pcsg_bench.agents.creep`), applied before the cap. None (default) = none.

        Returns:
            float32 [steer ∈ [−1, 1] (positive = right), throttle ∈ [0, 1], brake ∈ {0, 1}].
            Diagnostics (aim angle, desired speed, brake flag) are kept in ``self.last``.

        Raises:
            ValueError: On a wrong waypoint shape or non-finite inputs.
        """
        wp = np.asarray(waypoints, dtype=np.float64)
        if wp.ndim != 2 or wp.shape[1] != 2 or wp.shape[0] < 2:
            raise ValueError(f"waypoints must have shape (T>=2, 2), got {wp.shape}")
        if not np.isfinite(wp).all() or not math.isfinite(speed):
            raise ValueError("waypoints and speed must be finite")
        c = self.config
        angle = self._steer_error(wp, speed)
        steer = float(np.clip(self.turn_pid.step(angle), -1.0, 1.0))

        desired = self.desired_speed(wp)
        if min_speed is not None:
            if not math.isfinite(min_speed):
                raise ValueError(f"min_speed must be finite, got {min_speed}")
            desired = max(desired, float(min_speed))
        if target_speed is not None:
            if not math.isfinite(target_speed):
                raise ValueError(f"target_speed must be finite, got {target_speed}")
            desired = min(desired, max(float(target_speed), 0.0))
        brake = desired < c.brake_speed or desired <= 0.0 or self._overspeed(speed / desired)
        delta = float(np.clip(desired - speed, 0.0, c.clip_delta))
        throttle = float(np.clip(self.speed_pid.step(delta), 0.0, c.max_throttle))
        if brake:
            throttle = 0.0
        self.last = {"aim_angle": angle, "desired_speed": desired, "brake": float(brake)}
        return np.array([steer, throttle, 1.0 if brake else 0.0], dtype=np.float32)

    def _steer_error(self, wp: np.ndarray, speed: float) -> float:
        """The turn PID's error: the angle to the aim point / 90°, 0 while standing or aimed short.

        Moving off after a stop resets the turn PID (see the module docstring).
        """
        c = self.config
        standing = speed < c.standstill_speed
        if self._standing and not standing:
            self.turn_pid.reset()
        self._standing = standing
        aim = 0.5 * (wp[0] + wp[1])
        if standing or math.hypot(aim[0], aim[1]) < c.min_aim_distance:
            return 0.0
        # Clockwise angle from forward: positive when the aim point is to the right (y < 0).
        return math.degrees(math.atan2(-aim[1], aim[0])) / STEER_ERROR_SCALE

    def _overspeed(self, ratio: float) -> bool:
        """Overspeed brake with hysteresis: on above ``brake_ratio``, off at ``brake_release_ratio``."""
        c = self.config
        limit = c.brake_release_ratio if self._overspeed_brake else c.brake_ratio
        self._overspeed_brake = ratio > limit
        return self._overspeed_brake
