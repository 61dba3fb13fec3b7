"""Background traffic parameters: density, car following, junction behaviour, lane changes and
spawning (every behaviour threshold of :mod:`pcsg_bench.envs.actors.traffic`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TrafficConfig"]


@dataclass(frozen=True)
class TrafficConfig:
    """Background traffic parameters.

    Attributes:
        vehicle_density: Background vehicles per km of lane within ``radius`` [1/km].
        cyclist_fraction: Fraction of background vehicles that are cyclists.
        van_fraction: Fraction of the cars that are vans or small trucks.
        radius: Vehicles are simulated within this distance of the ego [m].
        spawn_min_radius: After the first step, new vehicles appear at least this far away [m].
        despawn_margin: Vehicles beyond ``radius + despawn_margin`` are removed [m].
        car_speed_mean: Mean free-road speed of cars [m/s] (capped by the lane speed limit).
        car_speed_std: Standard deviation of the cars' free-road speed [m/s].
        car_speed_min: Slowest free-road speed drawn for a car [m/s].
        cyclist_speed_min: Slowest cyclist [m/s].
        cyclist_speed_max: Fastest cyclist [m/s].
        default_speed_limit: Speed limit of lanes that carry none [m/s].
        turn_lateral_acc: Lateral acceleration that sets the speed in curves [m/s2].
        yellow_decel: A vehicle stops for yellow if it can with at most this deceleration [m/s2].
        stop_hold: Time a vehicle stands still at a stop line before it may go [s].
        gap_margin: Extra time a yielding vehicle leaves before a priority vehicle arrives [s].
        turn_left_prob: Probability of turning left at a junction (when possible).
        turn_right_prob: Probability of turning right at a junction (when possible).
        static_pass_range: A static obstacle this close ahead in the lane makes a vehicle move to
            a free neighbour lane, however slow it is [m].
        static_patience: A vehicle standing behind a static obstacle for longer than this (no
            neighbour lane, or never a gap) is removed [s]; nothing waits behind one for ever.
        static_wait_speed: Below this speed a vehicle behind a static obstacle is waiting [m/s].
        static_wait_gap: A vehicle waits behind a static obstacle at most this far from it [m].
        lookahead_min: Shortest path planned ahead of a vehicle [m].
        lookahead_time: Path planned ahead per m/s of speed [s].
        lookahead_base: Path planned ahead on top of ``lookahead_time`` × speed [m].
        min_desired_speed: A desired speed below this makes the IDM brake [m/s].
        stop_headway: IDM time headway to a stop point (shorter than the IDM's: a crisp stop) [s].
        stopped_speed: Below this speed a vehicle stands (stop signs, waiting order) [m/s].
        creep_speed: Below this speed a road user counts as standing in yield decisions [m/s].
        junction_range: Junction rules apply within this distance of the stop line [m].
        yield_range: Away from signals, yielding is decided within this distance of the line [m].
        commit_decel: A vehicle that would need more than this to stop at the line goes [m/s2].
        stop_line_reach: A vehicle standing this close to its stop line has stopped at it [m].
        waiting_distance: Standing vehicles this close to their lines break ties by waiting
            time [m].
        yield_min_speed: Slowest speed assumed for a vehicle clearing a conflict zone [m/s].
        eta_min_speed: Slowest speed assumed for a moving road user arriving at a zone [m/s].
        start_speed: Mean speed assumed for a standing road user to reach a zone [m/s].
        start_delay: Time a standing road user takes to start [s].
        inside_eta_min_speed: Slowest speed assumed for a road user inside the junction [m/s].
        exit_margin: A junction exit has room for a vehicle's length, its jam gap and this [m].
        exit_moving_speed: A vehicle in the exit lane faster than this leaves room [m/s].
        exit_queue_speed: A vehicle on the connector slower than this queues into the exit [m/s].
        merge_reach: Vehicles on a merging connector within this of the merge are leaders [m].
        replan_distance: A pending lane change is given up this close to the stop line [m].
        replan_speed: A pending lane change is given up by a vehicle slower than this [m/s].
        lane_change_cooldown: Time between two lane changes of a vehicle [s].
        lane_change_after_junction: No lane change on the first metres after a junction [m].
        lateral_speed_max: Fastest lateral speed of a lane change [m/s].
        lateral_speed_min: Slowest lateral speed of a lane change [m/s].
        lateral_speed_gain: Lateral speed per m/s of speed [1/s].
        lane_change_yaw_speed: Below this speed a lane change slides without yawing [m/s].
        mandatory_change_room: A lane change for the next turn needs this much road left, plus
            ``mandatory_change_time`` × speed [m].
        mandatory_change_time: Road needed for that lane change per m/s of speed [s].
        static_change_room: A lane change round a static obstacle needs this much road left [m].
        pass_gap_min: Passing a slow leader needs a gap above this plus 1 s × speed [m].
        pass_gap_max: Passing is for leaders closer than this [m].
        pass_speed_ratio: Passing is for leaders slower than this fraction of the desired speed.
        pass_room: Passing needs this much road left [m].
        better_gap: A neighbour lane is better with this much more gap ahead [m].
        better_speed: A neighbour lane is better with a leader this much faster [m/s].
        merge_gap: Smallest gap accepted in the target lane of a lane change [m].
        merge_ahead_time: Gap added per m/s of closing speed on the vehicle ahead [s].
        merge_behind_time: Gap added per m/s of closing speed of the follower [s].
        merge_follower_headway: Gap added per m/s of the follower's speed [s].
        spawn_interval: Time between two spawn rounds after the first step [s].
        spawn_tries_initial: Spawn attempts per missing vehicle at reset.
        spawn_max_per_round: Missing vehicles attempted per spawn round after the first step.
        spawn_tries: Spawn attempts per attempted vehicle after the first step.
        spawn_lane_margin: Vehicles spawn at least this far from either end of a lane [m].
        spawn_queue_clearance: Vehicles spawn at least this far before a stop line (not in a
            junction queue) [m].
        spawn_ego_clearance: Vehicles spawn at least this far from the ego [m].
        spawn_vehicle_clearance: Vehicles spawn at least this far beyond another vehicle's half
            length [m].
        spawn_lookahead: Path searched for a leader when choosing a spawn speed [m].
        spawn_speed_fraction: Spawn speed as a fraction of the desired speed (free road).
        spawn_decel: Deceleration from which a spawned vehicle can stop behind its leader [m/s2].
        spawn_gap: Bumper gap it stops at behind that leader [m].
    """

    vehicle_density: float = 4.5  # ≈ 120 vehicles over town05-like's 26 km of lane (LB1.0's Town05)
    cyclist_fraction: float = 0.06
    van_fraction: float = 0.1
    radius: float = 300.0
    spawn_min_radius: float = 220.0
    despawn_margin: float = 20.0
    car_speed_mean: float = 8.5
    car_speed_std: float = 1.0
    car_speed_min: float = 3.0
    cyclist_speed_min: float = 3.5
    cyclist_speed_max: float = 5.5
    default_speed_limit: float = 20.0
    turn_lateral_acc: float = 2.5
    yellow_decel: float = 3.5
    stop_hold: float = 1.0
    gap_margin: float = 1.5
    turn_left_prob: float = 0.25
    turn_right_prob: float = 0.25
    static_pass_range: float = 40.0
    static_patience: float = 40.0
    static_wait_speed: float = 0.5
    static_wait_gap: float = 10.0
    # Car following.
    lookahead_min: float = 40.0
    lookahead_time: float = 3.5
    lookahead_base: float = 20.0
    min_desired_speed: float = 0.1
    stop_headway: float = 0.6
    # Junctions.
    stopped_speed: float = 0.1
    creep_speed: float = 0.3
    junction_range: float = 60.0
    yield_range: float = 25.0
    commit_decel: float = 6.0
    stop_line_reach: float = 3.0
    waiting_distance: float = 4.0
    yield_min_speed: float = 2.0
    eta_min_speed: float = 1.0
    start_speed: float = 2.0
    start_delay: float = 1.0
    inside_eta_min_speed: float = 0.5
    exit_margin: float = 1.0
    exit_moving_speed: float = 3.0
    exit_queue_speed: float = 1.0
    merge_reach: float = 5.0
    replan_distance: float = 15.0
    replan_speed: float = 3.0
    # Lane changes.
    lane_change_cooldown: float = 4.0
    lane_change_after_junction: float = 15.0
    lateral_speed_max: float = 1.0
    lateral_speed_min: float = 0.4
    lateral_speed_gain: float = 0.25
    lane_change_yaw_speed: float = 0.5
    mandatory_change_room: float = 20.0
    mandatory_change_time: float = 4.0
    static_change_room: float = 15.0
    pass_gap_min: float = 5.0
    pass_gap_max: float = 30.0
    pass_speed_ratio: float = 0.6
    pass_room: float = 40.0
    better_gap: float = 10.0
    better_speed: float = 1.0
    merge_gap: float = 4.0
    merge_ahead_time: float = 1.5
    merge_behind_time: float = 2.0
    merge_follower_headway: float = 0.5
    # Spawning.
    spawn_interval: float = 1.0
    spawn_tries_initial: int = 4
    spawn_max_per_round: int = 3
    spawn_tries: int = 2
    spawn_lane_margin: float = 4.0
    spawn_queue_clearance: float = 30.0
    spawn_ego_clearance: float = 15.0
    spawn_vehicle_clearance: float = 12.0
    spawn_lookahead: float = 60.0
    spawn_speed_fraction: float = 0.8
    spawn_decel: float = 3.0
    spawn_gap: float = 4.0

    def __post_init__(self) -> None:
        if self.vehicle_density < 0:
            raise ValueError("TrafficConfig.vehicle_density must be >= 0")
        if not 0.0 <= self.cyclist_fraction <= 1.0:
            raise ValueError("TrafficConfig.cyclist_fraction must be in [0, 1]")
        if not 0 < self.spawn_min_radius < self.radius:
            raise ValueError("TrafficConfig needs 0 < spawn_min_radius < radius")
        if self.car_speed_mean <= 0 or self.car_speed_std < 0:
            raise ValueError("TrafficConfig car speeds must be positive")
        if not 0 < self.cyclist_speed_min <= self.cyclist_speed_max:
            raise ValueError("TrafficConfig cyclist speeds must be positive and ordered")
        if (
            self.turn_left_prob < 0
            or self.turn_right_prob < 0
            or self.turn_left_prob + self.turn_right_prob > 1
        ):
            raise ValueError("TrafficConfig turn probabilities must be >= 0 and sum to <= 1")
        if self.static_pass_range <= 0 or self.static_patience <= 0:
            raise ValueError("TrafficConfig static_pass_range and static_patience must be > 0")
