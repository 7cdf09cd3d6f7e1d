"""Benchmark: our RRT / RRT* against OMPL 2.x on the same world and state validity.

    python -m planning.bench [--json FILE] [--seeds N] [--budgets 0.5,2,5] [--no-ompl]

OMPL plans over our state-validity checker (same sphere, bounds and rock interior) with its
own discrete motion check at 0.5 m resolution; ours checks each edge exactly (swept capsule)
and also enforces the pitch limit, which OMPL is not told about. Each OMPL run is a separate
process because OMPL's RNG seed can only be set once per process. Also reported: a thin wall
that OMPL's discrete check steps over, and how far that check lets clearance fall at corners.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from planning.bench_world import BOUNDS_MAX, BOUNDS_MIN, bench_problem
from planning.problem import PlanningProblem, path_length
from planning.rrt import RRT
from planning.rrt_star import RRTStar
from planning.simplify import simplify_path
from planning.world import World

RESOLUTION = 0.5  # OMPL discrete motion check step (m)
MIN_SEGMENT = 2.0  # our simplifier's shortest segment (an LOS acceptance radius)
OMPL_PLANNERS = ("RRT", "RRTstar", "InformedRRTstar")


def have_ompl() -> bool:
    try:
        import ompl.base
        import ompl.geometric  # noqa: F401
    except Exception:
        return False
    return True


def default_range() -> float:
    return 0.2 * float(np.linalg.norm(np.subtract(BOUNDS_MAX, BOUNDS_MIN)))


def min_clearance(problem: PlanningProblem, path: np.ndarray, step: float = 0.01) -> float:
    """Smallest obstacle distance from the vehicle centre along a path, densely sampled."""
    pts = [path[:1]]
    for a, b in itertools.pairwise(path):
        n = max(2, math.ceil(float(np.linalg.norm(b - a)) / step) + 1)
        pts.append(a + np.linspace(0, 1, n)[1:, None] * (b - a))
    return float(problem.world.distances(np.concatenate(pts)).min())


# ---- ours ---------------------------------------------------------------------------------
def run_ours(name: str, seed: int, budget: float) -> dict[str, Any]:
    problem = bench_problem()
    cls = {"rrt": RRT, "rrt_star": RRTStar}[name]
    planner = cls(range=default_range(), goal_bias=0.05, max_time=budget)
    res = planner.solve(problem, rng=np.random.default_rng(seed))
    out: dict[str, Any] = {"solved": res.solved, "iterations": res.stats.iterations}
    out["iterations_per_s"] = res.stats.iterations / max(res.stats.solve_time, 1e-9)
    if res.solved:
        simp = simplify_path(res.path, problem, MIN_SEGMENT, rng=np.random.default_rng(seed))
        out |= {
            "first_solution_ms": 1e3 * (res.stats.time_to_first_solution or 0.0),
            "length": res.cost,
            "length_simplified": path_length(simp),
            "waypoints_simplified": len(simp),
            "exact_valid": problem.is_path_valid(simp) and problem.is_path_valid(res.path),
        }
    return out


# ---- OMPL ---------------------------------------------------------------------------------
def _ompl_setup(problem: PlanningProblem, resolution: float) -> tuple[Any, Any]:
    from ompl import base as ob
    from ompl import geometric as og

    space = ob.RealVectorStateSpace(3)
    bounds = ob.RealVectorBounds(3)
    for i in range(3):
        bounds.setLow(i, float(problem.bounds_min[i]))
        bounds.setHigh(i, float(problem.bounds_max[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    check = problem.checker.is_state_valid
    ss.setStateValidityChecker(lambda s: check((s[0], s[1], s[2])))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
    return ss, space


def run_ompl(name: str, seed: int, budget: float) -> dict[str, Any]:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.RNG.setSeed(seed + 1)  # OMPL treats 0 as "pick one"
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    problem = bench_problem()
    ss, space = _ompl_setup(problem, RESOLUTION)
    si = ss.getSpaceInformation()
    start, goal = space.allocState(), space.allocState()
    for i in range(3):
        start[i], goal[i] = float(problem.start[i]), float(problem.goal[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = getattr(og, name)(si)
    planner.setRange(default_range())
    if hasattr(planner, "setGoalBias"):
        planner.setGoalBias(0.05)
    ss.setPlanner(planner)
    ss.setup()
    t0 = time.perf_counter()
    status = ss.solve(budget)
    elapsed = time.perf_counter() - t0
    solved = bool(ss.haveExactSolutionPath())
    out: dict[str, Any] = {"solved": solved, "status": status.asString()}
    iters = planner.numIterations() if hasattr(planner, "numIterations") else None
    out["iterations"] = iters
    out["iterations_per_s"] = None if iters is None else iters / max(elapsed, 1e-9)
    if solved:
        path = ss.getSolutionPath()
        raw = np.array([[st[0], st[1], st[2]] for st in path.getStates()])
        simp = og.PathGeometric(path)
        og.PathSimplifier(si).simplifyMax(simp)
        P = np.array([[st[0], st[1], st[2]] for st in simp.getStates()])
        # OMPL reports no time to first solution; for RRT it is the solve time itself.
        out |= {
            "first_solution_ms": 1e3 * elapsed if name == "RRT" else None,
            "length": path_length(raw),
            "length_simplified": path_length(P),
            "waypoints_simplified": len(P),
            "exact_valid": problem.is_path_valid(raw) and problem.is_path_valid(P),
            "min_clearance_simplified": min_clearance(problem, P) - problem.inflated_radius,
        }
    return out


def run_ompl_subprocess(name: str, seed: int, budget: float) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "planning.bench", "--_worker", f"{name},{seed},{budget}"]
    # Make this checkout importable in the child even when the package is not installed.
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=budget * 10 + 120, env=env)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode != 0 or not lines:
        return {"solved": False, "error": (done.stderr or done.stdout)[-400:]}
    return json.loads(lines[-1])


# ---- exactness demonstrations ---------------------------------------------------------------
def discrete_motion_ok(problem: PlanningProblem, a: np.ndarray, b: np.ndarray, step: float) -> bool:
    """OMPL's DiscreteMotionValidator: states every `step` and the end, not the start."""
    n = math.ceil(float(np.linalg.norm(b - a)) / step)
    return all(problem.is_state_valid(a + (j / n) * (b - a)) for j in range(1, n + 1))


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
        from ompl import base as ob

        _, space = _ompl_setup(problem, delta)
        si = ob.SpaceInformation(space)
        check = problem.checker.is_state_valid
        si.setStateValidityChecker(lambda s: check((s[0], s[1], s[2])))
        si.setStateValidityCheckingResolution(delta / space.getMaximumExtent())
        si.setup()
        sa, sb = si.allocState(), si.allocState()
        for i in range(3):
            sa[i], sb[i] = float(a[i]), float(b[i])
        out["ompl_check_passes"] = bool(si.checkMotion(sa, sb))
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


# ---- driver ---------------------------------------------------------------------------------
def _median(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(statistics.median(xs)) if xs else None


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r.get("solved")]
    return {
        "success_rate": len(ok) / len(runs) if runs else 0.0,
        "first_solution_ms": _median([r.get("first_solution_ms") for r in ok]),
        "length": _median([r.get("length") for r in ok]),
        "length_simplified": _median([r.get("length_simplified") for r in ok]),
        "iterations_per_s": _median([r.get("iterations_per_s") for r in runs]),
        "waypoints_simplified": _median([r.get("waypoints_simplified") for r in ok]),
        "exact_valid_rate": (sum(bool(r.get("exact_valid")) for r in ok) / len(ok)) if ok else None,
    }


def _fmt(v: Any, nd: int = 2) -> str:
    if v is None:
        return "-"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def table(planners: dict[str, dict[str, dict[str, Any]]]) -> str:
    head = (
        "| planner | budget s | success | first sol ms | length m | simplified m | "
        "waypoints | iter/s | exact-valid |"
    )
    rows = [head, "|" + "---|" * 9]
    for name, by_budget in planners.items():
        for b, s in by_budget.items():
            rows.append(
                f"| {name} | {b} | {_fmt(s['success_rate'])} | {_fmt(s['first_solution_ms'], 1)} | "
                f"{_fmt(s['length'])} | {_fmt(s['length_simplified'])} | "
                f"{_fmt(s['waypoints_simplified'], 0)} | {_fmt(s['iterations_per_s'], 0)} | "
                f"{_fmt(s['exact_valid_rate'])} |"
            )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m planning.bench", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--json", help="write results to this file")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--budgets", default="0.5,2,5", help="comma-separated seconds")
    ap.add_argument("--no-ompl", action="store_true", help="skip OMPL even if installed")
    ap.add_argument("--_worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._worker:
        name, seed, budget = args._worker.split(",")
        print(json.dumps(run_ompl(name, int(seed), float(budget))))
        return 0
    budgets = [float(b) for b in args.budgets.split(",") if b.strip()]
    use_ompl = have_ompl() and not args.no_ompl
    if not use_ompl:
        print("ompl not available: benchmarking ours only", file=sys.stderr)
    planners: dict[str, dict[str, dict[str, Any]]] = {}
    raw: dict[str, dict[str, list[dict[str, Any]]]] = {}
    jobs: list[tuple[str, Any]] = [("ours/rrt", "rrt"), ("ours/rrt_star", "rrt_star")]
    if use_ompl:
        jobs += [(f"ompl/{n}", n) for n in OMPL_PLANNERS]
    for label, name in jobs:
        for b in budgets:
            runs = []
            for seed in range(args.seeds):
                if label.startswith("ours"):
                    runs.append(run_ours(name, seed, b))
                else:
                    runs.append(run_ompl_subprocess(name, seed, b))
            raw.setdefault(label, {})[str(b)] = runs
            planners.setdefault(label, {})[str(b)] = summarise(runs)
            print(f"done {label} budget {b}s", file=sys.stderr, flush=True)
    result: dict[str, Any] = {
        "planners": planners,
        "thin_wall": thin_wall(use_ompl),
        "corner_grazing": corner_grazing(),
        "config": {
            "seeds": args.seeds,
            "budgets": budgets,
            "range_m": default_range(),
            "ompl_resolution_m": RESOLUTION,
            "min_segment_m": MIN_SEGMENT,
            "vehicle_radius_m": 1.0,
            "clearance_m": 0.0,
            "pitch_limit_rad (ours only)": 0.35,
        },
        "runs": raw,
    }
    print(table(planners))
    print("\nthin wall:", json.dumps(result["thin_wall"]))
    print("corner grazing:", json.dumps(result["corner_grazing"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
