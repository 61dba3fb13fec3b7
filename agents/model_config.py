"""The base of the model configs (``PCSGConfig``, ``LateFusionConfig``): what every model shares.

Every model config is a dataclass that names a sensor preset (image sizes are never stored in
the config: they come from the preset), predicts ``num_waypoints`` waypoints, weighs the three
penalties with ``lambda_red``/``lambda_speed``/``lambda_stop`` and holds their
:class:`PenaltyConfig` in ``penalty``. :class:`ModelConfig` gives them, once:

* the two presets, :meth:`~ModelConfig.paper` (the field defaults) and
  :meth:`~ModelConfig.small` (the class's :attr:`~ModelConfig.SMALL` overrides), and
  :meth:`~ModelConfig.preset` to pick one by name;
* the ablations by name (:meth:`~ModelConfig.ablation`, table :attr:`~ModelConfig.ABLATIONS`);
* ``to_dict``/``from_dict`` (:class:`~pcsg_bench.agents.config_dict.DictConfig`);
* the validation every model needs (penalty config, preset name, ResNet depths, penalty weights
  per waypoint) and checks a config's ``__post_init__`` applies to its own fields (positive
  sizes, choices, finite non-negative weights), with messages naming ``Class.field``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

from pcsg_bench.agents.config_dict import DictConfig
from pcsg_bench.envs.sensors import SensorPreset, get_sensor_preset

__all__ = ["BASE_LABELS", "MODEL_PRESETS", "RESNET_DEPTHS", "ModelConfig"]

#: Model presets by name (``TrainConfig.preset``, ``pcsg-bench train --preset``).
MODEL_PRESETS = ("small", "paper")
#: ResNet depths the encoders support.
RESNET_DEPTHS = (18, 34)
#: Labels every model's loss and validation read: waypoints, and the light / stop-sign / stop-line
#: labels of the penalties and the head accuracies.
BASE_LABELS = ("waypoints", "traffic_light", "stop_sign", "stop_line")
#: Field changes of the "no_penalty" ablation: pure imitation.
NO_PENALTY = {"lambda_red": 0.0, "lambda_speed": 0.0, "lambda_stop": 0.0}

_M = TypeVar("_M", bound="ModelConfig")


class ModelConfig(DictConfig):
    """Mixin of the model config dataclasses (see the module docstring)."""

    #: Field overrides of the ``small`` preset (the ``paper`` preset is the field defaults).
    SMALL: ClassVar[Mapping[str, Any]] = {}
    #: Ablation name → the field changes it makes.
    ABLATIONS: ClassVar[Mapping[str, Mapping[str, Any]]] = {"no_penalty": NO_PENALTY}

    # ---------------------------------------------------------------------------- presets
    @classmethod
    def paper(cls: type[_M], **overrides: Any) -> _M:
        """The reference network at the ``paper`` sensors (the field defaults)."""
        return cls(**overrides)

    @classmethod
    def small(cls: type[_M], **overrides: Any) -> _M:
        """The CPU-sized network at the ``small`` sensors (:attr:`SMALL`, then ``overrides``)."""
        return cls(**{**cls.SMALL, **overrides})

    @classmethod
    def preset(cls: type[_M], name: str, **overrides: Any) -> _M:
        """The preset called ``name`` (one of :data:`MODEL_PRESETS`).

        Raises:
            ValueError: On an unknown preset name.
        """
        if name not in MODEL_PRESETS:
            raise ValueError(f"unknown model preset {name!r}; valid: {list(MODEL_PRESETS)}")
        return cls.small(**overrides) if name == "small" else cls.paper(**overrides)

    def ablation(self: _M, name: str) -> _M:
        """A copy with one of the ablations of :attr:`ABLATIONS` applied.

        Args:
            name: e.g. "no_penalty" (all λ = 0). λ variants are plain overrides, e.g.
                ``dataclasses.replace(cfg, lambda_red=0.3)``.

        Raises:
            ValueError: On an unknown ablation name.
        """
        if name not in self.ABLATIONS:
            raise ValueError(f"unknown ablation {name!r}; valid: {list(self.ABLATIONS)}")
        return dataclasses.replace(self, **self.ABLATIONS[name])  # type: ignore[type-var]

    # ----------------------------------------------------------------------------- labels
    def label_features(self) -> tuple[str, ...]:
        """The dataset labels this model's loss reads (training checks the dataset has them).

        The observations (``rgb``, ``lidar_bev``, ``measurements``, ``target_point``) are read
        by every model and not listed. A model with auxiliary heads adds its labels (P-CSG's
        segmentations; the depth, boxes and density map of TransFuser+ and InterFuser).
        """
        return BASE_LABELS

    # ---------------------------------------------------------------------------- sensors
    @property
    def sensors(self) -> SensorPreset:
        """The sensor preset (sizes of rgb, lidar_bev and the segmentation labels)."""
        return get_sensor_preset(self.sensor_preset)  # type: ignore[attr-defined]

    @property
    def rgb_hw(self) -> tuple[int, int]:
        """Camera (and front segmentation) grid (H, W) [px]."""
        s = self.sensors
        return (s.rgb_height, s.rgb_width)

    @property
    def bev_hw(self) -> tuple[int, int]:
        """LiDAR pseudo-image (and top-down segmentation) grid (Hb, Wb) [cells]."""
        return self.sensors.lidar_bev_shape[1:]

    @property
    def lidar_channels(self) -> int:
        """Planes of the LiDAR pseudo-image (2: below / above the height split)."""
        return self.sensors.lidar_bev_shape[0]

    # ------------------------------------------------------------------------- validation
    def _check_model(self) -> None:
        """Normalise ``penalty`` (a dict after JSON) and check the preset and ResNet depths."""
        # Imported here: importing the penalties module first runs the P-CSG package, whose config
        # module imports this one.
        from pcsg_bench.agents.pcsg.penalties import PenaltyConfig

        name = type(self).__name__
        penalty = self.penalty  # type: ignore[attr-defined]
        if isinstance(penalty, Mapping):
            penalty = PenaltyConfig.from_dict(penalty)
            object.__setattr__(self, "penalty", penalty)  # frozen: normalise, not reassign
        if not isinstance(penalty, PenaltyConfig):
            raise ValueError(f"{name}.penalty must be a PenaltyConfig, got {penalty!r}")
        self.sensors  # noqa: B018 - validates the preset name (ValueError listing valid names)
        for depth in ("rgb_depth", "lidar_depth", "depth"):  # the encoders the model has
            if hasattr(self, depth):
                self._check_choice(depth, RESNET_DEPTHS)

    def _check_penalty_per_waypoint(self) -> None:
        """The red-light penalty needs one weight per predicted waypoint."""
        n = len(self.penalty.red_light_weights)  # type: ignore[attr-defined]
        if n != self.num_waypoints:  # type: ignore[attr-defined]
            raise ValueError(
                f"penalty.red_light_weights has {n} entries, "
                f"need one per waypoint ({self.num_waypoints})"  # type: ignore[attr-defined]
            )

    def _check_choice(self, name: str, choices: tuple) -> None:
        value = getattr(self, name)
        if value not in choices:
            options = " or ".join(repr(c) for c in choices)
            raise ValueError(f"{type(self).__name__}.{name} must be {options}, got {value!r}")

    def _check_at_least(self, minimum: int, *names: str) -> None:
        """Integer sizes ``>= minimum``."""
        for name in names:
            if int(getattr(self, name)) < minimum:
                raise ValueError(
                    f"{type(self).__name__}.{name} must be >= {minimum}, got {getattr(self, name)}"
                )

    def _check_sizes(self, name: str) -> None:
        """A tuple of layer sizes, each >= 1."""
        sizes = getattr(self, name)
        if any(h < 1 for h in sizes):
            raise ValueError(f"{type(self).__name__}.{name} sizes must be >= 1: {sizes}")

    def _check_positive(self, *names: str) -> None:
        """Finite floats > 0 (width multipliers)."""
        for name in names:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{type(self).__name__}.{name} must be > 0, got {v}")

    def _check_weights(self, *names: str) -> None:
        """Finite loss weights >= 0."""
        for name in names:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{type(self).__name__}.{name} must be finite and >= 0, got {v}")
