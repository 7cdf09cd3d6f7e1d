"""What a discrete motion check misses and the exact one does not (reported by planning.bench).

A thin wall that OMPL's DiscreteMotionValidator steps over, and how far that check lets the
clearance fall at box corners; plus why a path fails the exact check (collision or pitch).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from planning.bench_world import bench_problem
from planning.problem import PlanningProblem
from planning.world import World

RESOLUTION = 0.5  # OMPL discrete motion check step (m)


def min_clearance(problem: PlanningProblem, path: np.ndarray, step: float = 0.01) -> float:
    """Smallest obstacle distance from the vehicle centre along a path, densely sampled."""
    pts = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(2, math.ceil(float(np.linalg.norm(b - a)) / step) + 1)
        pts.append(a + np.linspace(0, 1, n)[1:, None] * (b - a))
    return float(problem.world.distances(np.concatenate(pts)).min())


def path_failure(problem: PlanningProblem, path: np.ndarray) -> str | None:
    """None if the path passes the exact check, else why its first bad part fails it:
    "pitch" (an edge climbs or dives too steeply), "bounds" or "collision"."""
    P = np.asarray(path, dtype=float)
    if len(P) == 0:
        return "empty"
    for i in range(len(P)):
        why = problem.explain_invalid_state(P[i])
        if why is not None:
            return "bounds" if why.startswith("outside bounds") else "collision"
        if i + 1 < len(P) and not problem.checker.motion_from_valid(P[i], P[i + 1]):
            why = problem.explain_invalid_motion(P[i], P[i + 1]) or ""
            return "pitch" if "pitch limit" in why else "collision"
    return None


def discrete_motion_ok(problem: PlanningProblem, a: np.ndarray, b: np.ndarray, step: float) -> bool:
    """OMPL's DiscreteMotionValidator: states every `step` and the end, not the start."""
    n = math.ceil(float(np.linalg.norm(b - a)) / step)
    return all(problem.is_state_valid(a + (j / n) * (b - a)) for j in range(1, n + 1))


def _ompl_checks(problem: PlanningProblem, a: np.ndarray, b: np.ndarray) -> dict[str, bool]:
    """OMPL's own checkMotion on a -> b, as the bench sets OMPL up: discrete and exact."""
    from ompl import util as ou

    from planning.ompl_backend import setup

    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    out = {}
    for key, motion in (("ompl_check_passes", "discrete"), ("ompl_exact_check_passes", "exact")):
        ss = setup(problem, motion, RESOLUTION)
        si = ss.getSpaceInformation()
        si.setup()
        sa, sb = si.allocState(), si.allocState()
        for i in range(3):
            sa[i], sb[i] = float(a[i]), float(b[i])
        out[key] = bool(si.checkMotion(sa, sb))
    return out


def thin_wall(use_ompl: bool) -> dict[str, Any]:
    r, t, delta = 0.2, 0.05, RESOLUTION
    w = World()
    w.add_box((0.0, 0.0, 5.0), (t, 10.0, 10.0))  # wall across x = 0
    problem = PlanningProblem(
        w, (-3, 0, 5), (3, 0, 5), (-5, -5, 0), (5, 5, 10), vehicle_radius=r, clearance=0.0
    )
    # 1.48 m < 3 delta, so 3 steps: samples at x = -0.74, -0.247, 0.247, 0.74, each at least
    # 0.22 m from a wall face (> r), while the swept sphere cuts straight through the wall.
    a, b = np.array([-0.74, 0.0, 5.0]), np.array([0.74, 0.0, 5.0])
    out: dict[str, Any] = {
        "vehicle_radius": r,
        "wall_thickness": t,
        "resolution": delta,
        "edge": [a.tolist(), b.tolist()],
        "samples_clear": bool(
            all(problem.is_state_valid(a + f * (b - a)) for f in (0, 1 / 3, 2 / 3, 1))
        ),
        "discrete_check_passes": discrete_motion_ok(problem, a, b, delta),
        "ours_passes": problem.is_motion_valid(a, b),
        "ours_reason": problem.explain_invalid_motion(a, b),
    }
    if use_ompl:
        out |= _ompl_checks(problem, a, b)
    return out


def corner_grazing(n_edges: int = 2000, seed: int = 0) -> dict[str, Any]:
    """Edges aimed past box corners of the bench world: how close do discrete-valid ones get?"""
    problem = bench_problem()
    rng = np.random.default_rng(seed)
    R = problem.inflated_radius
    boxes = [o for o in problem.world.obstacles if o.kind == "box"]
    worst, passed_discrete, rejected_exact = math.inf, 0, 0
    for _ in range(n_edges):
        box = boxes[rng.integers(len(boxes))]
        h = np.array([box.params["sx"], box.params["sy"], box.params["sz"]]) / 2
        corner = box.center + box.rotation @ (h * rng.choice([-1.0, 1.0], size=3))
        # A random line passing about R from the corner, pointing away from the box centre.
        out_dir = corner - box.center
        out_dir /= np.linalg.norm(out_dir)
        u = rng.standard_normal(3)
        u -= u.dot(out_dir) * out_dir
        u /= np.linalg.norm(u)
        foot = corner + out_dir * R * rng.uniform(0.9, 1.02)
        length = rng.uniform(1.0, 6.0)
        a, b = foot - u * length * rng.uniform(0.2, 0.8), foot + u * length
        if not (problem.is_state_valid(a) and problem.is_state_valid(b)):
            continue
        if not discrete_motion_ok(problem, a, b, RESOLUTION):
            continue
        passed_discrete += 1
        seg = np.stack([a, b])
        clr = min_clearance(problem, seg, step=0.005)
        worst = min(worst, clr)
        rejected_exact += int(not problem.checker.motion_from_valid(a, b))
    return {
        "edges_passing_discrete_check": passed_discrete,
        "of_those_rejected_by_exact_check": rejected_exact,
        "required_clearance": R,
        "worst_clearance": worst,
        "worst_intrusion_m": R - worst,
        "analytic_worst_at_a_corner_m": R - math.sqrt(max(R**2 - (RESOLUTION / 2) ** 2, 0.0)),
    }
