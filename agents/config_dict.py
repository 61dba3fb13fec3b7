"""Config dataclasses to and from JSON-serialisable dicts (one implementation for every config).

A config stored in a checkpoint, a run directory or a training state is its :meth:`to_dict`;
:meth:`from_dict` rebuilds it and refuses keys that are not fields, naming them and the valid
ones, so a typo in a file or an override fails loudly instead of being ignored. Nested config
dataclasses become dicts and tuples stay tuples (JSON turns them into lists): a config's
``__post_init__`` normalises both back.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from typing import Any, TypeVar

__all__ = ["DictConfig"]

_C = TypeVar("_C", bound="DictConfig")


class DictConfig:
    """Mixin of config dataclasses: ``to_dict``/``from_dict`` and ``to_json``/``from_json``."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable dict of every field (nested configs as dicts)."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]

    @classmethod
    def from_dict(cls: type[_C], data: Mapping[str, Any]) -> _C:
        """Build from :meth:`to_dict` output (or its JSON round trip).

        Raises:
            ValueError: On unknown keys (listing them and the valid ones) or invalid values.
        """
        known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} fields {unknown}; valid: {sorted(known)}")
        return cls(**dict(data))

    def to_json(self) -> str:
        """The config as a JSON string."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True)

    @classmethod
    def from_json(cls: type[_C], text: str) -> _C:
        """Inverse of :meth:`to_json`."""
        return cls.from_dict(json.loads(text))
