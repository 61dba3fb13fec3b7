"""Training statistics of a dataset (``stats.json``): feature moments, class histograms, rates.

Each episode's sufficient statistics are computed once, when it is written, and stored with the
episode, so ``finalize`` aggregates them without decoding a single image. Moments are combined
with the pairwise update of Chan et al. (count, mean, M2), which is stable where sum/sum-of-squares
is not; the episodes are always combined in sorted-id order so the result is reproducible to the
bit. Counts (histograms, rates, presence) are exact integers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

import numpy as np

from pcsg_bench.dataset.schema import FeatureSpec

#: Elements per chunk when computing float64 moments, bounding the temporary memory (~32 MiB).
_CHUNK_ELEMENTS = 4_000_000


def _moment_layout(spec: FeatureSpec) -> tuple[int, ...]:
    """Shape of the components that get separate moments."""
    return spec.shape if spec.stat_axis is None else (spec.shape[spec.stat_axis],)


def _float_moments(v: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(count, mean, M2, min, max) over axis 0 of ``v``, in float64, chunked to bound memory."""
    width = max(1, math.prod(v.shape[1:]))
    step = max(1, _CHUNK_ELEMENTS // width)
    count, mean, m2 = 0, np.zeros(v.shape[1:]), np.zeros(v.shape[1:])
    lo, hi = np.full(v.shape[1:], np.inf), np.full(v.shape[1:], -np.inf)
    for start in range(0, v.shape[0], step):
        chunk = v[start : start + step].astype(np.float64)
        c_mean = chunk.mean(axis=0)
        c_m2 = ((chunk - c_mean) ** 2).sum(axis=0)
        count, mean, m2 = _combine(count, mean, m2, chunk.shape[0], c_mean, c_m2)
        lo, hi = np.minimum(lo, chunk.min(axis=0)), np.maximum(hi, chunk.max(axis=0))
    return count, mean, m2, lo, hi


def _uint8_moments(v: np.ndarray) -> tuple[int, float, float, float, float]:
    """Exact (count, mean, M2, min, max) of a uint8 array from its 256-bin histogram."""
    hist = np.bincount(v.ravel(), minlength=256)
    count = int(hist.sum())
    levels = np.arange(256, dtype=np.float64)
    mean = int(hist @ np.arange(256, dtype=np.int64)) / count
    m2 = float(hist @ (levels - mean) ** 2)
    used = np.flatnonzero(hist)
    return count, mean, m2, float(used[0]), float(used[-1])


def _episode_moments(arr: np.ndarray, spec: FeatureSpec) -> dict:
    kept = _moment_layout(spec)
    if arr.shape[0] == 0:
        zeros = np.zeros(kept).tolist()
        return {"count": 0, "mean": zeros, "m2": zeros, "min": None, "max": None}
    if spec.stat_axis is None:  # small vectors: every component at once
        count, mean, m2, lo, hi = _float_moments(arr)
        return {
            "count": count,
            "mean": mean.tolist(),
            "m2": m2.tolist(),
            "min": lo.tolist(),
            "max": hi.tolist(),
        }
    # Images: one channel at a time, as a flat sample (keeps temporaries to one channel).
    channels = np.moveaxis(arr, spec.stat_axis + 1, 0)
    per_channel = []
    for c in range(channels.shape[0]):
        flat = channels[c].reshape(-1)
        if flat.dtype == np.uint8:
            per_channel.append(_uint8_moments(np.ascontiguousarray(flat)))
        else:
            n, mean, m2, lo, hi = _float_moments(flat.reshape(-1, 1))
            per_channel.append((n, float(mean[0]), float(m2[0]), float(lo[0]), float(hi[0])))
    cols = list(zip(*per_channel, strict=True))
    return {
        "count": int(cols[0][0]),
        "mean": list(cols[1]),
        "m2": list(cols[2]),
        "min": list(cols[3]),
        "max": list(cols[4]),
    }


def _combine(
    n_a: int, mean_a: np.ndarray, m2_a: np.ndarray, n_b: int, mean_b: np.ndarray, m2_b: np.ndarray
) -> tuple[int, np.ndarray, np.ndarray]:
    """Chan et al.'s pairwise combination of (count, mean, M2)."""
    if n_b == 0:
        return n_a, mean_a, m2_a
    if n_a == 0:
        return n_b, mean_b, m2_b
    n = n_a + n_b
    delta = mean_b - mean_a
    mean = mean_a + delta * (n_b / n)
    m2 = m2_a + m2_b + delta**2 * (n_a * n_b / n)
    return n, mean, m2


def episode_stats(frames: Mapping[str, np.ndarray], features: Mapping[str, FeatureSpec]) -> dict:
    """Sufficient statistics of one validated episode (JSON-serialisable).

    Args:
        frames: Feature name -> array (already checked by ``validate_frames``).
        features: The schema.

    Returns:
        ``{"frames": n, "<feature>": {...}}`` for every feature with a ``stat``: moments give
        ``count, mean, m2, min, max``; histograms ``counts`` per class; rates ``counts`` per
        component plus ``any`` (frames with at least one set); presence ``present`` frames.
    """
    n = next(iter(frames.values())).shape[0] if frames else 0
    out: dict = {"frames": int(n)}
    for name, spec in features.items():
        arr = frames[name]
        if spec.stat == "moments":
            out[name] = _episode_moments(arr, spec)
        elif spec.stat == "histogram":
            assert spec.classes is not None
            counts = np.bincount(arr.ravel(), minlength=len(spec.classes))
            out[name] = {"counts": [int(c) for c in counts]}
        elif spec.stat == "rate":
            flat = arr.reshape(n, math.prod(spec.shape)) != 0
            out[name] = {
                "counts": [int(c) for c in flat.sum(axis=0)],
                "any": int(flat.any(axis=1).sum()),
            }
        elif spec.stat == "presence":
            present = np.isfinite(arr.reshape(n, math.prod(spec.shape))).all(axis=1)
            out[name] = {"present": int(present.sum())}
    return out


def _fraction(count: int, total: int) -> float | None:
    return count / total if total else None


def _aggregate_moments(parts: list[dict], spec: FeatureSpec) -> dict:
    """Pooled moments of one feature from its per-episode ``count, mean, m2, min, max``."""
    kept_shape = _moment_layout(spec)
    n, mean, m2 = 0, np.zeros(kept_shape), np.zeros(kept_shape)
    lo, hi = np.full(kept_shape, np.inf), np.full(kept_shape, -np.inf)
    for s in parts:
        if not s["count"]:
            continue
        n, mean, m2 = _combine(
            n, mean, m2, int(s["count"]), np.asarray(s["mean"]), np.asarray(s["m2"])
        )
        lo = np.minimum(lo, np.asarray(s["min"]))
        hi = np.maximum(hi, np.asarray(s["max"]))
    entry: dict = {
        "count": n,
        "per": "component" if spec.stat_axis is None else f"axis {spec.stat_axis}",
        "mean": mean.tolist() if n else None,
        "std": np.sqrt(m2 / n).tolist() if n else None,
        "min": lo.tolist() if n else None,
        "max": hi.tolist() if n else None,
    }
    if spec.components is not None:
        entry["components"] = list(spec.components)
    return entry


def _aggregate_histogram(parts: list[dict], spec: FeatureSpec) -> dict:
    """Summed class counts of one feature and their fractions."""
    assert spec.classes is not None
    counts = [0] * len(spec.classes)
    for s in parts:
        counts = [a + int(b) for a, b in zip(counts, s["counts"], strict=True)]
    total = sum(counts)
    return {
        "classes": list(spec.classes),
        "counts": counts,
        "fractions": [_fraction(c, total) for c in counts],
    }


def _aggregate_rate(parts: list[dict], spec: FeatureSpec, total_frames: int) -> dict:
    """Summed per-component set counts of one feature and their per-frame rates."""
    counts = [0] * math.prod(spec.shape)
    any_count = 0
    for s in parts:
        counts = [a + int(b) for a, b in zip(counts, s["counts"], strict=True)]
        any_count += int(s["any"])
    return {
        "components": list(spec.components) if spec.components else None,
        "counts": counts,
        "rates": [_fraction(c, total_frames) for c in counts],
        "any": any_count,
        "any_rate": _fraction(any_count, total_frames),
    }


def aggregate_stats(episodes: Iterable[dict], features: Mapping[str, FeatureSpec]) -> dict:
    """Combine per-episode statistics (in the given order) into the ``stats.json`` document.

    Args:
        episodes: Outputs of :func:`episode_stats`; pass them sorted by episode id so the result
            does not depend on the order episodes were recorded in.
        features: The schema.

    Returns:
        ``{"episodes", "frames", "moments": {feature: {count, mean, std, min, max, ...}},
        "histograms": {feature: {classes, counts, fractions}}, "rates": {feature: {components,
        counts, rates, any, any_rate}}, "presence": {feature: {present, rate}}}``; ``std`` is the
        population standard deviation; a statistic over no data is ``None``.
    """
    eps = list(episodes)
    total_frames = sum(int(e["frames"]) for e in eps)
    moments: dict = {}
    histograms: dict = {}
    rates: dict = {}
    presence: dict = {}
    for name, spec in features.items():
        if spec.stat == "moments":
            moments[name] = _aggregate_moments([e[name] for e in eps], spec)
        elif spec.stat == "histogram":
            histograms[name] = _aggregate_histogram([e[name] for e in eps], spec)
        elif spec.stat == "rate":
            rates[name] = _aggregate_rate([e[name] for e in eps], spec, total_frames)
        elif spec.stat == "presence":
            present = sum(int(e[name]["present"]) for e in eps)
            presence[name] = {"present": present, "rate": _fraction(present, total_frames)}
    return {
        "episodes": len(eps),
        "frames": total_frames,
        "moments": moments,
        "histograms": histograms,
        "rates": rates,
        "presence": presence,
    }
