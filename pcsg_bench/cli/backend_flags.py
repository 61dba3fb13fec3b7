"""``--backend local|ray`` and ``--ray-address`` of ``collect`` and ``evaluate``.

The flags come from the commands' configs (``CollectConfig`` / ``EvalConfig``); this module
holds what the two commands share about them: the flag definitions and the check, made before
any work, that the ray backend can be used here.
"""

from __future__ import annotations

from pcsg_bench.cli.common import CLIError
from pcsg_bench.cli.config_flags import Flag
from pcsg_bench.core.parallel import BACKENDS, import_ray

__all__ = ["BACKEND_FLAGS", "check_backend"]

#: How the backend fields differ on the command line.
BACKEND_FLAGS = {"backend": Flag(choices=BACKENDS)}


def check_backend(backend: str) -> None:
    """Refuse ``--backend ray`` where Ray is not installed (the message says how to install it).

    Raises:
        CLIError: The ray backend without Ray.
    """
    if backend == "ray":
        try:
            import_ray()
        except ImportError as e:
            raise CLIError(str(e)) from None
