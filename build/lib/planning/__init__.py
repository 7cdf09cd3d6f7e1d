"""Exact 3D sampling-based planning (RRT, RRT*) for a UUV, in NED metres.

Imports numpy, scipy and fcl only.
"""

from planning.problem import PlanningProblem, PlanResult, PlanStats, PlanStatus, Tree, path_length
from planning.rrt import RRT
from planning.rrt_star import RRTStar
from planning.simplify import simplify_path
from planning.validity import ValidityChecker
from planning.world import World

__all__ = [
    "RRT",
    "PlanResult",
    "PlanStats",
    "PlanStatus",
    "PlanningProblem",
    "RRTStar",
    "Tree",
    "ValidityChecker",
    "World",
    "path_length",
    "simplify_path",
]
