"""Conformance suite over RRT and RRT* (after OMPL's tests/base/PlannerTest.h)."""

from __future__ import annotations

import itertools
import math
from functools import cache

import fcl
import numpy as np
import pytest

from planning import RRT, PlanningProblem, PlanStatus, RRTStar, World, path_length, simplify_path
from planning.bench_world import bench_problem

PLANNERS = [
    pytest.param(lambda **kw: RRT(**kw), id="rrt"),
    pytest.param(lambda **kw: RRTStar(**kw), id="rrt_star"),
]


@cache
def bench() -> PlanningProblem:
    return bench_problem(clearance=0.5)


def ray_parity_inside(V: np.ndarray, F: np.ndarray, p: np.ndarray) -> bool:
    """Point-in-mesh by counting ray crossings (Moller-Trumbore), unlike planning's winding."""
    d = np.array([0.5773, 0.5774, 0.5775])
    v0, v1, v2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    e1, e2 = v1 - v0, v2 - v0
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1 / np.where(ok, det, 1), 0)
    s = p - v0
    u = np.einsum("ij,ij->i", s, h) * inv
    q = np.cross(s, e1)
    v = (q @ d) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hits = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return bool(hits.sum() % 2)


def dense_check(problem: PlanningProblem, path: np.ndarray, step: float = 0.05) -> None:
    """Independent oracle: fcl distance from points every 5 cm, plus trimesh interiors."""
    R = problem.inflated_radius
    probe = fcl.CollisionObject(fcl.Sphere(1e-6), fcl.Transform())
    rocks = [o for o in problem.world.obstacles if o.kind == "mesh" and o.closed]
    for a, b in itertools.pairwise(path):
        d = b - a
        climb = math.atan2(abs(d[2]), math.hypot(d[0], d[1]))
        assert climb <= problem.pitch_limit + 1e-9, f"edge climbs {climb:.3f} rad"
        n = max(2, math.ceil(np.linalg.norm(d) / step) + 1)
        pts = a + np.linspace(0, 1, n)[:, None] * d
        assert np.all(pts >= problem.bounds_min - 1e-9) and np.all(pts <= problem.bounds_max + 1e-9)
        for rock in rocks:
            assert not any(ray_parity_inside(rock.vertices, rock.faces, q) for q in pts[::10])
        for p in pts:
            probe.setTranslation(p)
            for ob in problem.world.obstacles:
                dist = fcl.distance(probe, ob.obj, fcl.DistanceRequest(), fcl.DistanceResult())
                assert dist >= R - 1e-3, f"clearance {dist:.4f} < {R} at {p}"


def open_problem(**kw: float) -> PlanningProblem:
    return PlanningProblem(World(), (0, 0, 2), (40, 10, 8), (0, -10, 0), (50, 20, 15), **kw)


@pytest.mark.parametrize("make", PLANNERS)
def test_open_world_is_solved(make) -> None:
    p = open_problem()
    res = make(max_time=None, max_iterations=300).solve(p, rng=np.random.default_rng(0))
    assert res.status is PlanStatus.EXACT_SOLUTION
    assert np.array_equal(res.path[0], p.start) and np.array_equal(res.path[-1], p.goal)
    assert res.cost == pytest.approx(path_length(res.path))
    assert res.stats.time_to_first_solution is not None and res.stats.validity_checks > 0
    assert res.tree.nodes.shape[1] == 3 and len(res.tree.parents) == len(res.tree.nodes)
    assert res.tree.parents[0] == -1 and np.all(res.tree.parents[1:] >= 0)


@pytest.mark.parametrize("make", PLANNERS)
def test_no_valid_state_and_invalid_endpoints(make) -> None:
    w = World()
    w.add_box((25, 5, 7.5), (200, 200, 200))  # fills the workspace
    res = make(max_iterations=50).solve(
        PlanningProblem(w, (0, 0, 2), (40, 10, 8), (0, -10, 0), (50, 20, 15)),
        rng=np.random.default_rng(0),
    )
    assert res.status is PlanStatus.INVALID_START and res.path.shape == (0, 3)
    assert "inside obstacle 0 (box)" in res.message
    w = World()
    w.add_sphere((40, 10, 8), 2.0)
    res = make(max_iterations=50).solve(
        PlanningProblem(w, (0, 0, 2), (40, 10, 8), (0, -10, 0), (50, 20, 15)),
        rng=np.random.default_rng(0),
    )
    assert res.status is PlanStatus.INVALID_GOAL and math.isinf(res.cost)
    res = make(max_iterations=50).solve(
        PlanningProblem(World(), (0, 0, -1), (40, 10, 8), (0, -10, 0), (50, 20, 15)),
        rng=np.random.default_rng(0),
    )
    assert res.status is PlanStatus.INVALID_START and "outside bounds" in res.message


@pytest.mark.parametrize("make", PLANNERS)
def test_unreachable_goal_times_out(make) -> None:
    w = World()
    w.add_box((25, 5, 7.5), (1.0, 100, 100))  # a wall splits the workspace
    p = PlanningProblem(w, (0, 0, 2), (40, 10, 8), (0, -10, 0), (50, 20, 15))
    res = make(max_time=None, max_iterations=400).solve(p, rng=np.random.default_rng(0))
    assert res.status is PlanStatus.TIMEOUT and not res.solved
    assert res.stats.iterations == 400 and len(res.tree.nodes) > 1


@pytest.mark.parametrize("make", PLANNERS)
def test_steep_goal_is_reached_by_flyable_edges(make) -> None:
    # The straight line climbs ~1.2 rad, far over the 0.35 rad limit.
    p = PlanningProblem(World(), (10, 10, 1), (14, 10, 14), (0, 0, 0), (30, 30, 15))
    res = make(max_time=None, max_iterations=4000, range=6.0).solve(p, rng=np.random.default_rng(2))
    assert res.solved
    d = np.diff(res.path, axis=0)
    assert np.all(np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1])) <= 0.35 + 1e-9)


@pytest.mark.parametrize("make", PLANNERS)
def test_edges_pass_independent_dense_check(make) -> None:
    p = bench()
    for seed in (0, 1):
        res = make(max_time=None, max_iterations=600).solve(p, rng=np.random.default_rng(seed))
        assert res.solved
        dense_check(p, res.path)
        dense_check(p, simplify_path(res.path, p, 2.0, rng=np.random.default_rng(seed)))


@pytest.mark.parametrize("make", PLANNERS)
def test_every_tree_edge_passes_the_exact_check(make) -> None:
    """Not just the path: rewiring and ancestor shortcuts only ever make checked edges."""
    p = bench()
    res = make(max_time=None, max_iterations=1500).solve(p, rng=np.random.default_rng(1))
    nodes, parents = res.tree.nodes, res.tree.parents
    assert len(nodes) > 20  # RRT stops at its first solution
    for i in range(1, len(nodes)):
        assert p.checker.motion_from_valid(nodes[parents[i]], nodes[i]), i


@pytest.mark.parametrize("make", PLANNERS)
def test_same_seed_same_path(make) -> None:
    p = bench()
    a = make(max_time=None, max_iterations=500).solve(p, rng=np.random.default_rng(7))
    b = make(max_time=None, max_iterations=500).solve(p, rng=np.random.default_rng(7))
    c = make(max_time=None, max_iterations=500).solve(p, rng=np.random.default_rng(8))
    assert a.solved and np.array_equal(a.path, b.path)
    assert np.array_equal(a.tree.nodes, b.tree.nodes)
    assert not np.array_equal(a.tree.nodes, c.tree.nodes)


def test_rrt_star_median_cost_not_above_rrt() -> None:
    p = bench()
    rrt, star = [], []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        rrt.append(RRT(max_time=None, max_iterations=3000).solve(p, rng=rng).cost)
        rng = np.random.default_rng(seed)
        star.append(RRTStar(max_time=None, max_iterations=1500).solve(p, rng=rng).cost)
    assert np.all(np.isfinite(star))
    assert np.median(star) <= np.median(rrt)


@pytest.mark.parametrize("make", PLANNERS)
def test_simplify_never_worsens(make) -> None:
    p = bench()
    for seed in range(3):
        res = make(max_time=None, max_iterations=400).solve(p, rng=np.random.default_rng(seed))
        s = simplify_path(res.path, p, min_segment=3.0, rng=np.random.default_rng(seed))
        assert path_length(s) <= res.cost + 1e-9
        assert p.is_path_valid(s)
        assert np.array_equal(s[0], p.start) and np.array_equal(s[-1], p.goal)
        seg = np.linalg.norm(np.diff(s, axis=0), axis=1)
        assert np.all(seg >= 3.0)
        # Extra vertices only where they buy length (wrapping a taut raw path round a rock).
        assert len(s) <= len(res.path) or path_length(s) < res.cost - 1e-6


def test_time_limit_is_respected() -> None:
    p = bench()
    res = RRTStar(max_time=0.3).solve(p, rng=np.random.default_rng(0))
    assert res.solved and res.stats.solve_time < 0.6


def test_planner_arguments_are_checked() -> None:
    with pytest.raises(ValueError):
        RRT(max_time=None, max_iterations=None)
    with pytest.raises(ValueError):
        RRTStar(range=-1.0)


def _corridor_problem(clearance: float) -> PlanningProblem:
    """Two walls in a zigzag and a column: the simplifier pulls the path tight against them."""
    w = World()
    w.add_box((30, -25, 7.5), (3, 70, 21))
    w.add_cylinder((58, -22, 7.5), radius=5.0, length=21.0)
    w.add_box((78, -10, 7.5), (3, 60, 21))
    return PlanningProblem(
        w, (0, 0, 2), (110, -40, 12), (0, -60, 0), (120, 20, 15), 1.1, clearance, 0.35
    )


@pytest.mark.parametrize("min_segment", [0.0, 3.0])
def test_simplified_paths_stay_valid_when_pulled_tight(min_segment: float) -> None:
    """Regression: taut paths used to end exactly on the inflated boundary and then fail
    the exact check (fcl rounding, subdivided segments); the simplifier keeps a margin."""
    p = _corridor_problem(clearance=1.0)
    for seed in range(6):
        res = RRTStar(max_time=None, max_iterations=600).solve(p, rng=np.random.default_rng(seed))
        s = simplify_path(res.path, p, min_segment=min_segment, rng=np.random.default_rng(seed))
        assert p.is_path_valid(s), seed
        dense_check(p, s)
        assert path_length(s) <= res.cost + 1e-9


@pytest.mark.parametrize(
    ("start", "goal"), [((0.0, 0.0, 5.0), (0.0, 0.0, 5.0)), ((0.0, 0.0, 5.0), (50.0, 0.0, 5.0))]
)
def test_degenerate_informed_sets_end_instead_of_hanging(start, goal) -> None:
    # Start = goal, or a free straight line (c_best = c_min): the informed ellipsoid is a
    # point or a segment. In a subprocess, so a regression fails rather than hangs.
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from planning import World, PlanningProblem, RRTStar, PlanStatus\n"
        "w = World(); w.add_sphere((30, 10, 5), 3.0)\n"
        f"p = PlanningProblem(w, {start}, {goal}, (-10, -20, 0), (60, 20, 20), 1.0, 0.5, 0.35)\n"
        "r = RRTStar(max_time=5.0, max_iterations=400).solve(p, rng=np.random.default_rng(0))\n"
        "assert r.status is PlanStatus.EXACT_SOLUTION and r.stats.iterations == 400\n"
    )
    subprocess.run([sys.executable, "-W", "error", "-c", code], check=True, timeout=60)
