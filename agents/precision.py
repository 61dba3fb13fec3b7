"""Which arithmetic a training run uses: ``--precision auto`` resolved for this machine.

bfloat16 autocast pays only where the hardware computes it: on a CPU with AMX or AVX-512 BF16 it
measured about 1.3× faster than float32, while on an AMD EPYC with AVX2 only (bf16 emulated) one
batch took 15 s against 1.5 s in float32. So "auto" is "bf16" on a CUDA device that supports it
and on a CPU with either instruction set, and "fp32" everywhere else.
"""

from __future__ import annotations

import torch

__all__ = ["cpu_has_native_bf16", "resolve_precision"]


def cpu_has_native_bf16() -> bool:
    """True when this CPU computes bfloat16 natively (AMX tiles or AVX-512 BF16)."""
    # torch.cpu's probes are private but present since torch 2.3; a torch without them (or a
    # CPU they do not know) gets the safe answer, float32.
    probes = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in probes)


def resolve_precision(precision: str, device: str) -> str:
    """``precision`` itself, or for "auto" the one this machine runs fastest ("bf16" or "fp32").

    Args:
        precision: "fp32", "bf16" or "auto" (``TrainConfig.precision``).
        device: "cpu" or "cuda".
    """
    if precision != "auto":
        return precision
    if device == "cuda":
        return "bf16" if torch.cuda.is_available() and torch.cuda.is_bf16_supported() else "fp32"
    return "bf16" if cpu_has_native_bf16() else "fp32"
