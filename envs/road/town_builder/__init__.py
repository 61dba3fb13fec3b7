"""The parts of :func:`~pcsg_bench.envs.road.town.build_town`, one concept each: the street grid
(``layout``), road centre lines (``road_pieces``), lanes and connectors (``lane_network``),
junction control (``junction_control``) and furniture (``junction_furniture``), the walking graph
(``pedestrian_network``), the roadside (``roadside``), and 2-D helpers (``plane``)."""
