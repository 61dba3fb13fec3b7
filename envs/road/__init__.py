"""The road model: frames, lanes, towns (spec, model, builder parts, registry), traffic signals
and routes. :mod:`~pcsg_bench.envs.road.town` lists the town's modules."""
