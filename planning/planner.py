"""What RRT and RRT* share: settings, termination, steering and result assembly."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planning.nn import GridIndex
from planning.problem import PlanningProblem, PlanResult, PlanStats, PlanStatus, Tree
from planning.sampling import Sampler

FloatArray = NDArray[np.float64]


class SampleStream:
    """Planner samples, each with its nearest tree node.

    Samples are drawn `batch` at a time so that their nearest nodes come from one vectorised
    query (nn.plan_nearest); nodes added since are then checked one by one. A sample drawn for
    an informed ellipsoid that has shrunk since, and no longer holds it, is skipped: that
    keeps the samples uniform in the current one, and the skip is no planner iteration.
    """

    def __init__(
        self,
        sampler: Sampler,
        nn: GridIndex,
        batch: int = 32,
        best_path: Callable[[], FloatArray | None] | None = None,
    ) -> None:
        self.sampler, self.nn, self.size = sampler, nn, batch
        self.best_path = best_path  # for path-biased samples: read once per batch
        self._rows: list[list[float]] = []
        self._heur: list[float] = []
        self._b = 0
        self._focused = False

    def next(self, c_best: float = math.inf) -> tuple[float, float, float, int]:
        while True:
            b = self._b
            if b == len(self._rows):
                path = self.best_path() if self.best_path is not None else None
                X, self._heur = self.sampler.batch(self.size, c_best, path)
                self._focused = self.sampler.focused(c_best)
                self.nn.plan_nearest(X)
                self._rows, b = X.tolist(), 0
            self._b = b + 1
            if self._heur[b] <= c_best or not self._focused:
                x, y, z = self._rows[b]
                return x, y, z, self.nn.nearest_planned(b, x, y, z)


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
        xn: float,
        yn: float,
        zn: float,
        xr: float,
        yr: float,
        zr: float,
        step: float,
        tan_pitch: float,
        tilt: bool = True,
    ) -> tuple[float, float, float] | None:
        """Step from x_near toward x_rand by at most `step`; None if there is no flyable step.

        tilt: lean a too-steep direction onto the pitch cone (keeping its heading), spending
        the sample on a flyable edge instead of wasting it; else drop it. Plain floats: this
        runs once per iteration, where numpy's per-call cost on 3-vectors would dominate. Both
        ends in the box keep the new point in it (the box is convex; tilting shrinks dz).
        """
        dx, dy, dz = xr - xn, yr - yn, zr - zn
        h = math.hypot(dx, dy)
        lim = tan_pitch * h * (1 - 1e-9)
        steep = abs(dz) > lim
        if steep:
            if not tilt or h < 1e-9:
                return None
            dz = math.copysign(lim, dz)
        d = math.sqrt(h * h + dz * dz)
        if d < 1e-9:
            return None
        if d <= step and not steep:
            return xr, yr, zr  # the sample itself, bit-exact (the goal stays the goal)
        s = min(1.0, step / d)
        return xn + s * dx, yn + s * dy, zn + s * dz

    @staticmethod
    def extract_path(nodes: FloatArray, parents: NDArray[np.int64], leaf: int) -> FloatArray:
        idx = []
        i = leaf
        while i >= 0:
            idx.append(i)
            i = int(parents[i])
        return nodes[idx[::-1]].copy()

    @staticmethod
    def counters(problem: PlanningProblem) -> tuple[int, int]:
        """The checker's (fcl queries, validity calls) so far, to report a solve's share."""
        c = problem.checker
        return c.checks, c.state_calls + c.motion_calls

    def finish(
        self,
        problem: PlanningProblem,
        nodes: FloatArray,
        parents: NDArray[np.int64],
        n: int,
        goal_idx: int,
        stats: PlanStats,
        t0: float,
        counts0: tuple[int, int],
        costs: FloatArray | None = None,
    ) -> PlanResult:
        stats.solve_time = time.perf_counter() - t0
        checks, calls = self.counters(problem)
        stats.validity_checks = checks - counts0[0]
        stats.validity_calls = calls - counts0[1]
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
