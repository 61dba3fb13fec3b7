"""Background traffic: spawning around the ego, car following, junction rules, lane changes.

Vehicles move along lanes (see :class:`pcsg_bench.envs.actors.base.BackgroundVehicle`). Each step:

1. Every road user is entered in per-lane *buckets* ordered by position: vehicles in their lane
   (both lanes while changing lanes), the ego in every lane under it, pedestrians on the road in
   every lane they stand in or will reach within 1.5 s, static obstacles once.
2. Each vehicle plans its path (current lane, next lanes, its chosen connector at the next
   junction) and takes the minimum IDM acceleration over its *virtual leaders*: the first object
   ahead on the path, a lower speed limit ahead (curves), the stop line when it must stop, and
   the start of a junction conflict zone when it must yield.
3. Junction rules decide whether a vehicle must stop or yield: signals (stop on red, on yellow
   when it can stop at <= ``yellow_decel``; permissive left turns yield to oncoming traffic),
   stop signs (full stop, then first-come first-served at all-way stops or gap acceptance at
   two-way stops), priority roads and priority to the right (gap acceptance by arrival time).
   Vehicles already in a junction yield only to vehicles that entered before them or that occupy
   a conflict zone, which gives a total order and avoids deadlocks. A vehicle does not enter when
   its exit lane has no room ("don't block the box").
4. Vehicles change lane when their next turn needs another lane, and to pass obstacles, cyclists
   and stopped vehicles on multi-lane roads, with gap acceptance in the target lane.

Vehicles are simulated within ``radius`` of the ego (spawned beyond ``spawn_min_radius`` after the
first step, removed beyond ``radius + despawn_margin``), at ``vehicle_density`` vehicles per km of
lane, so the cost per step does not grow with the town's size.
"""

from pcsg_bench.envs.actors.traffic.manager import TrafficManager
from pcsg_bench.envs.actors.traffic_config import TrafficConfig

__all__ = ["TrafficConfig", "TrafficManager"]
