"""Driving agents: the Agent protocol, P-CSG, baselines, the PID controller and training (import name ``pcsg_bench.agents``).

``pcsg_bench.agents.load_pretrained("pcsg-small")`` returns the shipped trained P-CSG agent
(:mod:`pcsg_bench.agents.pretrained`); importing this package does not import torch.
"""

from pcsg_bench.agents.pretrained import load_pretrained

__all__ = ["load_pretrained"]
