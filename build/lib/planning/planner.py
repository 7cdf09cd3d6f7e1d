"""What RRT and RRT* share: settings, termination, steering and result assembly."""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from planning.problem import PlanningProblem, PlanResult, PlanStats, PlanStatus, Tree

FloatArray = NDArray[np.float64]


class Planner:
    """Base for tree planners.

    range: longest edge added per iteration (m); None -> 0.2 x the workspace diagonal
    (OMPL's default). goal_bias: probability of sampling the goal. At least one of
    max_time (s) and max_iterations must be set.
    """

    name = "planner"

    def __init__(
        self,
        range: float | None = None,
        goal_bias: float = 0.05,
        max_time: float | None = 2.0,
        max_iterations: int | None = None,
    ) -> None:
        if max_time is None and max_iterations is None:
            raise ValueError("set max_time and/or max_iterations")
        if range is not None and range <= 0:
            raise ValueError("range must be > 0")
        if not 0 <= goal_bias <= 1:
            raise ValueError("goal_bias must be in [0, 1]")
        self.range = range
        self.goal_bias = float(goal_bias)
        self.max_time = max_time
        self.max_iterations = max_iterations

    def resolve_range(self, problem: PlanningProblem) -> float:
        if self.range is not None:
            return float(self.range)
        return 0.2 * float(np.linalg.norm(problem.bounds_max - problem.bounds_min))

    def deadline(self) -> tuple[float, int]:
        t_end = math.inf if self.max_time is None else time.perf_counter() + self.max_time
        it_end = self.max_iterations if self.max_iterations is not None else 2**62
        return t_end, it_end

    @staticmethod
    def steer(
        x_near: FloatArray, x_rand: FloatArray, step: float, tan_pitch: float
    ) -> FloatArray | None:
        """Step from x_near toward x_rand by at most `step`, tilted onto the pitch cone.

        Leaning a too-steep direction down to the pitch limit (keeping its heading) spends the
        sample on a flyable edge instead of wasting it; a purely vertical one is dropped.
        """
        dx, dy, dz = (float(v) for v in (x_rand - x_near))
        h = math.hypot(dx, dy)
        lim = tan_pitch * h * (1 - 1e-9)
        if abs(dz) > lim:
            if h < 1e-9:
                return None
            dz = math.copysign(lim, dz)
        d = math.sqrt(h * h + dz * dz)
        if d < 1e-9:
            return None
        s = min(1.0, step / d)
        return np.array([x_near[0] + s * dx, x_near[1] + s * dy, x_near[2] + s * dz])

    @staticmethod
    def extract_path(nodes: FloatArray, parents: NDArray[np.int64], leaf: int) -> FloatArray:
        idx = []
        i = leaf
        while i >= 0:
            idx.append(i)
            i = int(parents[i])
        return nodes[idx[::-1]].copy()

    def finish(
        self,
        problem: PlanningProblem,
        nodes: FloatArray,
        parents: NDArray[np.int64],
        n: int,
        goal_idx: int,
        stats: PlanStats,
        t0: float,
        checks0: int,
        costs: FloatArray | None = None,
    ) -> PlanResult:
        stats.solve_time = time.perf_counter() - t0
        stats.validity_checks = problem.checker.checks - checks0
        stats.tree_size = n
        tree = Tree(
            nodes[:n].copy(), parents[:n].copy(), None if costs is None else costs[:n].copy()
        )
        if goal_idx < 0:
            return PlanResult(PlanStatus.TIMEOUT, tree=tree, stats=stats, message="no solution")
        path = self.extract_path(nodes, parents, goal_idx)
        path[-1] = problem.goal  # the goal node is the goal exactly; keep it bit-exact
        cost = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        return PlanResult(PlanStatus.EXACT_SOLUTION, path=path, cost=cost, tree=tree, stats=stats)
