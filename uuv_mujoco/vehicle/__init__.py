"""The vehicle: its MuJoCo model (5- or 6-DOF, from one MJCF), the hydrodynamics (the engine
plugin, and the Python kernels it is tested against), the simulator, the independent
reference integration and open-loop runs.

Imports nothing from the scenario, mission, studies or viewer subpackages. Lazy, because the
plugin's entry point imports ``vehicle.plugin`` while ``import mujoco`` is still running.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .model import VehicleConfig, build_vehicle
    from .simulator import SimulationDivergedError, Simulator, VehicleState

__all__ = ["SimulationDivergedError", "Simulator", "VehicleConfig", "VehicleState", "build_vehicle"]
_LAZY = {
    "VehicleConfig": "model",
    "build_vehicle": "model",
    "SimulationDivergedError": "simulator",
    "Simulator": "simulator",
    "VehicleState": "simulator",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)
