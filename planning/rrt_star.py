"""RRT* (Karaman & Frazzoli) with k-nearest rewiring and informed sampling (Gammell et al.).

k = ceil(k_rrt log n) with OMPL 2's constant k_rrt = rewire_factor * 2^(d+1) e (1 + 1/d), at
rewire_factor 0.3 (OMPL's default is 1.1): large neighbourhoods are what make RRT* paths
short per iteration (e (1 + 1/d), OMPL's constant before 1.5, gave paths ~1 % longer on the
benchmark), and two additions let a smaller k do as well: after choosing a parent, its
ancestors are tried as the parent (Quick-RRT*, Jeong et al. 2019), and once solved a share of
the samples is drawn near the best path (as RRT*-Smart's beacons, Nasir et al. 2013).
Collision checks are delayed until a candidate could improve a cost (OMPL's delayCC): parents
are tried cheapest first and only until one is valid, a rewire is checked only if it lowers
a cost, and a motion found invalid while choosing the parent is not checked again when
rewiring. Every edge in the tree passed the checker's exact pitch test and swept-capsule
query when it was made.

The loop is written for CPython: scalars stay Python floats (a numpy call on a 3-vector costs
~1 us), samples and their nearest nodes come in batches, and the k neighbours are handled
with a few vectorised numpy calls.
"""

from __future__ import annotations

import math
import time

import numpy as np

from planning.nn import GridIndex
from planning.planner import Planner, SampleStream
from planning.problem import PlanningProblem, PlanResult, PlanStats, Tree
from planning.sampling import Sampler

BATCH = 64  # samples drawn ahead
K_RRT_3D = 2**4 * math.e * (1 + 1 / 3)  # OMPL 2's k-nearest constant for d = 3, before the factor


class RRTStar(Planner):
    name = "rrt_star"

    def __init__(
        self,
        range: float | None = None,
        goal_bias: float = 0.05,
        max_time: float | None = 2.0,
        max_iterations: int | None = None,
        rewire_factor: float = 0.3,
        informed: bool = True,
        depth_weight: float | None = 1.0,
        tilt: bool = False,
        ancestors: int = 2,
        path_bias: float = 0.2,
        path_sigma: float | None = None,
    ) -> None:
        super().__init__(range, goal_bias, max_time, max_iterations)
        if rewire_factor <= 0:
            raise ValueError("rewire_factor must be > 0")
        self.rewire_factor = float(rewire_factor)
        self.informed = informed
        # The neighbour metric may stretch depth by this factor (None: 1 / tan(pitch_limit)),
        # so that the nearest and the k nearest are mostly shallow, flyable connections. With
        # k this large it buys no shorter paths on the benchmark, so the default is Euclidean.
        self.depth_weight = depth_weight
        # Lean too-steep steps onto the pitch cone instead of dropping them, as RRT does. Off
        # by default: on the benchmark it adds ~60 % more (costly) nodes for no shorter path.
        self.tilt = tilt
        # After choosing a parent, try up to this many of its ancestors as the parent instead
        # (Quick-RRT*, Jeong et al. 2019): by the triangle inequality a valid edge to one is
        # shorter, and paths tighten around obstacles many iterations sooner.
        self.ancestors = int(ancestors)
        # Once solved, draw this share of the informed samples near the best path, with this
        # spread (m; None: half the inflated vehicle radius, the scale of the corrections a
        # taut path still needs): its vertices then settle on the obstacles' tangent points
        # far sooner than with uniform samples alone (raw length -0.15 m at 16k iterations).
        if not 0 <= path_bias < 1:
            raise ValueError("path_bias must be in [0, 1)")
        self.path_bias, self.path_sigma = float(path_bias), path_sigma

    def solve(
        self,
        problem: PlanningProblem,
        rng: np.random.Generator | None = None,
        tree: Tree | None = None,
    ) -> PlanResult:
        """Plan; with ``tree`` (a result's tree rooted at this problem's start, every edge
        valid for this problem: the same World and clearance) grow it on instead of a new one.
        """
        rng = rng if rng is not None else np.random.default_rng(0)
        t0 = time.perf_counter()
        checker = problem.checker
        counts0 = self.counters(problem)
        bad = problem.check_endpoints()
        if bad is not None:
            return bad
        step = self.resolve_range(problem)
        t_end, it_end = self.deadline()
        gx, gy, gz = (float(v) for v in problem.goal)
        tan_pitch = checker.tan_pitch
        free = checker.segment_free
        k_rrt = self.rewire_factor * K_RRT_3D
        lo, hi = problem.bounds_min, problem.bounds_max
        sigma = self.path_sigma
        if sigma is None:
            sigma = max(0.5 * problem.inflated_radius, 1e-3 * float(np.linalg.norm(hi - lo)))
        sampler = Sampler(
            rng, lo, hi, problem.start, problem.goal, self.goal_bias, self.informed,
            self.path_bias, sigma,
        )  # fmt: skip
        lam = self.depth_weight if self.depth_weight is not None else 1.0 / tan_pitch
        wz = max(lam, 1.0)
        nn = GridIndex(lo, hi, (1.0, 1.0, wz))
        px, py, pz = nn.px, nn.py, nn.pz
        # Squared scaled offsets @ M -> (squared length, tan^2 h^2 - dz^2): two numpy calls give
        # every neighbour's edge length and whether it is flyable (>= 0); the margin keeps the
        # vectorised test no looser than the checker's.
        t2 = (tan_pitch * (1 - 1e-9)) ** 2
        M = np.array([[1.0, t2], [1.0, t2], [1 / wz**2, -1 / wz**2]])
        parents = np.full(len(nn.P), -1, dtype=np.int64)
        costs = np.zeros(len(nn.P))
        children: list[list[int]] = [[]]
        nn.add(*(float(v) for v in problem.start))
        stats = PlanStats()
        goal_idx = -1
        best = math.inf
        it = 0
        steer, tilt, hypot, informed = self.steer, self.tilt, math.hypot, self.informed
        clock = time.perf_counter
        ancestors = self.ancestors

        def add_node(x: float, y: float, z: float, parent: int, cost: float) -> int:
            nonlocal parents, costs
            i = nn.add(x, y, z)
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
            if not children[i]:
                costs[i] = new_cost
                return
            # Every descendant's cost-to-come drops by the same amount.
            delta = costs[i] - new_cost
            stack = [i]
            sub: list[int] = []
            while stack:
                j = stack.pop()
                sub.append(j)
                stack.extend(children[j])
            costs[sub] -= delta

        def best_path() -> np.ndarray | None:
            return None if goal_idx < 0 else self.extract_path(nn.P, parents, goal_idx)

        if tree is not None and tree.costs is not None:  # its nodes keep their indices
            if not np.array_equal(tree.nodes[0], problem.start):
                raise ValueError("the tree to grow on is not rooted at the start")
            # Rewiring gives nodes later parents: every node first, then the links.
            for xi, yi, zi in tree.nodes[1:].tolist():
                nn.add(xi, yi, zi)
            m = len(tree.nodes)
            if m > len(parents):
                grow = m - len(parents)
                parents = np.concatenate([parents, np.full(grow, -1, dtype=np.int64)])
                costs = np.concatenate([costs, np.zeros(grow)])
            parents[:m], costs[:m] = tree.parents, tree.costs
            children.extend([] for _ in range(m - 1))
            for i in range(1, m):
                children[int(tree.parents[i])].append(i)
        stream = SampleStream(sampler, nn, BATCH, best_path)
        # The clock is read at each iteration and before each collision check within one (the
        # parent's, the ancestors', the rewires'): an iteration near a mapped field made up to
        # 35. Past the deadline the iteration ends with what it has (the new node joins on
        # the valid edge found so far; rewiring only lowers costs). A deadline that does not
        # bind changes nothing: with max_iterations binding first, the same tree.
        while it < it_end and clock() < t_end:
            it += 1
            xr, yr, zr, i_near = stream.next(best if informed else math.inf)
            xn, yn, zn = px[i_near], py[i_near], pz[i_near]
            new = steer(xn, yn, zn, xr, yr, zr, step, tan_pitch, tilt)
            if new is None:
                continue
            x, y, z = new
            # The box is convex, so only pitch (exactly as the checker tests it) and the
            # capsule are left.
            if abs(z - zn) > tan_pitch * hypot(x - xn, y - yn) or not free(xn, yn, zn, x, y, z):
                continue
            n = nn.n
            nbr, T = nn.knn(x, y, z, math.ceil(k_rrt * math.log(n + 1)))
            A = (T * T) @ M
            dist = np.sqrt(A[:, 0])
            dist[A[:, 1] < 0.0] = math.inf  # too steep: never a parent or a rewire
            c_nbr = costs.take(nbr)
            via = c_nbr + dist
            parent = i_near
            c_new = float(costs[i_near]) + math.dist((xn, yn, zn), (x, y, z))
            blocked: list[int] = []
            # Cheapest valid parent first; stop at the first that works (delayed checking).
            j = int(via.argmin())
            while via[j] < c_new and clock() < t_end:
                i = int(nbr[j])
                xi, yi, zi = px[i], py[i], pz[i]
                if abs(z - zi) <= tan_pitch * hypot(x - xi, y - yi) and free(xi, yi, zi, x, y, z):
                    parent, c_new = i, float(via[j])
                    break
                blocked.append(i)
                via[j] = math.inf
                j = int(via.argmin())
            # Ancestor shortcut (Quick-RRT*): a valid edge to the parent's parent is shorter.
            q = int(parents[parent])
            for _ in range(ancestors):
                if q < 0:
                    break
                xq, yq, zq = px[q], py[q], pz[q]
                c_q = float(costs[q]) + math.dist((xq, yq, zq), (x, y, z))
                if (
                    c_q >= c_new
                    or abs(z - zq) > tan_pitch * hypot(x - xq, y - yq)
                    or clock() >= t_end
                    or not free(xq, yq, zq, x, y, z)
                ):
                    break
                parent, c_new = q, c_q
                q = int(parents[q])
            i_new = add_node(x, y, z, parent, c_new)
            # Rewire neighbours through the new node when that is cheaper.
            for j in (dist < c_nbr - c_new).nonzero()[0].tolist():
                i = int(nbr[j])
                if i == parent or i in blocked:
                    continue
                c_i = c_new + float(dist[j])
                if c_i >= costs[i]:  # an earlier rewire may already have improved it
                    continue
                xi, yi, zi = px[i], py[i], pz[i]
                if abs(zi - z) > tan_pitch * hypot(xi - x, yi - y):
                    continue
                # The edge to i_near was checked on the way in (segments are symmetric).
                if i != i_near:
                    if clock() >= t_end:
                        break
                    if not free(x, y, z, xi, yi, zi):
                        continue
                reparent(i, i_new, c_i)
            # The goal joins the tree as a node, so later rewiring keeps improving it.
            if goal_idx < 0:
                d_goal = math.dist((x, y, z), (gx, gy, gz))
                if d_goal < 1e-9:
                    goal_idx = i_new
                elif (
                    d_goal <= step
                    and abs(gz - z) <= tan_pitch * hypot(gx - x, gy - y)
                    and free(x, y, z, gx, gy, gz)
                ):
                    goal_idx = add_node(gx, gy, gz, i_new, c_new + d_goal)
                if goal_idx >= 0:
                    stats.time_to_first_solution = time.perf_counter() - t0
                    stats.iterations_to_first_solution = it
                    sampler.goal_bias = 0.0  # the goal is in the tree: sample elsewhere (as OMPL)
            if goal_idx >= 0:
                best = float(costs[goal_idx])
        stats.iterations = it
        stats.hit_time_cap = it < it_end and time.perf_counter() >= t_end
        return self.finish(problem, nn.P, parents, nn.n, goal_idx, stats, t0, counts0, costs)
