"""uuv-mujoco: the paper's UUV on MuJoCo, with planning, LOS guidance and fuzzy/PD control.

Scripted runs::

    from uuv_mujoco import load_scenario, run_mission
    result = run_mission(load_scenario("models/scenarios/paper_mission.toml"), seed=7)
    print(result.metrics["success"], result.log.column("x")[-1])
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

__all__ = ["MissionResult", "Scenario", "Simulator", "VehicleConfig", "load_scenario",
           "plugin_library", "run_mission"]  # fmt: skip

if TYPE_CHECKING:
    from .mission import MissionResult, run_mission
    from .scenario import Scenario, load_scenario
    from .vehicle import Simulator, VehicleConfig

_LAZY = {
    "load_scenario": "scenario",
    "Scenario": "scenario",
    "run_mission": "mission",
    "MissionResult": "mission",
    "Simulator": "vehicle",
    "VehicleConfig": "vehicle",
}


def plugin_library() -> Path:
    """Path of the ``uuv.hydrodynamics`` plugin library (for C/C++, ``simulate``, or
    ``mujoco.mj_loadPluginLibrary``)."""
    from .vehicle.plugin import plugin_library as path

    return path()


def _headless_gl() -> None:
    # MuJoCo picks its OpenGL backend at its first import. Without a display the default
    # (glfw) cannot render, so offscreen EGL is the default there; MUJOCO_GL still wins.
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        os.environ.setdefault("MUJOCO_GL", "egl")


def _register_plugin() -> None:
    # `import uuv_mujoco` registers the plugin (an installed package also does at
    # `import mujoco`). Without a built library the pure-Python parts still import; building
    # a model then says what is missing.
    from .vehicle.plugin import PluginUnavailableError, load

    with contextlib.suppress(PluginUnavailableError):
        load()


_headless_gl()
_register_plugin()


def __getattr__(name: str) -> Any:
    # Lazy, so `uuv-sim --help` and the frames module stay quick to import.
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)
