"""Procedural towns: street grid, junction geometry and control, sidewalks, crosswalks and props.

A town is generated deterministically from a :class:`TownSpec` (a seed and parameters) by
:func:`build_town`. The street network is a jittered grid of two-way streets with 1–2 lanes per
direction closed by a ring road whose corners are curves. Every grid node on the ring's sides and
inside is a junction (T or four-way); removing some interior street segments turns four-way
junctions into T-junctions. Each junction gets one control type:

* ``signal``: traffic lights with a phase plan (green / yellow / all-red), one signal head per
  approach, pedestrian walk phases on the crosswalks parallel to the green flow;
* ``all_way_stop``: a stop sign on every approach;
* ``two_way_stop``: stop signs on the minor road only;
* ``priority``: the minor road yields to the major road (no stop);
* ``priority_right``: uncontrolled, yield to traffic from the right.

Lanes are highway-env lanes (``StraightLane``, ``CircularLane``) plus :class:`~pcsg_bench.envs.road.lanes.TurnLane` for turns,
registered in a highway-env ``RoadNetwork``. Node names: ``j{J}{arm}i`` is the stop line of arm
``arm`` of junction ``J`` (end of incoming lanes), ``j{J}{arm}o`` the start of its outgoing lanes,
``r{R}{d}p{k}`` an intermediate node of road ``R`` in direction ``d``. Lane ids on a road count
from the centre line (0 = inner lane) to the curb. Straight connectors keep every lane of their
road (lane k to lane k); a turn is one connector lane, from the curb lane (right turns) or the
inner lane (left turns) into the same side of the exit. Dual turns from lanes shared with
straight traffic would cross the neighbouring straight movement inside the junction, and the
traffic logic follows explicit lane successors (``LaneInfo.successors``), so it does not rely on
highway-env's lane ids staying constant from one edge to the next.

This module is the entry point (:func:`build_town`) and re-exports the town model. The parts,
each one concept (lowest first):

* :mod:`~pcsg_bench.envs.road.town_spec`: :class:`TownSpec`, ``CONTROL_KINDS``.
* :mod:`~pcsg_bench.envs.road.town_model`: the built :class:`Town` and its parts (lanes' roles,
  roads, junctions, arms, conflicts, crosswalks, pedestrian edges, props), the arm compass.
* :mod:`~pcsg_bench.envs.road.town_builder.layout`: the street grid, the ring and the junction positions.
* :mod:`~pcsg_bench.envs.road.town_builder.road_pieces`: straights and corner curves of a road's centre line.
* :mod:`~pcsg_bench.envs.road.town_builder.lane_network`: road lanes and junction connectors, their topology.
* :mod:`~pcsg_bench.envs.road.town_builder.junction_control`: controls, major roads, signal plans, conflicts.
* :mod:`~pcsg_bench.envs.road.town_builder.junction_furniture`: stop lines, crosswalks, stop signs, signals.
* :mod:`~pcsg_bench.envs.road.town_builder.pedestrian_network`: sidewalks and crosswalks as a walking graph.
* :mod:`~pcsg_bench.envs.road.town_builder.roadside`: sidewalk and parking polygons, buildings, poles and
  lamps, parked cars.
"""

from __future__ import annotations

import numpy as np

from pcsg_bench.envs.road.lanes import LaneTable
from pcsg_bench.envs.road.town_builder.junction_control import (
    assign_control,
    draw_controls,
    find_conflicts,
)
from pcsg_bench.envs.road.town_builder.junction_furniture import place_furniture
from pcsg_bench.envs.road.town_builder.lane_network import LaneNetwork
from pcsg_bench.envs.road.town_builder.layout import draw_grid, place_junctions
from pcsg_bench.envs.road.town_builder.pedestrian_network import build_pedestrian_network
from pcsg_bench.envs.road.town_builder.roadside import (
    place_buildings,
    place_parked_cars,
    place_poles,
    surfaces,
)

# The town model's names are importable from here, as in release 0.1 (one list: their __all__).
from pcsg_bench.envs.road.town_model import *  # noqa: F403
from pcsg_bench.envs.road.town_model import Town
from pcsg_bench.envs.road.town_model import __all__ as _model_names
from pcsg_bench.envs.road.town_spec import *  # noqa: F403
from pcsg_bench.envs.road.town_spec import TownSpec
from pcsg_bench.envs.road.town_spec import __all__ as _spec_names

__all__ = [*_model_names, *_spec_names, "build_town"]

BOUNDS_MARGIN = 40.0  # [m] added around the lanes and sidewalks to give the town's bounds


def build_town(spec: TownSpec) -> Town:
    """Build a town deterministically from its spec.

    Args:
        spec: Town parameters (the same spec always gives the same town).

    Returns:
        The built :class:`Town`.
    """
    # One generator, drawn in this order: grid, controls, signal plans, buildings, parked cars.
    rng = np.random.default_rng(spec.seed)
    grid = draw_grid(spec, rng)
    controls = draw_controls(spec, len(grid.junction_nodes()), rng)
    junctions, node_junction = place_junctions(grid, controls)
    for j in junctions:
        assign_control(j, spec, rng)
    net = LaneNetwork(spec)
    roads = net.lay_roads(grid, junctions, node_junction)
    net.lay_connectors(junctions)
    table = LaneTable(net.lanes)
    crosswalks = place_furniture(spec, junctions)
    find_conflicts(junctions, net.info, table, crosswalks)
    peds = build_pedestrian_network(spec, junctions, roads, crosswalks, net.info, table)
    buildings = place_buildings(grid, rng)
    poles = place_poles(spec, junctions, roads)
    parked = place_parked_cars(spec, roads, rng)
    sidewalks, strips = surfaces(spec, junctions, roads)
    allx = np.concatenate([table.gx, peds.nodes[:, 0]])
    ally = np.concatenate([table.gy, peds.nodes[:, 1]])
    bounds = (
        float(allx.min() - BOUNDS_MARGIN),
        float(ally.min() - BOUNDS_MARGIN),
        float(allx.max() + BOUNDS_MARGIN),
        float(ally.max() + BOUNDS_MARGIN),
    )
    return Town(
        spec=spec,
        network=net.network,
        lanes=net.lanes,
        lane_info=net.info,
        table=table,
        junctions=junctions,
        roads=roads,
        crosswalks=crosswalks,
        ped_nodes=peds.nodes,
        ped_edges=peds.edges,
        ped_adjacency=peds.adjacency,
        sidewalks=sidewalks,
        parking_strips=strips,
        buildings=buildings,
        poles=poles,
        parked_cars=parked,
        bounds=bounds,
    )
