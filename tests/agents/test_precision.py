"""``--precision auto``: bf16 only where the hardware computes it natively."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from pcsg_bench.agents.precision import cpu_has_native_bf16, resolve_precision


def test_explicit_precisions_pass_through() -> None:
    for p in ("fp32", "bf16"):
        assert resolve_precision(p, "cpu") == p


@pytest.mark.parametrize(
    ("amx", "avx512_bf16", "expected"),
    [
        (False, False, "fp32"),
        (True, False, "bf16"),
        (False, True, "bf16"),
    ],
)
def test_auto_on_the_cpu_follows_its_instruction_sets(
    monkeypatch: pytest.MonkeyPatch, amx: bool, avx512_bf16: bool, expected: str
) -> None:
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: amx, raising=False)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16, raising=False)
    assert resolve_precision("auto", "cpu") == expected


def test_auto_reads_this_machine() -> None:
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():  # Linux: the kernel's flags say the same as torch's probes
        flags = set(cpuinfo.read_text().split())
        assert cpu_has_native_bf16() == bool(flags & {"amx_tile", "avx512_bf16"})
    assert resolve_precision("auto", "cpu") == ("bf16" if cpu_has_native_bf16() else "fp32")
