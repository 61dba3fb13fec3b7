"""Driving agents: the Agent protocol, P-CSG, baselines, the PID controller and training (import name ``pcsg_bench.agents``)."""
