"""Sensors: the front RGB camera, the simulated LiDAR and its BEV pseudo-image, and labels."""

from pcsg_bench.envs.sensors.presets import SENSOR_PRESETS, SensorPreset, get_sensor_preset

__all__ = ["SENSOR_PRESETS", "SensorPreset", "get_sensor_preset"]
