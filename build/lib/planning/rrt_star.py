"""RRT* (Karaman & Frazzoli) with k-nearest rewiring and informed sampling (Gammell et al.).

k = ceil(k_rrt log n) with OMPL's constant k_rrt = rewire_factor * (e + e / d): the classic
smaller k gave paths about 2 % longer on the benchmark. Collision checks are delayed until a
candidate could improve a cost (OMPL's delayCC), and a motion found invalid while choosing the
parent is not checked again when rewiring (segments are symmetric).
"""

from __future__ import annotations

import math
import time

import numpy as np

from planning.nn import NearestNeighbors
from planning.planner import Planner
from planning.problem import PlanningProblem, PlanResult, PlanStats
from planning.sampling import Sampler


class RRTStar(Planner):
    name = "rrt_star"

    def __init__(
        self,
        range: float | None = None,
        goal_bias: float = 0.05,
        max_time: float | None = 2.0,
        max_iterations: int | None = None,
        rewire_factor: float = 1.1,
        informed: bool = True,
        depth_weight: float | None = None,
    ) -> None:
        super().__init__(range, goal_bias, max_time, max_iterations)
        self.rewire_factor = float(rewire_factor)
        self.informed = informed
        # Neighbour metric stretches depth by this factor (None: 1 / tan(pitch_limit)), so the
        # k nearest are mostly shallow, i.e. flyable, connections.
        self.depth_weight = depth_weight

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
        tan_pitch = checker.tan_pitch
        collides = checker.capsule_collides
        motion_ok = checker.motion_from_valid
        k_rrt = self.rewire_factor * (math.e + math.e / 3.0)
        sampler = Sampler(rng, problem.bounds_min, problem.bounds_max)
        lam = self.depth_weight if self.depth_weight is not None else 1.0 / tan_pitch
        nn = NearestNeighbors(weights=np.array([1.0, 1.0, max(lam, 1.0)]))
        cap = len(nn.points)
        parents = np.full(cap, -1, dtype=np.int64)
        costs = np.zeros(cap)
        children: list[list[int]] = [[]]
        nn.add(start)
        stats = PlanStats()
        goal_idx = -1
        best = math.inf
        it = 0
        steer = self.steer
        goal_bias = self.goal_bias
        informed = self.informed

        def add_node(x: np.ndarray, parent: int, cost: float) -> int:
            nonlocal parents, costs
            i = nn.add(x)
            if i >= len(parents):
                parents = np.concatenate([parents, np.full(len(parents), -1, dtype=np.int64)])
                costs = np.concatenate([costs, np.zeros(len(costs))])
            parents[i] = parent
            costs[i] = cost
            children.append([])
            children[parent].append(i)
            return i

        def reparent(i: int, new_parent: int, new_cost: float) -> None:
            children[int(parents[i])].remove(i)
            children[new_parent].append(i)
            parents[i] = new_parent
            delta = costs[i] - new_cost
            # Every descendant's cost-to-come drops by the same amount.
            stack = [i]
            sub: list[int] = []
            while stack:
                j = stack.pop()
                sub.append(j)
                stack.extend(children[j])
            costs[sub] -= delta

        while it < it_end and time.perf_counter() < t_end:
            it += 1
            if sampler.coin() < goal_bias:
                x_rand = goal
            elif informed and goal_idx >= 0:
                x_rand = sampler.informed(start, goal, best)
            else:
                x_rand = sampler.uniform()
            i_near = nn.nearest(x_rand)
            x_near = nn.points[i_near]
            x_new = steer(x_near, x_rand, step, tan_pitch)
            if x_new is None or not motion_ok(x_near, x_new):
                continue
            n = nn.n
            k = min(n, math.ceil(k_rrt * math.log(n + 1)))
            nbr, _ = nn.k_nearest(x_new, k)
            nbr_pts = nn.points[nbr]
            dist = np.sqrt(np.einsum("ij,ij->i", nbr_pts - x_new, nbr_pts - x_new))
            fly = checker.flyable_many(x_new, nbr_pts)
            via = costs[nbr] + dist
            d_near = float(np.linalg.norm(x_new - x_near))
            parent, c_new = i_near, float(costs[i_near]) + d_near
            blocked: set[int] = set()
            # Cheapest valid parent first; stop at the first that works (delayed checking).
            for j in np.argsort(via, kind="stable"):
                if via[j] >= c_new:
                    break
                i = int(nbr[j])
                if i == i_near:
                    break
                if not fly[j]:
                    continue
                if collides(nbr_pts[j], x_new):
                    blocked.add(i)
                    continue
                parent, c_new = i, float(via[j])
                break
            i_new = add_node(x_new, parent, c_new)
            # Rewire neighbours through the new node when that is cheaper.
            for j in np.flatnonzero(fly & (c_new + dist < costs[nbr])):
                i = int(nbr[j])
                if i == parent or i in blocked:
                    continue
                c_i = c_new + float(dist[j])
                if c_i >= costs[i]:  # an earlier rewire may already have improved it
                    continue
                # The edge to i_near was checked on the way in (segments are symmetric).
                if i != i_near and collides(x_new, nbr_pts[j]):
                    continue
                reparent(i, i_new, c_i)
            # The goal joins the tree as a node, so later rewiring keeps improving it.
            if goal_idx < 0:
                d_goal = float(np.linalg.norm(goal - x_new))
                if d_goal < 1e-9:
                    goal_idx = i_new
                elif d_goal <= step and motion_ok(x_new, goal):
                    goal_idx = add_node(goal.copy(), i_new, c_new + d_goal)
                if goal_idx >= 0:
                    stats.time_to_first_solution = time.perf_counter() - t0
                    stats.iterations_to_first_solution = it
            if goal_idx >= 0:
                best = float(costs[goal_idx])
        stats.iterations = it
        return self.finish(problem, nn.points, parents, nn.n, goal_idx, stats, t0, checks0, costs)
