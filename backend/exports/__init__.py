"""Dataset exporters: LeRobot v3 (parquet + meta/) and robomimic (HDF5)."""

from backend.exports.lerobot import export_lerobot
from backend.exports.robomimic import export_robomimic

__all__ = ["export_lerobot", "export_robomimic"]
