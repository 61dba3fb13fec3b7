"""The ranks of a DDP training run: torchrun's environment, the device, the process group.

A training process is one rank of a world of ``WORLD_SIZE`` processes when a launcher set
torchrun's environment variables (:data:`RANK_ENV`): ``torchrun`` itself, single- or multi-node,
or ``pcsg-bench train --ddp N`` (:mod:`pcsg_bench.agents.ddp_launch`, which sets the same
variables). Without them (or with ``WORLD_SIZE=1``) it is the only process and nothing here
opens a process group.

:func:`process_group` opens the group for the length of a run: gloo on the CPU, NCCL on CUDA,
where each rank uses ``cuda:LOCAL_RANK``. :class:`Ranks` is what the training loop knows of it:
its rank, the world size, its device, and the two collectives the loop needs once per epoch
(gather a picklable value from every rank; take rank 0's value everywhere).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

import torch
import torch.distributed as dist

__all__ = [
    "BACKENDS",
    "RANK_ENV",
    "RankEnv",
    "Ranks",
    "process_group",
    "process_rank",
    "rank_env",
    "resolve_device",
]

_T = TypeVar("_T")

#: torchrun's variables that place a process in a run (all set by torchrun and ``--ddp``).
RANK_ENV = ("RANK", "WORLD_SIZE", "LOCAL_RANK", "MASTER_ADDR", "MASTER_PORT")
#: The device of a CPU run.
CPU = torch.device("cpu")
#: The ``torch.distributed`` backend of each device type.
BACKENDS = {"cpu": "gloo", "cuda": "nccl"}


@dataclass(frozen=True)
class RankEnv:
    """A process's place in a run, as the launcher's environment gives it.

    Attributes:
        rank: Global rank, 0 .. world_size - 1 [-].
        world_size: Processes in the run, over all nodes [-].
        local_rank: Rank on this node: the GPU index under CUDA [-].
    """

    rank: int
    world_size: int
    local_rank: int


def rank_env(environ: Mapping[str, str] | None = None) -> RankEnv | None:
    """This process's :class:`RankEnv` from torchrun's variables; None when none is set.

    Raises:
        ValueError: ``WORLD_SIZE`` is set but another variable is missing or not an integer in
            range (named).
    """
    environ = os.environ if environ is None else environ
    if "WORLD_SIZE" not in environ:
        return None
    missing = [k for k in RANK_ENV if k not in environ]
    if missing:
        raise ValueError(
            f"WORLD_SIZE is set but {missing} are not: start distributed training with torchrun "
            "or pcsg-bench train --ddp N"
        )
    try:
        env = RankEnv(*(int(environ[k]) for k in ("RANK", "WORLD_SIZE", "LOCAL_RANK")))
    except ValueError as e:
        raise ValueError(f"torchrun's RANK/WORLD_SIZE/LOCAL_RANK must be integers: {e}") from e
    if not (env.world_size >= 1 and 0 <= env.rank < env.world_size and env.local_rank >= 0):
        raise ValueError(f"inconsistent torchrun environment {env}")
    return env


def process_rank() -> int:
    """This process's global rank (0 outside a distributed run): who prints and writes."""
    env = rank_env()
    return 0 if env is None else env.rank


def resolve_device(name: str, local_rank: int = 0) -> torch.device:
    """The device a rank trains on: ``cpu``, or ``cuda:LOCAL_RANK`` for ``cuda``.

    Raises:
        ValueError: CUDA is asked for but not available, or this node has no GPU
            ``local_rank``.
    """
    if name == "cpu":
        return CPU
    if name != "cuda":
        raise ValueError(f"device must be 'cpu' or 'cuda', got {name!r}")
    if not torch.cuda.is_available():
        raise ValueError(
            f"--device cuda: CUDA is not available to this torch {torch.__version__} "
            f"(built for CUDA {torch.version.cuda}); train with --device cpu"
        )
    count = torch.cuda.device_count()
    if local_rank >= count:
        raise ValueError(
            f"the rank with LOCAL_RANK {local_rank} needs cuda:{local_rank} but this node has "
            f"{count} GPU(s): start at most {count} processes per node"
        )
    torch.cuda.set_device(local_rank)
    return torch.device("cuda", local_rank)


@dataclass(frozen=True)
class Ranks:
    """What the training loop knows of the run's processes (one process: the defaults).

    Attributes:
        rank: This process's global rank [-]; rank 0 alone writes the run directory.
        world_size: Processes in the run [-].
        local_rank: Rank on this node [-].
        device: Where this rank trains.
        norm_group: Process group of the batch-norm reductions (None: the default group).
    """

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0
    device: torch.device = CPU
    norm_group: Any = None

    @property
    def is_main(self) -> bool:
        """Whether this is rank 0, which writes the run directory, logs and shows progress."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        """Whether there is more than one process (a process group is open)."""
        return self.world_size > 1

    def gather(self, value: _T) -> list[_T]:
        """``value`` of every rank, in rank order, on every rank (picklable values)."""
        if not self.distributed:
            return [value]
        values: list[Any] = [None] * self.world_size
        dist.all_gather_object(values, value)
        return values

    def sum(self, values: torch.Tensor) -> torch.Tensor:
        """The element-wise sum of ``values`` over the ranks (``values`` itself for one)."""
        if not self.distributed:
            return values
        total = values.clone()
        dist.all_reduce(total)
        return total

    def from_main(self, value: _T) -> _T:
        """Rank 0's ``value`` on every rank (so all take the same decision)."""
        if not self.distributed:
            return value
        box = [value]
        dist.broadcast_object_list(box, src=0)
        return box[0]


@contextmanager
def process_group(env: RankEnv | None, device: str) -> Iterator[Ranks]:
    """The run's :class:`Ranks`, with its process group open while the block runs.

    Args:
        env: This process's place (:func:`rank_env`); None or a world of 1 = one process,
            no group.
        device: "cpu" (gloo) or "cuda" (NCCL, ``cuda:LOCAL_RANK``).

    Raises:
        ValueError: The device is not available (:func:`resolve_device`).
    """
    dev = resolve_device(device, env.local_rank if env is not None else 0)
    if env is None or env.world_size == 1:
        yield Ranks(device=dev)
        return
    backend = BACKENDS[dev.type]
    dist.init_process_group(
        backend,
        init_method="env://",
        rank=env.rank,
        world_size=env.world_size,
        device_id=dev if dev.type == "cuda" else None,
    )
    # On the CPU the batch-norm all-reduces run in autograd, beside DDP's asynchronous
    # gradient buckets: a group of their own keeps the two streams of collectives apart.
    group = dist.new_group(backend=backend) if dev.type == "cpu" else None
    yield Ranks(env.rank, env.world_size, env.local_rank, dev, group)
    # Closed after success only: a failing rank keeps its connections until it exits, so its
    # peers fail (broken pipe) after its own error is reported, not before.
    dist.destroy_process_group()
