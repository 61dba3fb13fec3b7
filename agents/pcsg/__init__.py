"""P-CSG: penalty-based imitation learning with cross-semantics-generation fusion (import name
``pcsg_bench.agents.pcsg``): config, network, penalties and loss."""

from pcsg_bench.agents.pcsg.config import PCSGConfig
from pcsg_bench.agents.pcsg.loss import PCSGLoss
from pcsg_bench.agents.pcsg.model import PCSG
from pcsg_bench.agents.pcsg.penalties import PenaltyConfig, compute_penalties

__all__ = ["PCSG", "PCSGConfig", "PCSGLoss", "PenaltyConfig", "compute_penalties"]
