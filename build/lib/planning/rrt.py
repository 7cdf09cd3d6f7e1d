"""RRT (LaValle): grow one tree from the start until it reaches the goal exactly."""

from __future__ import annotations

import time

import numpy as np

from planning.nn import NearestNeighbors
from planning.planner import Planner
from planning.problem import PlanningProblem, PlanResult, PlanStats
from planning.sampling import Sampler


class RRT(Planner):
    """Returns at the first solution, like OMPL's RRT."""

    name = "rrt"

    def solve(self, problem: PlanningProblem, rng: np.random.Generator | None = None) -> PlanResult:
        rng = rng if rng is not None else np.random.default_rng(0)
        t0 = time.perf_counter()
        checker = problem.checker
        checks0 = checker.checks
        bad = problem.check_endpoints()
        if bad is not None:
            return bad
        step = self.resolve_range(problem)
        t_end, it_end = self.deadline()
        start, goal = problem.start, problem.goal
        sampler = Sampler(rng, problem.bounds_min, problem.bounds_max)
        nn = NearestNeighbors()
        parents = np.full(nn.points.shape[0], -1, dtype=np.int64)
        nn.add(start)
        stats = PlanStats()
        goal_idx = -1
        it = 0
        while it < it_end and time.perf_counter() < t_end:
            it += 1
            x_rand = goal if sampler.coin() < self.goal_bias else sampler.uniform()
            i_near = nn.nearest(x_rand)
            x_near = nn.points[i_near]
            x_new = self.steer(x_near, x_rand, step, checker.tan_pitch)
            if x_new is None or not checker.motion_from_valid(x_near, x_new):
                continue
            i_new = nn.add(x_new)
            if i_new >= len(parents):
                parents = np.concatenate([parents, np.full(len(parents), -1, dtype=np.int64)])
            parents[i_new] = i_near
            d_goal = float(np.linalg.norm(goal - x_new))
            if d_goal < 1e-9:
                goal_idx = i_new
            elif d_goal <= step and checker.motion_from_valid(x_new, goal):
                goal_idx = nn.add(goal)
                if goal_idx >= len(parents):
                    parents = np.concatenate([parents, np.full(len(parents), -1, dtype=np.int64)])
                parents[goal_idx] = i_new
            if goal_idx >= 0:
                stats.time_to_first_solution = time.perf_counter() - t0
                stats.iterations_to_first_solution = it
                break
        stats.iterations = it
        return self.finish(problem, nn.points, parents, nn.n, goal_idx, stats, t0, checks0)
