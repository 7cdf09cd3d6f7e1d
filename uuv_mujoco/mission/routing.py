"""From a scenario to waypoints: the planner on the scenario's obstacles, then simplification.

Planning runs to an iteration budget, not a clock, so the same scenario and seed give the
same plan on any machine; the time budget is only a safety cap (hitting it is reported).
"""

from __future__ import annotations

import hashlib
import math
import pickle
from dataclasses import dataclass

import numpy as np

from planning import PlanStatus, path_length, simplify_path

from ..scenario import Scenario


@dataclass
class RoutePlan:
    status: PlanStatus
    waypoints: np.ndarray  # (N, 3) NED, the start first
    raw_path: np.ndarray
    cost: float
    raw_cost: float
    tree_nodes: np.ndarray
    tree_parents: np.ndarray
    iterations: int
    validity_checks: int
    time_to_first_solution: float | None
    planning_time_s: float
    algorithm: str
    seed: int
    hit_time_cap: bool = False

    def to_json(self) -> dict:
        return {
            "status": self.status.name,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "waypoints_ned": self.waypoints.tolist(),
            "cost": self.cost,
            "raw_cost": self.raw_cost,
            "raw_waypoints": len(self.raw_path),
            "tree_size": len(self.tree_nodes),
            "iterations": self.iterations,
            "validity_checks": self.validity_checks,
            "time_to_first_solution_s": self.time_to_first_solution,
            "planning_time_s": self.planning_time_s,
            "hit_time_cap": self.hit_time_cap,
        }


def plan_key(scenario: Scenario, seed: int | None = None) -> str | None:
    """A digest of everything ``plan_route(scenario, seed)`` reads, so two missions with the
    same key get the same plan (``run_missions`` plans such a group once); None when those
    inputs cannot be pickled (then nothing is shared). Keep it in step with ``plan_route``.
    """
    sc = scenario
    inputs = (
        sc.seed if seed is None else seed,
        sc.route,
        sc.workspace,
        sc.planner,
        sc.guidance.acceptance_radius,
        sc.known_obstacles(),
    )
    try:
        return hashlib.sha256(pickle.dumps(inputs, protocol=5)).hexdigest()
    except (pickle.PicklingError, TypeError, AttributeError):
        return None


def plan_route(scenario: Scenario, seed: int | None = None) -> RoutePlan:
    """Plan the scenario's route, or take its fixed waypoints as they are."""
    import time

    sc = scenario
    seed = sc.seed if seed is None else seed
    t0 = time.perf_counter()
    if sc.route.waypoints is not None:
        wps = np.asarray(sc.route.waypoints, dtype=float)
        cost = path_length(wps)
        empty = np.zeros((0, 3))
        return RoutePlan(
            PlanStatus.EXACT_SOLUTION,
            wps,
            wps,
            cost,
            cost,
            empty,
            np.zeros(0, int),
            0,
            0,
            None,
            0.0,
            "fixed",
            seed,
        )
    problem = sc.planning_problem(obstacles=sc.known_obstacles())  # [perception] map
    p = sc.planner
    planner = p.build()
    rng = np.random.default_rng(seed)
    res = planner.solve(problem, rng=rng)
    elapsed = time.perf_counter() - t0
    hit_cap = bool(getattr(res.stats, "hit_time_cap", False))
    if res.status is not PlanStatus.EXACT_SOLUTION:
        empty = np.zeros((0, 3))
        return RoutePlan(
            res.status,
            empty,
            empty,
            math.inf,
            math.inf,
            res.tree.nodes,
            res.tree.parents,
            res.stats.iterations,
            res.stats.validity_checks,
            None,
            elapsed,
            p.algorithm,
            seed,
            hit_cap,
        )
    path = res.path
    if p.simplify:
        min_seg = max(p.min_segment, sc.guidance.acceptance_radius)
        simple = simplify_path(
            path, problem, min_segment=min_seg, rng=np.random.default_rng(seed),
            max_rounds=p.simplify_rounds,
        )  # fmt: skip
        # Guard: fly the raw path rather than a simplified one that fails the exact check.
        if problem.is_path_valid(simple):
            path = simple
    return RoutePlan(
        res.status,
        path,
        res.path,
        path_length(path),
        res.cost,
        res.tree.nodes,
        res.tree.parents,
        res.stats.iterations,
        res.stats.validity_checks,
        res.stats.time_to_first_solution,
        time.perf_counter() - t0,
        p.algorithm,
        seed,
        hit_cap,
    )
