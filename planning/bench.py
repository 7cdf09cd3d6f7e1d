"""Benchmark: our RRT / RRT* against OMPL 2.x on the same world and the same validity checks.

    python -m planning.bench [--seeds 10] [--budgets 0.5,1,2] [--json FILE] [--no-ompl]

Rows `ours/...` and `ompl/...` plan on equal terms: OMPL is given our state validity and, as
its MotionValidator, our exact motion check (pitch limit, bounds, one swept capsule per edge),
through planning.ompl_backend.setup. Rows `ompl-discrete/...` are OMPL as usually configured:
our state validity with OMPL's DiscreteMotionValidator at 0.5 m, which is never told the
pitch limit; their paths are scored by the exact check all the same, with the reason a path
fails it. Each OMPL run is a fresh process (OMPL's seed can be set only once per process).

Runs are interleaved: for each budget and seed every planner runs once, in an order rotated
by seed, so that machine load falls on all alike. Iterations are samples drawn, counted the
same way on both sides: our loop count; OMPL's numIterations() (one per loop of its solve;
informed-sampling rejections are not iterations on either side), or for OMPL RRT, which has
no counter, one per poll of the termination condition. iterations/s divides by the solve's
wall time (without process start-up). Validity calls are calls to our state- and motion-
validity functions (fcl queries are counted apart); OMPL's discrete motion checks run in C++
and show only as the state calls they make.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from typing import Any

import numpy as np

from planning.bench_exactness import (
    RESOLUTION,
    corner_grazing,
    discrete_motion_ok,
    min_clearance,
    path_failure,
    thin_wall,
)
from planning.bench_world import BOUNDS_MAX, BOUNDS_MIN, bench_problem
from planning.problem import path_length
from planning.rrt import RRT
from planning.rrt_star import RRTStar
from planning.simplify import simplify_path

__all__ = ["corner_grazing", "discrete_motion_ok", "main", "thin_wall"]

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


def _scored(problem: Any, raw: np.ndarray, simp: np.ndarray, out: dict[str, Any]) -> None:
    why = path_failure(problem, raw) or path_failure(problem, simp)
    out |= {
        "length": path_length(raw),
        "length_simplified": path_length(simp),
        "waypoints_simplified": len(simp),
        "exact_valid": why is None,
        "failure": why,
    }


def _per_iteration(out: dict[str, Any], calls: int, checks: int) -> None:
    it = max(out["iterations"] or 0, 1)
    out["validity_calls_per_iteration"] = calls / it
    out["fcl_queries_per_iteration"] = checks / it


def run_ours(name: str, seed: int, budget: float) -> dict[str, Any]:
    problem = bench_problem()
    cls = {"rrt": RRT, "rrt_star": RRTStar}[name]
    res = cls(range=default_range(), goal_bias=0.05, max_time=budget).solve(
        problem, rng=np.random.default_rng(seed)
    )
    st = res.stats
    out: dict[str, Any] = {"solved": res.solved, "iterations": st.iterations}
    out["iterations_per_s"] = st.iterations / max(st.solve_time, 1e-9)
    _per_iteration(out, st.validity_calls, st.validity_checks)
    if res.solved:
        simp = simplify_path(res.path, problem, MIN_SEGMENT, rng=np.random.default_rng(seed))
        out["first_solution_ms"] = 1e3 * (st.time_to_first_solution or 0.0)
        _scored(problem, res.path, simp, out)
    return out


def run_ompl(name: str, seed: int, budget: float, motion: str = "exact") -> dict[str, Any]:
    from planning.ompl_backend import run_fresh

    problem = bench_problem()
    settings = {
        "planner": name,
        "range": default_range(),
        "goal_bias": 0.05,
        "max_time": budget,
        "motion": motion,
        "resolution": RESOLUTION,
        "simplify": True,  # OMPL's own PathSimplifier, through OMPL's motion validator
    }
    try:
        r = run_fresh(problem, settings, seed + 1)  # OMPL reads 0 as "pick one"
    except Exception as e:
        return {"solved": False, "error": str(e)[-400:]}
    out: dict[str, Any] = {"solved": r["exact"], "status": r["status"]}
    out["iterations"] = r["iterations"]
    out["iterations_per_s"] = r["iterations"] / max(r["solve_time"], 1e-9)
    out["motion_calls"] = r["motion_calls"]  # calls into our motion check (0 when discrete)
    _per_iteration(out, r["validity_calls"], r["validity_checks"])
    if r["exact"]:
        # OMPL keeps no time to first solution; RRT stops at its first, so it is the solve.
        out["first_solution_ms"] = 1e3 * r["solve_time"] if name == "RRT" else None
        _scored(problem, r["path"], r["simplified"], out)
        clearance = min_clearance(problem, r["simplified"]) - problem.inflated_radius
        out["min_clearance_simplified"] = clearance
    return out


# ---- summary --------------------------------------------------------------------------------
def _stat(xs: list[Any]) -> tuple[float | None, list[float] | None]:
    """Median and interquartile range [q1, q3] of the values that exist."""
    v = [float(x) for x in xs if x is not None]
    if not v:
        return None, None
    q1, _, q3 = statistics.quantiles(v, n=4, method="inclusive") if len(v) > 1 else (v[0],) * 3
    return float(statistics.median(v)), [q1, q3]


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r.get("solved")]
    out: dict[str, Any] = {"runs": len(runs), "success_rate": len(ok) / len(runs) if runs else 0.0}
    for key, pool in (
        ("iterations_per_s", runs),
        ("validity_calls_per_iteration", runs),
        ("fcl_queries_per_iteration", runs),
        ("length", ok),
        ("length_simplified", ok),
        ("waypoints_simplified", ok),
        ("first_solution_ms", ok),
    ):
        out[key], out[key + "_iqr"] = _stat([r.get(key) for r in pool])
    out["exact_valid_rate"] = sum(bool(r.get("exact_valid")) for r in ok) / len(ok) if ok else None
    reasons = [r["failure"] for r in ok if r.get("failure")]
    out["failures"] = {k: reasons.count(k) for k in sorted(set(reasons))}
    out["errors"] = [r["error"] for r in runs if "error" in r]
    return out


def _fmt(v: Any, nd: int = 2) -> str:
    if v is None:
        return "-"
    return f"{v:.{nd}f}" if isinstance(v, float) else str(v)


def _cell(s: dict[str, Any], key: str, nd: int) -> str:
    med, iqr = s.get(key), s.get(key + "_iqr")
    if med is None:
        return "-"
    return f"{_fmt(med, nd)} [{_fmt(iqr[0], nd)}, {_fmt(iqr[1], nd)}]"


def table(planners: dict[str, dict[str, dict[str, Any]]]) -> str:
    head = (
        "| planner | budget s | success | exact-valid (failures) | iter/s median [IQR] | "
        "raw length m | simplified m | validity calls / iter | fcl queries / iter |"
    )
    rows = [head, "|" + "---|" * 9]
    for name, by_budget in planners.items():
        for b, s in by_budget.items():
            fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items())
            valid = _fmt(s["exact_valid_rate"]) + (f" ({fails})" if fails else "")
            rows.append(
                f"| {name} | {b} | {_fmt(s['success_rate'])} | {valid} | "
                f"{_cell(s, 'iterations_per_s', 0)} | {_cell(s, 'length', 2)} | "
                f"{_cell(s, 'length_simplified', 2)} | "
                f"{_cell(s, 'validity_calls_per_iteration', 2)} | "
                f"{_cell(s, 'fcl_queries_per_iteration', 2)} |"
            )
    return "\n".join(rows)


def jobs(use_ompl: bool) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = [
        ("ours/rrt", lambda s, b: run_ours("rrt", s, b)),
        ("ours/rrt_star", lambda s, b: run_ours("rrt_star", s, b)),
    ]
    if use_ompl:
        for motion, prefix in (("exact", "ompl"), ("discrete", "ompl-discrete")):
            for n in OMPL_PLANNERS:
                out.append((f"{prefix}/{n}", lambda s, b, n=n, m=motion: run_ompl(n, s, b, m)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m planning.bench", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--json", help="write results to this file")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--budgets", default="0.5,1,2", help="comma-separated seconds")
    ap.add_argument("--no-ompl", action="store_true", help="skip OMPL even if installed")
    ap.add_argument("--planners", help="comma-separated rows to run, e.g. ours/rrt_star,ompl/RRT")
    ap.add_argument("--corner-edges", type=int, default=2000, help="edges for corner grazing")
    args = ap.parse_args(argv)
    budgets = [float(b) for b in args.budgets.split(",") if b.strip()]
    use_ompl = have_ompl() and not args.no_ompl
    if not use_ompl:
        print("ompl not available: benchmarking ours only", file=sys.stderr)
    todo = jobs(use_ompl)
    if args.planners:
        keep = {p.strip() for p in args.planners.split(",")}
        todo = [(n, run) for n, run in todo if n in keep]
    raw: dict[str, dict[str, list[dict[str, Any]]]] = {n: {} for n, _ in todo}
    for b in budgets:
        for seed in range(args.seeds):
            k = seed % len(todo)
            for label, run in todo[k:] + todo[:k]:
                raw[label].setdefault(str(b), []).append(run(seed, b) | {"seed": seed})
        print(f"done budget {b}s", file=sys.stderr, flush=True)
    planners = {n: {b: summarise(r) for b, r in by_b.items()} for n, by_b in raw.items()}
    result: dict[str, Any] = {
        "planners": planners,
        "thin_wall": thin_wall(use_ompl),
        "corner_grazing": corner_grazing(args.corner_edges),
        "config": {
            "seeds": args.seeds,
            "budgets": budgets,
            "range_m": default_range(),
            "ompl_resolution_m (ompl-discrete rows)": RESOLUTION,
            "min_segment_m": MIN_SEGMENT,
            "vehicle_radius_m": 1.0,
            "clearance_m": 0.0,
            "pitch_limit_rad": 0.35,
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
