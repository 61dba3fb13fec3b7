"""The expert's driving parameters: speeds, stops, gaps, forecasts and passing (every behaviour
threshold of :mod:`pcsg_bench.expert.autopilot`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["ExpertConfig"]


@dataclass(frozen=True)
class ExpertConfig:
    """Expert driving parameters.

    Attributes:
        cruise_speed: Target speed on straight roads [m/s].
        junction_speed: Target speed inside junctions [m/s].
        approach_speed: Target speed on the last ``approach_range`` metres before a junction
            [m/s]: LB1.0's walkers (DynamicObjectCrossing) step out at junction corners, a few
            metres ahead, and only a slow car stops for them.
        approach_range: Route metres before a junction's stop line where ``approach_speed``
            holds [m].
        turn_lateral_acc: Lateral acceleration that sets curve speeds [m/s2].
        comfort_decel: Deceleration used to plan stops [m/s2].
        stop_margin: Front bumper to stop line when stopped [m].
        stop_hold: Standing time at a stop sign before going [s].
        near_target: Look-ahead of the steering aim point [m] (TransFuser: ~4 m).
        far_target: Look-ahead added per m/s of speed to the aim point [s].
        min_gap: Bumper gap kept to a stopped leader [m].
        time_gap: Time gap kept to a moving leader [s].
        corridor_margin: Lateral margin added to both half-widths in the route corridor [m].
        forecast_road: Forecast horizon away from junctions [s].
        forecast_junction: Forecast horizon within 30 m of a junction [s].
        conflict_window: Safety margin around the ego's occupancy time of a point [s].
        yellow_decel: Stop for yellow when possible with at most this deceleration [m/s2]
            (LB1.0's manipulated lights show yellow for 2 s from 10 m before the junction: a
            car that goes on then must clear the line in 2 s, which a turning car does not).
        flicker_hold: A green less than this after a yellow the ego was stopping for does not
            end the stop [s] (LB1.0's overlapping light manipulations flick yellow back to
            green for a moment, then red).
        obey_lights: Stop for red and yellow lights.
        obey_stops: Serve stop signs.
        yield_to_traffic: Yield to forecast conflicts (crossing traffic, pedestrians).
        violation_rate: Probability of ignoring a light or a stop sign at a junction.
        seed: Seed of the expert's own generator (violations).
        pid_window: Integral window of the steering and speed PIDs [s] (TransFuser's 2 s).
        curvature_window: Dense points the route curvature is averaged over.
        curve_lookahead: Curve speeds are checked over the braking distance plus this [m].
        curve_margin: A curve's speed is reached this far before it [m].
        stop_reached: A stop point closer than this ahead (or passed) means standing still [m].
        hazard_min_speed: A constraint flags its hazard when it allows less than the larger of
            this and the speed, plus ``hazard_margin`` [m/s].
        hazard_margin: Speed margin of the hazard flags [m/s].
        follow_gain: Speed change per metre of gap error to a leader [1/s].
        stop_target: A target speed below this means stopping [m/s].
        hold_speed: Stopping below this speed holds the full brake [m/s].
        brake_margin: The expert brakes when faster than its target by more than this [m/s].
        brake_base: Brake applied at the target speed.
        brake_gain: Brake added per m/s above the target speed [1/(m/s)].
        clip_delta: Upper clip of the speed error fed to the speed PID [m/s].
        max_throttle: Throttle cap.
        junction_range: Lights and stop signs are handled from this far before their line [m].
        line_passed: Lights and stop signs are handled until the front is this far past it [m].
        light_tail: A standing ego answers to its light until this far behind its rear has
            crossed the line [m] (LB1.0's red-light test checks that tail).
        stopped_speed: Below this speed the ego stands at a stop sign [m/s].
        stop_sign_reach: A stop sign is served standing within ``stop_margin`` plus this of
            its line [m].
        lane_change_range: A lane change of the route waits for a gap from this far before it [m].
        corridor_min: Shortest route corridor checked for road users [m].
        corridor_time: Corridor added per m/s of speed [s].
        corridor_base: Corridor on top of ``corridor_time`` × speed [m].
        vehicle_search_margin: Vehicles are searched this much farther than the corridor [m].
        junction_near: The junction forecast horizon applies from this far before a stop line [m].
        junction_near_after: It applies until the front is this far past the line, and inside
            the junction [m].
        forecast_step: Time step of the forecasts [s].
        leader_margin: Lateral margin added to the corridor for leaders [m].
        yield_min_speed: Road users slower than this are not forecast (they are not coming) [m/s].
        conflict_min_speed: Slowest ego speed assumed for its occupancy times [m/s].
        pass_range: Static obstacles this far ahead in the route lane are passed [m].
        pass_clearance: The ego returns once its rear is this far past them [m].
        lane_gap: Smallest gap accepted in a parallel lane [m].
        lane_gap_ahead_time: Gap added per m/s of closing speed on a vehicle ahead [s].
        lane_gap_behind_time: Gap added per m/s of closing speed of a vehicle behind [s].
    """

    cruise_speed: float = 7.0
    junction_speed: float = 4.5
    approach_speed: float = 4.5
    approach_range: float = 15.0
    turn_lateral_acc: float = 2.0
    comfort_decel: float = 2.5
    stop_margin: float = 1.5
    stop_hold: float = 0.5
    near_target: float = 4.0
    far_target: float = 0.4
    min_gap: float = 3.0
    time_gap: float = 1.2
    corridor_margin: float = 0.4
    forecast_road: float = 2.0
    forecast_junction: float = 4.0
    conflict_window: float = 1.0
    yellow_decel: float = 5.0
    flicker_hold: float = 1.5
    obey_lights: bool = True
    obey_stops: bool = True
    yield_to_traffic: bool = True
    violation_rate: float = 0.0
    seed: int = 0
    # Control loops.
    pid_window: float = 2.0
    curvature_window: int = 5
    curve_lookahead: float = 10.0
    curve_margin: float = 2.0
    stop_reached: float = 0.5
    hazard_min_speed: float = 0.5
    hazard_margin: float = 0.5
    follow_gain: float = 0.5
    stop_target: float = 0.05
    hold_speed: float = 0.3
    brake_margin: float = 0.3
    brake_base: float = 0.15
    brake_gain: float = 0.25
    clip_delta: float = 0.25
    max_throttle: float = 0.75
    # Junctions and lane changes.
    junction_range: float = 60.0
    line_passed: float = 0.5
    light_tail: float = 1.0
    stopped_speed: float = 0.05
    stop_sign_reach: float = 3.0
    lane_change_range: float = 25.0
    # Road users.
    corridor_min: float = 40.0
    corridor_time: float = 4.0
    corridor_base: float = 20.0
    vehicle_search_margin: float = 10.0
    junction_near: float = 30.0
    junction_near_after: float = 5.0
    forecast_step: float = 0.25
    leader_margin: float = 0.15
    yield_min_speed: float = 0.2
    conflict_min_speed: float = 1.5
    # Passing static obstacles.
    pass_range: float = 30.0
    pass_clearance: float = 6.0
    lane_gap: float = 6.0
    lane_gap_ahead_time: float = 1.5
    lane_gap_behind_time: float = 2.5

    def __post_init__(self) -> None:
        for name in (
            "cruise_speed",
            "junction_speed",
            "approach_speed",
            "turn_lateral_acc",
            "comfort_decel",
            "near_target",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"ExpertConfig.{name} must be positive")
        if not 0.0 <= self.violation_rate <= 1.0:
            raise ValueError("ExpertConfig.violation_rate must be in [0, 1]")
        if self.forecast_road <= 0 or self.forecast_junction <= 0:
            raise ValueError("ExpertConfig forecast horizons must be positive")

    def to_dict(self) -> dict:
        """JSON-serialisable form."""
        return asdict(self)
