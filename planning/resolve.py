"""Planners by name, as a scenario names them: "rrt", "rrt_star" or "ompl:<Name>"."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from planning.problem import PlanningProblem, PlanResult
from planning.rrt import RRT
from planning.rrt_star import RRTStar


class SolvesProblems(Protocol):
    name: str

    def solve(
        self, problem: PlanningProblem, rng: np.random.Generator | None = None
    ) -> PlanResult: ...


def resolve_planner(algorithm: str, **settings: Any) -> SolvesProblems:
    """A planner object for `algorithm`, built with `settings` (range, goal_bias, max_time,
    max_iterations, and each planner's own). "ompl:<Name>" is any OMPL geometric planner, e.g.
    "ompl:BITstar"; it raises MissingOMPLError (an ImportError) when OMPL is not installed.
    """
    key = algorithm.strip()
    if key == "rrt":
        return RRT(**settings)
    if key == "rrt_star":
        return RRTStar(**settings)
    if key.startswith("ompl:"):
        from planning.ompl_backend import OMPLPlanner

        return OMPLPlanner(key.removeprefix("ompl:"), **settings)
    raise ValueError(
        f"unknown planner {algorithm!r}: use 'rrt', 'rrt_star' or 'ompl:<Name>', "
        "e.g. 'ompl:BITstar'"
    )
