"""Feature schema of a pcsg-bench dataset: the name, dtype and per-frame shape of every recorded array.

The schema follows ``docs/contracts.md`` §Observation (the sensor inputs an agent sees) and §Labels
contract (the privileged labels recorded beside them). Image sizes come from a sensor preset
(:mod:`pcsg_bench.envs.sensors.presets`); nothing here redefines them. Every array of an episode
stacks its frames along axis 0, so an episode of ``n`` frames stores feature ``f`` with shape
``(n, *spec.shape)``.

Validation is exact: the writer never casts. A float64 ``waypoints`` array or an int64 ``command``
is a bug in the producer, reported with the feature's name, rather than something to guess about.
:func:`stack_frames` is the one place that builds schema-exact arrays from per-step values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pcsg_bench.envs.sensors import SensorPreset, get_sensor_preset
from pcsg_bench.envs.sensors.camera import MAX_DEPTH
from pcsg_bench.envs.sensors.objects import (
    BOX_COMPONENTS,
    DENSITY_CHANNELS,
    DENSITY_SIZE,
    JUNCTION_STATES,
    MAX_BOXES,
)

#: Semantic classes of ``seg_front`` and ``seg_topdown`` (value i means SEG_CLASSES[i]).
SEG_CLASSES: tuple[str, ...] = ("road", "ground", "object", "other")
#: ``traffic_light`` states of the light governing the ego's lane ahead (within 30 m).
TRAFFIC_LIGHT_STATES: tuple[str, ...] = ("red", "yellow", "green", "none")
#: ``stop_sign``: 1 while the ego is inside the zone of a stop sign it has not yet served.
STOP_SIGN_STATES: tuple[str, ...] = ("clear", "in_zone")
#: CARLA RoadOption values of ``command``.
COMMANDS: tuple[str, ...] = (
    "left",
    "right",
    "straight",
    "lane_follow",
    "change_left",
    "change_right",
)
#: Expert braking reasons, the components of ``hazards``.
HAZARDS: tuple[str, ...] = ("vehicle", "pedestrian", "red_light", "stop_sign")
#: The optional labels a collection records only when asked (``CollectConfig.extra_labels``).
EXTRA_LABELS: tuple[str, ...] = ("depth", "boxes", "density_map", "is_junction")
#: What the simulation did between recorded frames (format version 3, ``rewards``): the control
#: executed at the frame and the reward paid until the next frame, for offline RL.
REWARD_FEATURES: tuple[str, ...] = ("action", "reward")

#: The components of a control (``control``, ``action``) and their bounds: CARLA's
#: ``VehicleControl`` (``docs/contracts.md`` §Action).
CONTROL_COMPONENTS: tuple[str, ...] = ("steer", "throttle", "brake")
CONTROL_LOW: tuple[float, ...] = (-1.0, 0.0, 0.0)
CONTROL_HIGH: tuple[float, ...] = (1.0, 1.0, 1.0)

#: Statistic kinds a feature can contribute to ``stats.json``.
STAT_KINDS: tuple[str, ...] = ("moments", "histogram", "rate", "presence")

Bound = float | tuple[float, ...] | None


@dataclass(frozen=True)
class FeatureSpec:
    """The on-disk contract of one recorded feature.

    Attributes:
        dtype: NumPy dtype name of the stored array (``"uint8"``, ``"float32"``, ...); exact, no
            casting on write.
        shape: Per-frame shape (the episode array has shape ``(n_frames, *shape)``).
        doc: One-line meaning with units (shown by ``pcsg-bench dataset info``).
        classes: For categorical features, the name of each value; stored values must lie in
            ``[0, len(classes))``. ``None`` for non-categorical features.
        components: Names of the entries along the last axis (e.g. ``("x", "y")``), or ``None``.
        low: Smallest allowed value, a scalar or one value per last-axis component; ``None`` = none.
        high: Largest allowed value, a scalar or one value per last-axis component; ``None`` = none.
        nan_allowed: Floating features only: a frame may be entirely NaN, meaning "absent"
            (``stop_line`` with no stop line within range). Partial NaN and infinities are never
            allowed.
        nan_rows: Floating features with at least two per-frame axes only: each row of a frame
            (an entry along the first per-frame axis) is either all finite or all NaN, meaning
            "absent" (``boxes`` beyond the objects present), and the absent rows come after the
            present ones. A row mixing NaN with numbers, and infinities, are never allowed.
            Exclusive with ``nan_allowed`` (a frame of absent rows is entirely NaN anyway).
        stat: Which statistic the feature contributes to ``stats.json``: ``"moments"``
            (mean/std/min/max), ``"histogram"`` (class counts), ``"rate"`` (fraction of frames
            with each component set), ``"presence"`` (fraction of non-NaN frames), or ``None``.
        stat_axis: For ``"moments"``: the per-frame axis whose entries get separate moments (the
            channel axis of an image), every other axis being pooled; ``None`` keeps every
            per-frame component separate.
    """

    dtype: str
    shape: tuple[int, ...]
    doc: str = ""
    classes: tuple[str, ...] | None = None
    components: tuple[str, ...] | None = None
    low: Bound = None
    high: Bound = None
    nan_allowed: bool = False
    nan_rows: bool = False
    stat: str | None = None
    stat_axis: int | None = None

    def __post_init__(self) -> None:
        try:
            dt = np.dtype(self.dtype)
        except TypeError as exc:
            raise ValueError(f"FeatureSpec.dtype {self.dtype!r} is not a NumPy dtype") from exc
        if dt.kind not in "biuf" or dt.name != self.dtype:
            raise ValueError(
                f"FeatureSpec.dtype must be a canonical bool/int/uint/float dtype name, "
                f"got {self.dtype!r}"
            )
        object.__setattr__(self, "shape", tuple(int(s) for s in self.shape))
        if any(s <= 0 for s in self.shape):
            raise ValueError(f"FeatureSpec.shape must hold positive sizes, got {self.shape}")
        if self.classes is not None:
            if dt.kind not in "iu" or not self.classes:
                raise ValueError("FeatureSpec.classes requires an integer dtype and >= 1 class")
            object.__setattr__(self, "classes", tuple(self.classes))
        if self.components is not None:
            if not self.shape or len(self.components) != self.shape[-1]:
                raise ValueError(
                    f"FeatureSpec.components must name the {self.shape[-1:] or '(none)'} "
                    f"entries of the last axis, got {self.components}"
                )
            object.__setattr__(self, "components", tuple(self.components))
        for name in ("low", "high"):
            bound = getattr(self, name)
            if isinstance(bound, Sequence):
                if not self.shape or len(bound) != self.shape[-1]:
                    raise ValueError(f"FeatureSpec.{name} needs one value per last-axis entry")
                object.__setattr__(self, name, tuple(float(b) for b in bound))
            elif bound is not None:
                object.__setattr__(self, name, float(bound))
        if self.nan_allowed and dt.kind != "f":
            raise ValueError("FeatureSpec.nan_allowed only applies to floating dtypes")
        if self.nan_rows and (dt.kind != "f" or len(self.shape) < 2):
            raise ValueError(
                "FeatureSpec.nan_rows only applies to floating dtypes with >= 2 per-frame axes"
            )
        if self.nan_rows and self.nan_allowed:
            raise ValueError("FeatureSpec.nan_rows and nan_allowed are exclusive")
        if self.stat is not None and self.stat not in STAT_KINDS:
            raise ValueError(f"FeatureSpec.stat must be one of {STAT_KINDS}, got {self.stat!r}")
        if self.stat == "histogram" and self.classes is None:
            raise ValueError("FeatureSpec.stat='histogram' requires classes")
        if self.stat_axis is not None and not 0 <= self.stat_axis < len(self.shape):
            raise ValueError(
                f"FeatureSpec.stat_axis {self.stat_axis} is not an axis of {self.shape}"
            )

    @property
    def np_dtype(self) -> np.dtype:
        """The dtype as a :class:`numpy.dtype`."""
        return np.dtype(self.dtype)

    def to_dict(self) -> dict:
        """JSON form stored in ``info.json`` ``features`` (the parts that define the format)."""
        out: dict = {"dtype": self.dtype, "shape": list(self.shape)}
        if self.classes is not None:
            out["classes"] = list(self.classes)
        if self.components is not None:
            out["components"] = list(self.components)
        for name in ("low", "high"):
            bound = getattr(self, name)
            if bound is not None:
                out[name] = list(bound) if isinstance(bound, tuple) else bound
        if self.nan_allowed:
            out["nan_allowed"] = True
        if self.nan_rows:
            out["nan_rows"] = True
        return out


def dataset_features(
    preset: str | SensorPreset, extra_labels: bool = False, rewards: bool = False
) -> dict[str, FeatureSpec]:
    """The feature schema of a dataset recorded with a sensor preset.

    Args:
        preset: A sensor preset or its name (``"paper"``, ``"small"``).
        extra_labels: Include the optional labels :data:`EXTRA_LABELS` (``depth``, ``boxes``,
            ``density_map``, ``is_junction``), recorded only when a collection asks for them.
        rewards: Include :data:`REWARD_FEATURES` (``action``, ``reward``), which ``collect``
            records since dataset format version 3.

    Returns:
        Feature name -> spec: the observation keys ``rgb``, ``lidar_bev``, ``measurements``,
        ``target_point``, ``command`` and the labels of ``docs/contracts.md`` §Labels (the
        extra ones after them, with ``extra_labels``; the reward features last, with
        ``rewards``).

    Raises:
        ValueError: If the preset name is unknown.
    """
    p = get_sensor_preset(preset)
    features = _base_features(p)
    if extra_labels:
        features.update(_extra_features(p))
    if rewards:
        features.update(_reward_features())
    return features


def _reward_features() -> dict[str, FeatureSpec]:
    """The transition features (:data:`REWARD_FEATURES`)."""
    return {
        "action": FeatureSpec(
            "float32",
            (3,),
            "[steer, throttle, brake] executed at this frame's env step (control plus DART "
            "noise, clipped)",
            components=CONTROL_COMPONENTS,
            low=CONTROL_LOW,
            high=CONTROL_HIGH,
            stat="moments",
        ),
        "reward": FeatureSpec(
            "float32",
            (),
            "env reward summed over the env steps from this frame to the next recorded one",
            stat="moments",
        ),
    }


def _extra_features(p: SensorPreset) -> dict[str, FeatureSpec]:
    """The optional labels (:data:`EXTRA_LABELS`) of a preset."""
    return {
        "depth": FeatureSpec(
            "float16",
            (p.rgb_height, p.rgb_width),
            f"forward depth of each camera pixel [m], pixel-aligned with rgb, capped at "
            f"{MAX_DEPTH:g} m (sky)",
            low=0.0,
            high=MAX_DEPTH,
            stat="moments",
            stat_axis=0,
        ),
        "boxes": FeatureSpec(
            "float32",
            (MAX_BOXES, len(BOX_COMPONENTS)),
            "road users and obstacles in the lidar_bev window, nearest first, ego frame [m, rad, "
            "m/s]; NaN rows after the last",
            components=BOX_COMPONENTS,
            nan_rows=True,
        ),
        "density_map": FeatureSpec(
            "float32",
            (DENSITY_SIZE, DENSITY_SIZE, len(DENSITY_CHANNELS)),
            "InterFuser object density map: 1 m cells of 20 m ahead x +-10 m, row 0 farthest, "
            "column 0 leftmost",
            components=DENSITY_CHANNELS,
            stat="moments",
            stat_axis=2,
        ),
        "is_junction": FeatureSpec(
            "uint8",
            (),
            "1 while the ego's footprint centre is inside a junction",
            classes=JUNCTION_STATES,
            stat="histogram",
        ),
    }


def _base_features(p: SensorPreset) -> dict[str, FeatureSpec]:
    """The features every dataset holds: the observation the expert saw, then its labels."""
    return {**_observation_features(p), **_label_features(p)}


def _observation_features(p: SensorPreset) -> dict[str, FeatureSpec]:
    """The model inputs: what the env's observation holds (``docs/contracts.md`` §Observation)."""
    h, w = p.rgb_height, p.rgb_width
    hb = wb = p.bev_size
    return {
        "rgb": FeatureSpec(
            "uint8", (h, w, 3), "front camera image, RGB", stat="moments", stat_axis=2
        ),
        "lidar_bev": FeatureSpec(
            "float32",
            (2, hb, wb),
            "LiDAR BEV pseudo-image: point counts below/above the height split, clipped at 5, /5",
            low=0.0,
            high=1.0,
            stat="moments",
            stat_axis=0,
        ),
        "measurements": FeatureSpec(
            "float32",
            (4,),
            "speed [m/s], last steer, last throttle, last brake",
            components=("speed", "steer", "throttle", "brake"),
            stat="moments",
        ),
        "target_point": FeatureSpec(
            "float32",
            (2,),
            "next sparse route goal in the ego frame [m]",
            components=("x", "y"),
            stat="moments",
        ),
        "command": FeatureSpec(
            "int8", (), "CARLA RoadOption of the route segment", classes=COMMANDS, stat="histogram"
        ),
    }


def _label_features(p: SensorPreset) -> dict[str, FeatureSpec]:
    """The expert's and the world's labels of a frame (``docs/contracts.md`` §Labels)."""
    h, w = p.rgb_height, p.rgb_width
    hb = wb = p.bev_size
    return {
        "waypoints": FeatureSpec(
            "float32",
            (4, 2),
            "expert future positions at +0.5, +1.0, +1.5, +2.0 s in the ego frame [m]",
            components=("x", "y"),
            stat="moments",
        ),
        "seg_front": FeatureSpec(
            "uint8",
            (h, w),
            "semantic classes, pixel-aligned with rgb",
            classes=SEG_CLASSES,
            stat="histogram",
        ),
        "seg_topdown": FeatureSpec(
            "uint8",
            (hb, wb),
            "semantic classes, cell-aligned with lidar_bev",
            classes=SEG_CLASSES,
            stat="histogram",
        ),
        "traffic_light": FeatureSpec(
            "int8",
            (),
            "state of the light governing the ego lane within 30 m",
            classes=TRAFFIC_LIGHT_STATES,
            stat="histogram",
        ),
        "stop_sign": FeatureSpec(
            "int8",
            (),
            "1 inside an unserved stop-sign zone",
            classes=STOP_SIGN_STATES,
            stat="histogram",
        ),
        "stop_line": FeatureSpec(
            "float32",
            (2, 2),
            "endpoints of the relevant stop line in the ego frame [m]; NaN if none within 30 m",
            components=("x", "y"),
            nan_allowed=True,
            stat="presence",
        ),
        "control": FeatureSpec(
            "float32",
            (3,),
            "expert [steer, throttle, brake] (CARLA semantics, steer > 0 = right)",
            components=CONTROL_COMPONENTS,
            low=CONTROL_LOW,
            high=CONTROL_HIGH,
            stat="moments",
        ),
        "hazards": FeatureSpec(
            "uint8",
            (4,),
            "expert braking reasons (1 = braking for it)",
            components=HAZARDS,
            low=0.0,
            high=1.0,
            stat="rate",
        ),
        "pose": FeatureSpec(
            "float32",
            (3,),
            "ego x [m], y [m], yaw [rad] in the world frame",
            components=("x", "y", "yaw"),
        ),
    }


def features_to_dict(features: Mapping[str, FeatureSpec]) -> dict[str, dict]:
    """JSON form of a schema: feature name -> :meth:`FeatureSpec.to_dict`."""
    return {name: spec.to_dict() for name, spec in features.items()}


def validate_frames(frames: Mapping[str, np.ndarray], features: Mapping[str, FeatureSpec]) -> int:
    """Check that an episode's arrays match the schema exactly.

    Args:
        frames: Feature name -> array with the frames along axis 0.
        features: The schema (see :func:`dataset_features`).

    Returns:
        The number of frames of the episode.

    Raises:
        ValueError: Naming the offending feature, if a feature is missing or unknown, not a NumPy
            array, of the wrong dtype or per-frame shape, of a different frame count than the
            others, non-finite where not allowed, or outside its classes or bounds.
    """
    if not isinstance(frames, Mapping):
        raise ValueError(f"frames must be a dict of feature name -> array, got {type(frames)}")
    missing = sorted(set(features) - set(frames))
    if missing:
        raise ValueError(f"frames miss feature(s) {missing}")
    unknown = sorted(set(frames) - set(features))
    if unknown:
        raise ValueError(f"frames hold unknown feature(s) {unknown}; schema: {sorted(features)}")
    n_frames: int | None = None
    first = ""
    for name, spec in features.items():
        arr = frames[name]
        if not isinstance(arr, np.ndarray):
            raise ValueError(f"feature {name!r}: expected a numpy array, got {type(arr).__name__}")
        if arr.dtype != spec.np_dtype:
            raise ValueError(f"feature {name!r}: dtype {arr.dtype} != schema dtype {spec.dtype}")
        if arr.ndim != 1 + len(spec.shape) or tuple(arr.shape[1:]) != spec.shape:
            raise ValueError(f"feature {name!r}: shape {arr.shape} != (n_frames, *{spec.shape})")
        if n_frames is None:
            n_frames, first = int(arr.shape[0]), name
        elif arr.shape[0] != n_frames:
            raise ValueError(
                f"feature {name!r}: {arr.shape[0]} frames but {first!r} has {n_frames}"
            )
        _check_values(name, arr, spec)
    return int(n_frames or 0)


def _first_bad(mask: np.ndarray) -> int:
    """Index of the first frame (axis 0) where ``mask`` is True anywhere."""
    per_frame = mask.reshape(mask.shape[0], -1).any(axis=1)
    return int(np.flatnonzero(per_frame)[0])


def _present_rows(name: str, arr: np.ndarray) -> np.ndarray:
    """(frames, rows) bool of the finite rows of a ``nan_rows`` feature; raise on a mixed row."""
    flat = arr.reshape(arr.shape[0], arr.shape[1], -1)
    finite = np.isfinite(flat).all(axis=2)
    ok = finite | np.isnan(flat).all(axis=2)
    if not ok.all():
        frame, row = (int(i[0]) for i in np.nonzero(~ok))
        raise ValueError(
            f"feature {name!r}: row {row} of frame {frame} mixes NaN/inf with numbers; a row is "
            f"either all finite or all NaN (absent)"
        )
    late = finite[:, 1:] & ~finite[:, :-1]
    if late.any():
        frame, row = (int(i[0]) for i in np.nonzero(late))
        raise ValueError(
            f"feature {name!r}: frame {frame} has a present row {row + 1} after an absent (NaN) "
            f"one; absent rows come last"
        )
    return finite


def _check_values(name: str, arr: np.ndarray, spec: FeatureSpec) -> None:
    if arr.shape[0] == 0:
        return
    valid = None  # frames whose values take part in the bound check
    if spec.nan_rows:
        rows = _present_rows(name, arr)
        checked = arr[rows]
        if checked.size:
            frames = np.nonzero(rows)[0]
            _check_bounds(name, checked, spec, lambda i: int(frames[i]))
        return
    if spec.np_dtype.kind == "f":
        finite = np.isfinite(arr)
        if spec.nan_allowed:
            nan = np.isnan(arr)
            flat_finite = finite.reshape(arr.shape[0], -1)
            flat_nan = nan.reshape(arr.shape[0], -1)
            ok = flat_finite.all(axis=1) | flat_nan.all(axis=1)
            if not ok.all():
                bad = int(np.flatnonzero(~ok)[0])
                raise ValueError(
                    f"feature {name!r}: frame {bad} mixes NaN/inf with numbers; a frame is either "
                    f"all finite or all NaN (absent)"
                )
            valid = flat_finite.all(axis=1)
        elif not finite.all():
            raise ValueError(f"feature {name!r}: non-finite value in frame {_first_bad(~finite)}")
    checked = arr if valid is None else arr[valid]
    if checked.size == 0:
        return
    if spec.classes is not None:
        bad = (arr < 0) | (arr >= len(spec.classes))
        if bad.any():
            raise ValueError(
                f"feature {name!r}: value outside classes [0, {len(spec.classes)}) in frame "
                f"{_first_bad(bad)}"
            )
    kept = None if valid is None else np.flatnonzero(valid)
    _check_bounds(name, checked, spec, lambda i: i if kept is None else int(kept[i]))


def _check_bounds(name: str, checked: np.ndarray, spec: FeatureSpec, frame_of) -> None:
    """Raise if a value of ``checked`` (entries along axis 0) lies outside the spec's bounds.

    ``frame_of`` maps an entry of ``checked`` to the frame it comes from (for the message).
    """
    for bound_name, bound in (("low", spec.low), ("high", spec.high)):
        if bound is None:
            continue
        b = np.asarray(bound, dtype=np.float64)
        bad = checked < b if bound_name == "low" else checked > b
        if bad.any():
            raise ValueError(
                f"feature {name!r}: value {'below' if bound_name == 'low' else 'above'} its "
                f"{bound_name} bound {bound} in frame {frame_of(_first_bad(bad))}"
            )


def stack_frames(
    steps: Sequence[Mapping[str, object]], features: Mapping[str, FeatureSpec]
) -> dict[str, np.ndarray]:
    """Stack per-step values (an obs dict merged with its labels) into schema-exact arrays.

    Integer values are cast only when every value fits the schema dtype; floating values are
    rounded to the schema's float precision (the recorder computes in float64, the dataset stores
    float32). Keys not in the schema are ignored, so a full obs/label dict can be passed.

    Args:
        steps: One mapping per recorded frame, holding at least every schema feature.
        features: The schema (see :func:`dataset_features`).

    Returns:
        Feature name -> array of shape ``(len(steps), *spec.shape)`` and the schema dtype, ready
        for :meth:`DatasetWriter.write_episode`.

    Raises:
        ValueError: Naming the feature (and frame) that is missing, has the wrong shape, or holds
            a value the schema dtype cannot represent.
    """
    out: dict[str, np.ndarray] = {}
    for name, spec in features.items():
        values = []
        for i, step in enumerate(steps):
            if name not in step:
                raise ValueError(f"frame {i} misses feature {name!r}")
            v = np.asarray(step[name])
            if v.shape != spec.shape:
                raise ValueError(
                    f"feature {name!r}: frame {i} has shape {v.shape}, not {spec.shape}"
                )
            values.append(v)
        if not values:
            out[name] = np.zeros((0, *spec.shape), dtype=spec.np_dtype)
            continue
        stacked = np.stack(values)
        target = spec.np_dtype
        if target.kind in "biu":
            if stacked.dtype.kind == "f":
                if not np.array_equal(stacked, np.round(stacked)):
                    raise ValueError(f"feature {name!r}: non-integer value for dtype {target}")
            elif stacked.dtype.kind not in "biu":
                raise ValueError(f"feature {name!r}: cannot store {stacked.dtype} as {target}")
            if target.kind != "b" and stacked.size:
                info = np.iinfo(target)
                lo, hi = stacked.min(), stacked.max()
                if lo < info.min or hi > info.max:
                    raise ValueError(
                        f"feature {name!r}: values [{lo}, {hi}] do not fit dtype {target}"
                    )
        elif stacked.dtype.kind not in "biuf":
            raise ValueError(f"feature {name!r}: cannot store {stacked.dtype} as {target}")
        out[name] = np.ascontiguousarray(stacked.astype(target, copy=False))
    return out


def frames_nbytes(features: Mapping[str, FeatureSpec]) -> int:
    """Uncompressed bytes of one frame under a schema (for sizing collections)."""
    return sum(math.prod(s.shape) * s.np_dtype.itemsize for s in features.values())
