"""Missions: plan a route, fly it closed loop, log every step, score it, write the run.

from uuv_mujoco.mission import run_mission
result = run_mission(scenario, seed=7)
"""

from __future__ import annotations

from .batch_flights import run_missions
from .flight import Flight, ProgressFn, run_mission
from .log import COLUMNS, MissionLog
from .result import MissionEvent, MissionResult
from .routing import RoutePlan, plan_key, plan_route

__all__ = [
    "COLUMNS",
    "Flight",
    "MissionEvent",
    "MissionLog",
    "MissionResult",
    "ProgressFn",
    "RoutePlan",
    "plan_key",
    "plan_route",
    "run_mission",
    "run_missions",
]
