"""Exact 3D sampling-based planning (RRT, RRT*) for a UUV, in NED metres.

Imports numpy, scipy and fcl only; OMPL's planners (planning.ompl_backend, "ompl:<Name>" in
resolve_planner) import the optional `ompl` wheel when first used.
"""

from planning.problem import PlanningProblem, PlanResult, PlanStats, PlanStatus, Tree, path_length
from planning.resolve import SolvesProblems, resolve_planner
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
    "SolvesProblems",
    "Tree",
    "ValidityChecker",
    "World",
    "path_length",
    "resolve_planner",
    "simplify_path",
]
