"""Robotics data formats: ``run.mcap`` for Foxglove, ROS 2 bags, and a live Foxglove server.

from uuv_mujoco.export import RunData, write_run_mcap, write_bag
write_run_mcap(out_dir, result)                      # out_dir/run.mcap
write_bag(RunData.from_run_dir(run_dir), bag_dir)    # a ROS 2 bag, MCAP storage

The Foxglove SDK, mcap and rosbags are the ``export`` extra; they (and the mission package)
are imported only when one of these names is used, so the command line starts fast.
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {
    "RunData": "run_data",
    "write_run_mcap": "mcap_writer",
    "mcap_bytes": "mcap_writer",
    "DEFAULT_RATE_HZ": "mcap_writer",
    "MCAP_NAME": "mcap_writer",
    "write_bag": "bag",
    "FoxgloveLive": "live",
}
__all__ = [*_NAMES, "foxglove_available"]


def foxglove_available() -> bool:
    """Whether the Foxglove SDK (foxglove-sdk) is installed."""
    try:
        import foxglove  # noqa: F401
    except ImportError:
        return False
    return True


def __getattr__(name: str) -> Any:
    if name in _NAMES:
        return getattr(importlib.import_module(f".{_NAMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
