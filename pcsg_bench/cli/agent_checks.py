"""Agent × checkpoint on the command line: checked before any work or folder is made.

An agent takes ``--checkpoint`` when its constructor (class or factory function) has a
``checkpoint`` parameter, and needs one when that parameter has no default (``pcsg``,
``late_fusion``); the others (``expert``, ``random``, ...) refuse one.
"""

from __future__ import annotations

import inspect

from pcsg_bench.cli.common import CLIError

__all__ = ["check_agent"]

#: The constructor parameter that receives ``--checkpoint``.
CHECKPOINT_PARAMETER = "checkpoint"


def check_agent(spec: str, checkpoint: str | None = None, *, takes_checkpoint: bool = True) -> None:
    """Refuse an unknown agent, or one given a checkpoint it does not take or lacking one.

    With a checkpoint, the agent is built once here, so a bad checkpoint (missing files, another
    model kind) fails before any output exists.

    Args:
        spec: ``--agent``: a registered name or ``module:Class``.
        checkpoint: ``--checkpoint``, if given.
        takes_checkpoint: Whether the command has a ``--checkpoint`` flag (``drive`` has none).

    Raises:
        CLIError: A combination that cannot run (the message says what to pass instead).
        ValueError: Unknown agent, or a checkpoint the agent rejects.
        OSError: A checkpoint file that cannot be read.
    """
    from pcsg_bench.agents.pretrained import DEFAULT_CHECKPOINTS
    from pcsg_bench.agents.registry import agent_factory, make_agent

    factory = agent_factory(spec)
    parameter = _checkpoint_parameter(factory)
    if checkpoint is not None and parameter is None:
        raise CLIError(
            f"agent {spec!r} takes no checkpoint: drop --checkpoint (learned agents such as "
            "'pcsg' and 'late_fusion' take one)"
        )
    needs_one = parameter is not None and parameter.default is parameter.empty
    if checkpoint is None and needs_one and spec not in DEFAULT_CHECKPOINTS:
        if not takes_checkpoint:
            raise CLIError(
                f"agent {spec!r} needs a checkpoint, which this command does not take: use "
                f"pcsg-bench evaluate --agent {spec} --checkpoint RUN/best"
            )
        raise CLIError(f"agent {spec!r} needs --checkpoint (a checkpoint folder, e.g. RUN/best)")
    if checkpoint is not None:
        make_agent(spec, checkpoint=checkpoint)


def _checkpoint_parameter(factory) -> inspect.Parameter | None:
    """The factory's ``checkpoint`` parameter, if it names one."""
    try:
        parameters = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # a builtin or C callable: nothing to tell
        return None
    return parameters.get(CHECKPOINT_PARAMETER)
