"""The vehicle: its MuJoCo model (5- or 6-DOF, from one MJCF), the hydrodynamics, the
simulator, the independent reference integration and open-loop runs.

Imports nothing from the scenario, mission, studies or viewer subpackages.
"""

from __future__ import annotations

from .model import VehicleConfig, build_vehicle
from .simulator import SimulationDivergedError, Simulator, VehicleState

__all__ = ["SimulationDivergedError", "Simulator", "VehicleConfig", "VehicleState", "build_vehicle"]
