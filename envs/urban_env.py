"""``PCSGUrban-v0``: closed-loop urban driving on a route, scored like the CARLA leaderboard."""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pcsg_bench.core.events import RouteStatus
from pcsg_bench.envs.criteria import CriteriaConfig, RouteCriteria
from pcsg_bench.envs.road.frame import world_to_ego
from pcsg_bench.envs.road.routes import Route, RouteOption
from pcsg_bench.envs.road.towns import get_town
from pcsg_bench.envs.scenarios import attach_scenarios
from pcsg_bench.envs.suites import get_route, get_suite
from pcsg_bench.envs.world import World, WorldConfig

__all__ = ["PCSGUrbanEnv", "ResetNeededError", "RewardConfig", "UrbanEnvConfig"]

MAX_SPEED_OBS = 40.0  # [m/s] upper bound of the speed measurement
TARGET_RANGE = 200.0  # [m] the target point is clipped to ±TARGET_RANGE
# TransFuser's route planner: goals within GOAL_REACHED of the ego are popped, looking at most
# GOAL_LOOKAHEAD route metres ahead. A goal the ego has passed (behind its rear axle, within
# GOAL_LOOKAHEAD) is popped too: a car that cuts or widens a turn by more than GOAL_REACHED would
# otherwise keep a target behind it, and a learned driver turns back to it.
GOAL_REACHED = 4.0  # [m]
GOAL_LOOKAHEAD = 50.0  # [m]
ACTION_SIZE = 3  # [steer, throttle, brake]
MAX_SEED = 2**32 - 1  # reset seeds are 0..MAX_SEED (a uint32, like most RL seeding)
RESET_OPTIONS = ("route",)  # the keys ``reset(options=...)`` understands
# numpy dtype kinds that are real numbers: signed and unsigned integers, floats (no bool, complex,
# strings, objects, dates).
REAL_DTYPE_KINDS = "iuf"


class ResetNeededError(gym.error.ResetNeeded, RuntimeError):
    """``step()`` without a running route: before the first ``reset()`` or after the route ended.

    Both a Gymnasium ``ResetNeeded`` (what ``OrderEnforcing`` raises before the first reset) and
    a ``RuntimeError`` (what the unwrapped env raised before), so either ``except`` catches it.
    """


@dataclass(frozen=True)
class RewardConfig:
    """Reward terms for RL (each reported by name in ``info["rewards"]``).

    Attributes:
        progress: Reward per metre of route completed [1/m].
        collisions_pedestrian: Reward for a pedestrian collision.
        collisions_vehicle: Reward for a vehicle (or cyclist) collision.
        collisions_layout: Reward for a collision with a static object.
        red_light: Reward for running a red light.
        stop_infraction: Reward for running a stop sign.
        outside_route_lanes: Reward per metre driven off-road or against the traffic [1/m].
        route_failure: Reward when the route ends in deviation, blocked or timeout.
        completion: Reward when the route is completed.
    """

    progress: float = 0.1
    collisions_pedestrian: float = -10.0
    collisions_vehicle: float = -8.0
    collisions_layout: float = -7.0
    red_light: float = -6.0
    stop_infraction: float = -4.0
    outside_route_lanes: float = -0.1
    route_failure: float = -10.0
    completion: float = 10.0


@dataclass(frozen=True)
class UrbanEnvConfig:
    """Everything that defines a ``PCSGUrban-v0`` episode (the ``gym.make`` keyword arguments).

    Attributes:
        suite: Route suite name (``training``, ``smoke``, ``town05-long-like``, ...) or the
            path of a suite file (``heldout.json``, see :mod:`pcsg_bench.envs.suites.files`).
        route: Route index or id in the suite; ``None`` draws one per reset from the reset seed.
        town: Only draw routes of this town (``None``: all towns of the suite).
        vehicle_density: Background vehicles per km of lane around the ego (``None``: the
            suite's background, else the world's default).
        pedestrian_density: Pedestrians per km of sidewalk around the ego (``None``: the
            suite's background, else the world's default).
        sensors: Sensor preset for camera and LiDAR observations (``None``: measurements only).
        render_mode: ``None`` or ``"rgb_array"`` (an OpenCV top-down debug view).
        world: Advanced world parameters (traffic, pedestrians, ego limits).
        criteria: Leaderboard criteria constants (LB1.0 defaults).
        reward: Reward terms.
    """

    suite: str = "training"
    route: int | str | None = None
    town: str | None = None
    vehicle_density: float | None = None
    pedestrian_density: float | None = None
    sensors: str | None = None
    render_mode: str | None = None
    world: WorldConfig = field(default_factory=WorldConfig)
    criteria: CriteriaConfig = field(default_factory=CriteriaConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        suite = get_suite(self.suite)  # raises with the valid names
        if self.route is not None:
            suite.spec(self.route)  # raises with the valid ids
        if self.town is not None:
            get_town_names = suite.towns
            if self.town not in get_town_names:
                raise ValueError(
                    f"suite {self.suite!r} has no routes in town {self.town!r}; its towns: {get_town_names}"
                )
        for name in ("vehicle_density", "pedestrian_density"):
            value = getattr(self, name)
            if value is not None and (not math.isfinite(value) or value < 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {self.render_mode!r}")
        if self.sensors is not None:
            from pcsg_bench.envs.sensors import get_sensor_preset

            get_sensor_preset(self.sensors)

    def world_config(self) -> WorldConfig:
        """The world parameters: the suite's background, then the density arguments, applied."""
        w = self.world
        background = get_suite(self.suite).background
        vehicles = _first(self.vehicle_density, background.vehicle_density)
        pedestrians = _first(self.pedestrian_density, background.pedestrian_density)
        if vehicles is not None:
            w = replace(w, traffic=replace(w.traffic, vehicle_density=vehicles))
        if pedestrians is not None:
            w = replace(w, pedestrians=replace(w.pedestrians, density=pedestrians))
        return w


class PCSGUrbanEnv(gym.Env):
    """Closed-loop urban driving along a route, with CARLA leaderboard criteria.

    ## Description

    The ego car must follow a route (a CARLA-style list of sparse goals with road options)
    through a procedural town with traffic lights, stop signs, priority rules, background
    vehicles and cyclists (IDM car following, junction right-of-way, lane changes) and
    pedestrians (sidewalks, crosswalks with walk phases). Every infraction the CARLA leaderboard
    1.0 scores is detected: collisions (pedestrian, vehicle, layout), red lights, stop signs,
    off-road driving, route deviation, getting blocked and timeouts. One episode is one route.
    The world runs at 10 Hz; the ego integrates at 20 Hz.

    ## Action Space

    ``Box([-1, 0, 0], [1, 1, 1], float32)``: ``[steer, throttle, brake]`` with CARLA
    ``VehicleControl`` semantics (steer > 0 turns right). An action is a numpy array of shape
    exactly ``(3,)`` with a real dtype (integer or float) or a list/tuple of 3 real numbers;
    anything else (another shape such as ``(1, 3)``, strings, bools, complex numbers, object
    arrays) and NaN or infinite values raise ``ValueError``. Out-of-range values are clipped to
    the box. Limits: 40° front-wheel angle, 3.5 m/s² full-throttle acceleration (fading to 0 at
    25 m/s), 8 m/s² full braking, no reverse.

    ## Observation Space

    ``Dict`` with:

    * ``measurements``: ``Box((4,), float32)``: speed [m/s], last steer, last throttle, last brake;
    * ``target_point``: ``Box((2,), float32)``: the next sparse route goal in the ego frame
      (x forward, y left, origin at the rear axle) [m], clipped to ±200 m;
    * ``command``: ``Discrete(6)``: the goal's road option: 0 left, 1 right, 2 straight,
      3 lane-follow, 4 change-left, 5 change-right;
    * with ``sensors=...``: ``rgb`` (front camera) and ``lidar_bev`` (LiDAR pseudo-image).

    ## Rewards

    ``progress`` × metres of route completed, plus a negative reward per infraction (collision
    by type, red light, stop sign), per metre driven off-road or against the traffic, and at a
    failed end (deviation, blocked, timeout); a bonus on completion. ``info["rewards"]`` names
    every term; they sum to the reward. The leaderboard scores (driving score, route
    completion, infraction penalty) are in ``info``.

    ## Starting State

    The ego stands still at the route's start, heading along its lane. Background vehicles and
    pedestrians fill the area around it; signal cycles start at random offsets.

    ## Episode End

    ``terminated`` when the route is completed (RC > 99 % and within 10 m of the goal), the ego
    deviated from the route (>= 30 m away, or too long >= 15 m away) or got blocked (< 0.1 m/s for
    180 s). ``truncated`` when the route times out (0.8 s/m × route length + 5 s). Collisions,
    red lights, stop signs and off-road driving do not end the episode. After the end,
    ``step()`` raises :class:`ResetNeededError` until ``reset()`` (nothing is paid after the end).

    ## Arguments

    ``gym.make("PCSGUrban-v0", suite="training", route=None, town=None, vehicle_density=None,
    pedestrian_density=None, sensors=None, render_mode=None, world=..., criteria=..., reward=...)``;
    see :class:`UrbanEnvConfig`. ``reset(seed=...)`` seeds the route draw and the world: the same
    seed and actions give the same observations, rewards and events. Seeds are integers
    0..2**32-1 (or ``None``); ``options`` may hold only ``"route"``; anything else raises
    ``ValueError`` and leaves the env as it was.

    ## Version History

    * v0: initial release (benchmark version 1).
    * v0, benchmark version 2 (the env id is the public name and stays): solids are solid (the
      ego is stopped by what it drives into and gets blocked), red lights and stop signs are
      checked over the whole approach, off-road is measured along route progress, traffic gets
      round static obstacles; see ``CHANGELOG.md`` and
      :mod:`pcsg_bench.core.benchmark_version`.
    * v0, benchmark version 3: the evaluation and training suites run as leaderboard 1.0 ran
      TransFuser's Town05 routes (LB1.0's scenario classes, placement and background: no
      pedestrians, 6.91 vehicles per km of lane); suites carry their background.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, **kwargs: Any) -> None:
        valid = {f.name for f in fields(UrbanEnvConfig)}
        unknown = sorted(set(kwargs) - valid)
        if unknown:
            raise TypeError(f"unknown PCSGUrban-v0 argument(s) {unknown}; valid: {sorted(valid)}")
        self.config = UrbanEnvConfig(**kwargs)
        self.render_mode = self.config.render_mode
        self.suite = get_suite(self.config.suite)
        if self.config.route is not None:
            self._route_ids = [self.suite.spec(self.config.route).route_id]
        else:
            self._route_ids = [
                r.route_id for r in self.suite.routes if self.config.town in (None, r.town)
            ]
        self.action_space = spaces.Box(
            low=np.array([-1.0, 0.0, 0.0], dtype=np.float32),
            high=np.array([1.0, 1.0, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        obs = {
            "measurements": spaces.Box(
                low=np.array([0.0, -1.0, 0.0, 0.0], dtype=np.float32),
                high=np.array([MAX_SPEED_OBS, 1.0, 1.0, 1.0], dtype=np.float32),
                dtype=np.float32,
            ),
            "target_point": spaces.Box(-TARGET_RANGE, TARGET_RANGE, shape=(2,), dtype=np.float32),
            "command": spaces.Discrete(len(RouteOption)),
        }
        self.sensor_suite = None
        if self.config.sensors is not None:
            from pcsg_bench.envs.sensors.suite import SensorSuite

            self.sensor_suite = SensorSuite(self.config.sensors)
            obs.update(self.sensor_suite.observation_spaces())
        self.observation_space = spaces.Dict(obs)
        self.world: World | None = None
        self.route: Route | None = None
        self.criteria: RouteCriteria | None = None
        self._goal = 0

    # ------------------------------------------------------------------------ episode
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Start a route. ``options={"route": id_or_index}`` picks one explicitly.

        Raises:
            ValueError: A seed that is not an integer in 0..2**32-1, options that are not a
                dict of known keys, or an unknown route; the env is left as it was.
        """
        seed = _checked_seed(seed)
        route_id = self._option_route_id(options)  # checked before anything changes
        super().reset(seed=seed)
        if route_id is None:
            route_id = self._route_ids[int(self.np_random.integers(len(self._route_ids)))]
        self.route = get_route(self.suite, route_id)
        town = get_town(self.route.town)
        world_seed = int(self.np_random.integers(2**31 - 1))
        self.world = World(town, self.config.world_config(), seed=world_seed)
        self.world.spawn_ego(self.route.lanes[0], self.route.spans[0][0])
        self._setup_scenarios()
        self.world.populate()
        criteria = self.config.criteria
        if self.suite.leaderboard == "2.0":  # the suite's rules win over the env's
            criteria = replace(criteria, rules="lb2")
        self.criteria = RouteCriteria(self.route, self.world, criteria)
        self._goal = 0
        self._prev_completion_m = 0.0
        obs = self._observation()
        return obs, self._info([], {k: 0.0 for k in self._reward_names()})

    def fork(self) -> PCSGUrbanEnv:
        """An independent copy of the running episode, without sensors (e.g. for the expert to
        drive ahead from this exact state: ``pcsg_bench.expert.labeller``); see :meth:`fork_with`.
        """
        return self.fork_with()[0]

    def fork_with(self, *attached: Any) -> tuple[PCSGUrbanEnv, tuple[Any, ...]]:
        """:meth:`fork`, copying ``attached`` objects along: a privileged agent bound to this env
        comes back bound to the fork (its state copied as it stands).

        Stepping the fork never changes this env: everything that changes during an episode is
        copied. What never does is shared: the town (its lanes, junctions and pedestrian
        network, cached per town by ``get_town``), the tables the world, the traffic and the
        pedestrians derive from it at reset (the static layout and its grid, the junction-arm
        index, the walkers' path tables), the route, the suite and the spaces. The fork observes no
        sensors (measurements, target point and command only), so a step costs what a step of
        a sensorless env costs. Its random generators continue where this env's stand, so the
        fork's future equals this env's under the same actions.

        Raises:
            ResetNeededError: Before the first reset.
        """
        if self.world is None:
            raise ResetNeededError("fork() needs a running episode: call reset() first")
        world = self.world
        static: list[Any] = [world.town, *vars(world.town).values(), world.road.network]
        static += [self.route, self.suite, self.spec, self.observation_space, self.action_space]
        static += [world.pedestrians.cum, world.pedestrians.cw_lanes, world.pedestrians.edge_len]
        static += [world.layout, world._layout_grid, world._arm_index]  # built once per world
        memo: dict[int, Any] = {id(o): o for o in static}
        memo[id(self.sensor_suite)] = None  # the fork renders nothing
        fork, copies = copy.deepcopy((self, attached), memo)
        return fork, copies

    def _setup_scenarios(self) -> None:
        """Attach the route's scenarios to the world (see :mod:`pcsg_bench.envs.scenarios`)."""
        if self.route.scenarios:
            attach_scenarios(self.world, self.route)

    def _option_route_id(self, options: Mapping | None) -> str | None:
        """The route id ``options`` asks for (``None``: draw one), validated."""
        if options is None:
            return None
        if not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict or None, got {type(options).__name__}")
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=repr)
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: {list(RESET_OPTIONS)}")
        if "route" not in options:
            return None
        route = options["route"]
        if isinstance(route, np.integer):  # an index drawn with numpy is still an index
            route = int(route)
        return self.suite.spec(route).route_id

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        """Apply ``action`` for one 0.1 s world step.

        Raises:
            ResetNeededError: Before ``reset()`` or after the route ended.
            ValueError: An action that is not 3 finite real numbers (see the class docs).
        """
        if self.world is None:
            raise ResetNeededError("call reset() before step()")
        if self.criteria.done:  # the route ended: nothing more until reset()
            raise ResetNeededError(f"call reset() first: the route ended ({self.criteria.status})")
        control = self._validate_action(action)
        self.world.step(control)
        events = self.criteria.update()
        rewards = self._rewards(events)
        status = self.criteria.status
        terminated = status in (RouteStatus.COMPLETED, RouteStatus.DEVIATED, RouteStatus.BLOCKED)
        truncated = status == RouteStatus.TIMEOUT
        obs = self._observation()
        info = self._info(events, rewards)
        return obs, float(sum(rewards.values())), terminated, truncated, info

    @staticmethod
    def _validate_action(action: Any) -> tuple[float, float, float]:
        """``action`` as a clipped ``(steer, throttle, brake)``; a ValueError names what is wrong."""
        a = _action_array(action)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or infinite values: {a.tolist()}")
        return (
            float(np.clip(a[0], -1.0, 1.0)),
            float(np.clip(a[1], 0.0, 1.0)),
            float(np.clip(a[2], 0.0, 1.0)),
        )

    # -------------------------------------------------------------------- observation
    def _target(self) -> tuple[np.ndarray, int]:
        """Next sparse goal (TransFuser's route planner: pop goals within 4 m, look ≤ 50 m ahead;
        also pop a passed goal, see GOAL_LOOKAHEAD)."""
        route = self.route
        sparse = route.sparse
        ego = self.world.ego
        ex, ey = ego.position
        best, travelled = self._goal, 0.0
        for k in range(self._goal + 1, len(sparse)):
            travelled += float(np.hypot(*(sparse[k] - sparse[k - 1])))
            if travelled > GOAL_LOOKAHEAD:
                break
            if math.hypot(sparse[k][0] - ex, sparse[k][1] - ey) <= GOAL_REACHED:
                best = k
        self._goal = min(best, max(len(sparse) - 2, 0))
        axle, forward = ego.rear_axle, (math.cos(ego.heading), math.sin(ego.heading))
        while self._goal < len(sparse) - 2:
            dx, dy = sparse[self._goal + 1] - axle
            if dx * forward[0] + dy * forward[1] >= 0 or math.hypot(dx, dy) > GOAL_LOOKAHEAD:
                break
            self._goal += 1
        k = min(self._goal + 1, len(sparse) - 1)
        return sparse[k], int(route.sparse_option[k])

    def _observation(self) -> dict:
        ego = self.world.ego
        goal, command = self._target()
        tp = world_to_ego(goal[None, :], ego.rear_axle, ego.heading)[0]
        steer, throttle, brake = ego.control
        obs = {
            "measurements": np.array(
                [min(ego.speed, MAX_SPEED_OBS), steer, throttle, brake], dtype=np.float32
            ),
            "target_point": np.clip(tp, -TARGET_RANGE, TARGET_RANGE).astype(np.float32),
            "command": command,
        }
        if self.sensor_suite is not None:
            obs.update(self.sensor_suite.observe(self.world))
        return obs

    # ------------------------------------------------------------------------ rewards
    def _reward_names(self) -> list[str]:
        return [
            "progress",
            "collisions_pedestrian",
            "collisions_vehicle",
            "collisions_layout",
            "red_light",
            "stop_infraction",
            "outside_route_lanes",
            "route_failure",
            "completion",
        ]

    def _rewards(self, events: list[dict]) -> dict[str, float]:
        cfg = self.config.reward
        r = {k: 0.0 for k in self._reward_names()}
        done_m = self.criteria.route_completion_m
        r["progress"] = cfg.progress * (done_m - self._prev_completion_m)
        self._prev_completion_m = done_m
        for ev in events:
            kind = ev["type"]
            if kind in (
                "collisions_pedestrian",
                "collisions_vehicle",
                "collisions_layout",
                "red_light",
                "stop_infraction",
            ):
                r[kind] += getattr(cfg, kind)
            elif kind in ("route_dev", "vehicle_blocked", "route_timeout"):
                r["route_failure"] += cfg.route_failure
        if self.criteria.off_road:
            r["outside_route_lanes"] = (
                cfg.outside_route_lanes * self.world.ego.speed * self.world.dt
            )
        if self.criteria.status == RouteStatus.COMPLETED:
            r["completion"] = cfg.completion
        return r

    def _info(self, events: list[dict], rewards: dict[str, float]) -> dict:
        summary = self.criteria.summary()
        return {
            "events": events,
            "rewards": rewards,
            "route_id": self.route.route_id,
            "town": self.route.town,
            "time": self.world.time,
            "speed": self.world.ego.speed,
            **summary,
        }

    # ---------------------------------------------------------------------- rendering
    def labels(self, extra: bool = False) -> dict[str, np.ndarray]:
        """The privileged labels of the current frame (``docs/contracts.md`` §Labels), computed on demand.

        ``seg_front``, ``seg_topdown``, ``traffic_light``, ``stop_sign`` and ``stop_line``, and
        with ``extra`` also ``depth``, ``boxes``, ``density_map`` and ``is_junction``; see
        :meth:`pcsg_bench.envs.sensors.suite.SensorSuite.labels`.

        Raises:
            RuntimeError: Without sensors (``sensors=None``) or before ``reset()``.
        """
        if self.sensor_suite is None:
            raise RuntimeError(
                "labels() needs sensors: build the env with sensors='paper' or 'small'"
            )
        if self.world is None:
            raise RuntimeError("call reset() before labels()")
        return self.sensor_suite.labels(self.world, self.criteria, extra=extra)

    def render(self) -> np.ndarray | None:
        """The debug view (``render_mode="rgb_array"``, RGB uint8): the heading-up top-down map
        with route and actors; with sensors, the camera and LiDAR BEV panels beside it."""
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        from pcsg_bench.envs.render import render_debug

        return render_debug(self.world, self.route, self.sensor_suite)

    def close(self) -> None:
        self.world = None


def _first(*values: float | None) -> float | None:
    """The first value that is not ``None``."""
    return next((v for v in values if v is not None), None)


def _is_real_number(x: Any) -> bool:
    """A real scalar (int, float, numpy integer or float), not a bool."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _action_array(action: Any) -> np.ndarray:
    """``action`` as a float64 array of shape (3,), refusing every other shape and dtype."""
    if isinstance(action, (list, tuple)):
        if len(action) != ACTION_SIZE:
            raise ValueError(
                f"action must have 3 components [steer, throttle, brake], got {len(action)}"
            )
        for i, x in enumerate(action):
            if not _is_real_number(x):
                raise ValueError(f"action[{i}] must be a real number, got {type(x).__name__} {x!r}")
        try:
            return np.array([float(x) for x in action], dtype=np.float64)
        except OverflowError as exc:  # a Python int beyond float range
            raise ValueError(f"action contains a number too large for a float: {exc}") from None
    a = action if isinstance(action, np.ndarray) else np.asarray(action)
    if a.dtype.kind not in REAL_DTYPE_KINDS:
        kind = type(action).__name__ if a.ndim == 0 else f"an array of dtype {a.dtype}"
        raise ValueError(f"action must hold real numbers (int or float), got {kind}")
    if a.shape != (ACTION_SIZE,):
        raise ValueError(
            f"action must have 3 components [steer, throttle, brake] (shape (3,)), got shape {a.shape}"
        )
    return a.astype(np.float64)


def _checked_seed(seed: Any) -> int | None:
    """``seed`` as a Python int in 0..MAX_SEED (or ``None``); a ValueError otherwise."""
    if seed is None:
        return None
    if not isinstance(seed, numbers.Integral) or isinstance(seed, (bool, np.bool_)):
        raise ValueError(
            f"reset seed must be an integer 0..{MAX_SEED} or None, got {type(seed).__name__} {seed!r}"
        )
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"reset seed must be in 0..{MAX_SEED}, got {seed}")
    return int(seed)
