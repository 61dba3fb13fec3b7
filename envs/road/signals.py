"""Traffic signals: phase plans of signalised junctions and pedestrian walk phases.

Every signalised junction cycles through its phases; phase ``k`` gives green to its arms for
``green[k]`` seconds, then yellow for ``yellow`` seconds, then all-red for ``all_red`` seconds. Arms
not in the phase are red. A crosswalk shows WALK during the green of a phase that does not include
its arm (the flow parallel to it), but stops early enough for a pedestrian starting at the last
moment to clear before the conflicting green (at ``PED_CLEARANCE_SPEED``). Each junction's cycle
starts at a random offset drawn from the episode's generator, so the state at time ``t`` is a
pure function of ``t`` and the offsets (deterministic, cheap to query).

A scenario may take a junction over (:meth:`SignalController.override`, as scenario_runner's
``TrafficLightManipulator`` does with ``freeze=True``): its arms then show the states it sets,
whatever the time, until :meth:`SignalController.release` resumes the cycle where it was frozen.
"""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.road.town_model import Town

__all__ = ["GREEN", "MIN_WALK", "PED_CLEARANCE_SPEED", "RED", "YELLOW", "SignalController"]

RED, YELLOW, GREEN = 0, 1, 2
PED_CLEARANCE_SPEED = 1.0  # [m/s] slow walking speed used to end the walk phase in time
MIN_WALK = 5.0  # [s] shortest walk phase (the whole green when that is shorter)
CYCLE_KEY_EPOCH = 1_000_000  # cycle keys of successive overrides lie this far apart


class SignalController:
    """Signal states of every signalised junction in a town.

    Args:
        town: The town.
        rng: The episode's generator (draws the per-junction cycle offsets).
    """

    def __init__(self, town: Town, rng: np.random.Generator) -> None:
        self.town = town
        self.offset: dict[int, float] = {}
        # Per junction: list of (start, green_end, yellow_end, phase_end, arms) in cycle time.
        self._plan: dict[int, list[tuple[float, float, float, float, tuple[str, ...]]]] = {}
        self._walk: dict[int, list[tuple[float, float]]] = {}  # crosswalk -> [(start, end)]
        # Junctions taken over by a scenario: the states set, and the cycle time frozen at.
        self._override: dict[int, dict[str, int]] = {}
        self._frozen_at: dict[int, float] = {}
        self._epoch: dict[int, int] = {}  # override changes per junction (new yellow onsets)
        self.version = 0  # bumped by every override change (sensor caches key on it)
        for j in town.junctions:
            if j.control != "signal":
                continue
            self.offset[j.id] = float(rng.uniform(0.0, j.cycle))
            plan, t = [], 0.0
            for arms, green in zip(j.phases, j.green, strict=True):
                plan.append(
                    (t, t + green, t + green + j.yellow, t + green + j.yellow + j.all_red, arms)
                )
                for name, arm in j.arms.items():
                    if name in arms:
                        continue
                    cw = town.crosswalks[arm.crosswalk]
                    clearance = cw.length / PED_CLEARANCE_SPEED
                    end = t + max(green - clearance, min(green, MIN_WALK))
                    self._walk.setdefault(cw.id, []).append((t, end))
                t += green + j.yellow + j.all_red
            self._plan[j.id] = plan

    def _local(self, junction: int, t: float) -> float:
        return (t + self.offset[junction]) % self.town.junctions[junction].cycle

    # -------------------------------------------------------------- scenario control
    def override(self, junction: int, states: dict[str, int], t: float) -> None:
        """Freeze a signalised junction's cycle and show ``states`` (arm -> state) from now on.

        Arms not in ``states`` show red. A junction already overridden keeps the cycle time it
        was first frozen at.

        Raises:
            ValueError: An unsignalised junction or an unknown state.
        """
        if junction not in self._plan:
            raise ValueError(f"junction {junction} has no signals to override")
        if any(v not in (RED, YELLOW, GREEN) for v in states.values()):
            raise ValueError(f"signal states must be RED, YELLOW or GREEN, got {states}")
        if junction not in self._override:
            self._frozen_at[junction] = self._local(junction, t)
        self._override[junction] = dict(states)
        self._epoch[junction] = self._epoch.get(junction, 0) + 1
        self.version += 1

    def release(self, junction: int, t: float) -> None:
        """End an override: the cycle goes on from the cycle time it was frozen at."""
        if junction not in self._override:
            return
        tau = self._frozen_at.pop(junction)
        del self._override[junction]
        self.offset[junction] = (tau - t) % self.town.junctions[junction].cycle
        self._epoch[junction] = self._epoch.get(junction, 0) + 1
        self.version += 1

    def overridden(self, junction: int) -> bool:
        """Whether a scenario controls this junction's signals now."""
        return junction in self._override

    # ------------------------------------------------------------------------ queries
    def state(self, junction: int, arm: str, t: float) -> int:
        """Signal state (``RED``, ``YELLOW`` or ``GREEN``) facing approach ``arm`` at time ``t``.

        While a scenario overrides the junction, the state it set (whatever ``t``).
        """
        held = self._override.get(junction)
        if held is not None:
            return held.get(arm, RED)
        tau = self._local(junction, t)
        for start, g_end, y_end, p_end, arms in self._plan[junction]:
            if start <= tau < p_end:
                if arm not in arms:
                    return RED
                if tau < g_end:
                    return GREEN
                return YELLOW if tau < y_end else RED
        return RED

    def time_to_change(self, junction: int, arm: str, t: float) -> float:
        """Seconds until the state facing ``arm`` next changes [s] (inf while overridden: a
        scenario decides)."""
        if junction in self._override:
            return float("inf")
        tau = self._local(junction, t)
        cycle = self.town.junctions[junction].cycle
        edges = []
        for start, g_end, y_end, _p_end, arms in self._plan[junction]:
            if arm in arms:
                edges += [start, g_end, y_end]
        ahead = [(e - tau) % cycle for e in edges]
        ahead = [a for a in ahead if a > 1e-9]
        return min(ahead) if ahead else cycle

    def cycle_index(self, junction: int, t: float) -> int:
        """A key of the current cycle of a junction at time ``t`` (identifies a yellow onset).

        The number of completed cycles, made unique across scenario overrides (each override
        change starts a new key, so a yellow a scenario sets is a new onset).
        """
        epoch = self._epoch.get(junction, 0) * CYCLE_KEY_EPOCH
        if junction in self._override:
            return -epoch
        return epoch + int((t + self.offset[junction]) // self.town.junctions[junction].cycle)

    def walk(self, crosswalk: int, t: float) -> bool:
        """Whether pedestrians may start crossing ``crosswalk`` at time ``t``.

        Crosswalks at unsignalised junctions have no walk signal (always ``True``; pedestrians
        there cross on gaps).
        """
        windows = self._walk.get(crosswalk)
        if windows is None:
            return True
        junction = self.town.crosswalks[crosswalk].junction
        if junction in self._override:
            return False  # the phases a scenario sets carry no walk phase
        tau = self._local(junction, t)
        return any(a <= tau < b for a, b in windows)

    def is_signalised(self, crosswalk: int) -> bool:
        """Whether a crosswalk has a walk signal."""
        return crosswalk in self._walk
