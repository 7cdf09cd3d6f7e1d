"""Scenarios: the TOML schema, loading into a frozen ``Scenario``, obstacles, and the scene.

from uuv_mujoco.scenario import load_scenario
sc = load_scenario("models/scenarios/paper_mission.toml")
"""

from __future__ import annotations

from .errors import FieldError, ScenarioError, ScenarioWarning
from .loader import load_scenario, scenario_from_dict
from .settings import (
    ControllerSettings,
    GuidanceSettings,
    InitialState,
    MissionSettings,
    PlannerSettings,
    Route,
    Scenario,
    SurgeSettings,
    TimingSettings,
    VehicleSettings,
    Workspace,
)

__all__ = [
    "ControllerSettings",
    "FieldError",
    "GuidanceSettings",
    "InitialState",
    "MissionSettings",
    "PlannerSettings",
    "Route",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "SurgeSettings",
    "TimingSettings",
    "VehicleSettings",
    "Workspace",
    "load_scenario",
    "scenario_from_dict",
]
