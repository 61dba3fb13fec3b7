"""pcsg-bench: a headless, CPU-fast closed-loop urban driving benchmark.

Importing the package registers the Gymnasium environments (``PCSGUrban-v0``).
"""

from pcsg_bench._registration import register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["__version__"]
