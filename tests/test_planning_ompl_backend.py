"""OMPL's planners as a backend: exact paths, errors, determinism, resolve_planner."""

from __future__ import annotations

import builtins

import numpy as np
import pytest

from planning import PlanningProblem, PlanStatus, RRTStar, World, resolve_planner
from planning.bench_world import bench_problem

ompl = pytest.importorskip("ompl")
from planning.ompl_backend import MissingOMPLError, OMPLPlanner  # noqa: E402


def test_backend_plans_the_bench_world_exactly() -> None:
    p = bench_problem()
    for name in ("RRTConnect", "BITstar"):
        res = OMPLPlanner(name, max_time=0.3).solve(p, np.random.default_rng(0))
        assert res.status is PlanStatus.EXACT_SOLUTION, (name, res.message)
        assert p.is_path_valid(res.path)
        assert np.array_equal(res.path[0], p.start) and np.array_equal(res.path[-1], p.goal)
        assert res.stats.iterations > 0 and res.stats.validity_calls > 0
        assert len(res.tree.nodes) == len(res.tree.parents)


def test_same_seed_same_path() -> None:
    p = bench_problem()
    run = OMPLPlanner("RRTstar", max_time=None, max_iterations=1500)
    a = run.solve(p, np.random.default_rng(3))
    b = run.solve(p, np.random.default_rng(3))
    c = run.solve(p, np.random.default_rng(4))
    assert a.stats.iterations == 1500
    assert np.array_equal(a.tree.nodes, b.tree.nodes) and np.array_equal(a.path, b.path)
    assert not np.array_equal(a.tree.nodes, c.tree.nodes)


def test_our_motion_check_stops_ompl_at_a_thin_wall() -> None:
    w = World()
    w.add_box((0.0, 0.0, 5.0), (0.05, 10.0, 10.0))  # spans the whole workspace section
    p = PlanningProblem(w, (-3, 0, 5), (3, 0, 5), (-5, -5, 0), (5, 5, 10), 0.2, 0.0)
    res = OMPLPlanner("RRTConnect", max_time=0.3).solve(p, np.random.default_rng(0))
    assert res.status is PlanStatus.TIMEOUT and res.path.shape == (0, 3)


def test_invalid_endpoints_are_reported_without_ompl_running() -> None:
    p = PlanningProblem(World(), (0, 0, -1), (40, 10, 8), (0, -10, 0), (50, 20, 15))
    res = OMPLPlanner("RRTstar", max_time=0.1).solve(p)
    assert res.status is PlanStatus.INVALID_START and "outside bounds" in res.message


def test_unknown_name_is_one_line_with_suggestions() -> None:
    with pytest.raises(ValueError) as e:
        resolve_planner("ompl:RRTStarr")
    msg = str(e.value)
    assert "\n" not in msg and "'RRTStarr'" in msg and "BITstar" in msg and "RRTConnect" in msg
    with pytest.raises(ValueError, match="'rrt', 'rrt_star' or 'ompl:<Name>'"):
        resolve_planner("dijkstra")


def test_missing_ompl_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    real = builtins.__import__

    def no_ompl(name: str, *args, **kwargs):
        if name == "ompl" or name.startswith("ompl."):
            raise ImportError("No module named 'ompl'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ompl)
    with pytest.raises(ImportError) as e:
        resolve_planner("ompl:BITstar", max_time=1.0)
    assert isinstance(e.value, MissingOMPLError)
    assert str(e.value) == "planner 'ompl:BITstar' needs OMPL: pip install 'uuv-mujoco[ompl]'"


def test_resolve_planner_builds_ours_and_ompl() -> None:
    star = resolve_planner("rrt_star", max_time=None, max_iterations=10, rewire_factor=0.2)
    assert isinstance(star, RRTStar) and star.rewire_factor == 0.2
    assert resolve_planner("rrt", max_time=0.5).name == "rrt"
    o = resolve_planner("ompl:InformedRRTstar", max_time=0.5, range=5.0)
    assert o.name == "ompl:InformedRRTstar" and o.range == 5.0
    with pytest.raises(ValueError, match="max_time"):
        resolve_planner("ompl:PRMstar", max_time=None, max_iterations=100)
