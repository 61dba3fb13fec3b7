"""Sensor presets: the image and BEV sizes an agent declares it needs (like CARLA's ``sensors()``).

``paper`` matches the P-CSG release (front camera 400×300, FOV 100°; LiDAR pseudo-image 256×256 at
8 px/m covering 32 m ahead × ±16 m). ``small`` keeps the same field of view and coverage at a
resolution that trains on a CPU.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class SensorPreset:
    """Sizes of the image observations and their labels.

    Attributes:
        name: Preset name, as passed to ``gym.make("PCSGUrban-v0", sensors=name)``.
        rgb_height: Camera image height [px].
        rgb_width: Camera image width [px].
        fov_deg: Camera horizontal field of view [deg].
        bev_size: Side of the square LiDAR pseudo-image and top-down label grid [cells].
        bev_px_per_m: BEV resolution [cells per metre]; ``bev_size / bev_px_per_m`` = 32 m.
    """

    name: str
    rgb_height: int = 300
    rgb_width: int = 400
    fov_deg: float = 100.0
    bev_size: int = 256
    bev_px_per_m: float = 8.0

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("SensorPreset.name must be a non-empty string")
        for field in ("rgb_height", "rgb_width", "bev_size"):
            if int(getattr(self, field)) <= 0:
                raise ValueError(f"SensorPreset.{field} must be a positive integer")
        if not 10.0 <= self.fov_deg <= 170.0:
            raise ValueError(f"SensorPreset.fov_deg must be in [10, 170] deg, got {self.fov_deg}")
        if self.bev_px_per_m <= 0:
            raise ValueError("SensorPreset.bev_px_per_m must be positive")

    @property
    def rgb_shape(self) -> tuple[int, int, int]:
        """Shape of the ``rgb`` observation (H, W, 3)."""
        return (self.rgb_height, self.rgb_width, 3)

    @property
    def lidar_bev_shape(self) -> tuple[int, int, int]:
        """Shape of the ``lidar_bev`` observation (2, Hb, Wb)."""
        return (2, self.bev_size, self.bev_size)

    @property
    def bev_range_m(self) -> float:
        """Metres covered by the BEV grid, ahead and across (±half to the sides)."""
        return self.bev_size / self.bev_px_per_m

    def to_dict(self) -> dict:
        """JSON-serialisable form (stored in dataset ``info.json`` and checkpoints)."""
        return asdict(self)


SENSOR_PRESETS: dict[str, SensorPreset] = {
    "paper": SensorPreset("paper", rgb_height=300, rgb_width=400, bev_size=256, bev_px_per_m=8.0),
    "small": SensorPreset("small", rgb_height=96, rgb_width=128, bev_size=128, bev_px_per_m=4.0),
}


def get_sensor_preset(name: str | SensorPreset) -> SensorPreset:
    """Look a preset up by name.

    Args:
        name: A preset name (``"paper"``, ``"small"``) or a preset, returned unchanged.

    Raises:
        ValueError: If the name is unknown; the message lists the valid names.
    """
    if isinstance(name, SensorPreset):
        return name
    try:
        return SENSOR_PRESETS[name]
    except KeyError:
        raise ValueError(
            f"unknown sensor preset {name!r}; valid presets: {sorted(SENSOR_PRESETS)}"
        ) from None
