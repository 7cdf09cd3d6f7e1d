"""The benchmark script: its JSON shape, the thin-wall demonstration, the OMPL bridge."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from planning import bench

ALLOWED = {"numpy", "scipy", "fcl", "planning", "__future__"}


LAZY_OMPL = {"bench.py", "bench_exactness.py", "ompl_backend.py"}


def _imports(tree: ast.AST) -> list[str]:
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module)
    return names


def test_planning_imports_only_numpy_scipy_fcl() -> None:
    import sys

    root = Path(bench.__file__).parent
    for f in root.glob("*.py"):
        tree = ast.parse(f.read_text())
        body = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
        top = [n for node in body for n in _imports(node)]  # module level only
        for n in top:
            m = n.split(".")[0]
            assert m in ALLOWED or m in sys.stdlib_module_names, f"{f.name}: {n}"
        for n in _imports(tree):  # anywhere, including inside functions
            m = n.split(".")[0]
            if m == "ompl":
                assert f.name in LAZY_OMPL, f"{f.name} imports ompl"
                assert n not in top, f"{f.name}: ompl must be imported lazily"
                continue
            assert m in ALLOWED or m in sys.stdlib_module_names, f"{f.name}: {n}"


def test_thin_wall_discrete_check_steps_over_ours_rejects() -> None:
    out = bench.thin_wall(use_ompl=False)
    assert out["samples_clear"] and out["discrete_check_passes"]
    assert not out["ours_passes"] and "box" in out["ours_reason"]


def test_thin_wall_with_ompl() -> None:
    """The bench's exact OMPL set-up really uses our motion check: it rejects the thin wall
    that OMPL's discrete validator (the ompl-discrete rows) steps over."""
    pytest.importorskip("ompl")
    out = bench.thin_wall(use_ompl=True)
    assert out["ompl_check_passes"] is True and out["ours_passes"] is False
    assert out["ompl_exact_check_passes"] is False


def test_corner_grazing_reports_intrusion() -> None:
    out = bench.corner_grazing(n_edges=600)
    assert out["edges_passing_discrete_check"] > 0
    assert out["worst_clearance"] < out["required_clearance"]
    assert 0 < out["worst_intrusion_m"] <= out["analytic_worst_at_a_corner_m"] + 1e-6


def test_bench_json_shape_without_ompl(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "b.json"
    argv = ["--no-ompl", "--seeds", "2", "--budgets", "0.2", "--corner-edges", "100"]
    assert bench.main([*argv, "--json", str(f)]) == 0
    data = json.loads(f.read_text())
    entry = data["planners"]["ours/rrt_star"]["0.2"]
    for key in ("success_rate", "first_solution_ms", "length", "length_simplified", "failures"):
        assert key in entry
    for key in ("iterations_per_s", "length", "length_simplified", "validity_calls_per_iteration"):
        med, (q1, q3) = entry[key], entry[key + "_iqr"]
        assert q1 <= med <= q3
    assert entry["iterations_per_s"] > 0 and entry["exact_valid_rate"] == 1.0
    assert set(data["planners"]) == {"ours/rrt", "ours/rrt_star"}
    assert len(data["runs"]["ours/rrt_star"]["0.2"]) == 2
    assert "| ours/rrt_star |" in capsys.readouterr().out


@pytest.mark.slow
def test_bench_json_shape_with_ompl(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    pytest.importorskip("ompl")
    f = tmp_path / "b.json"
    rows = "ours/rrt_star,ompl/RRTstar,ompl/InformedRRTstar,ompl-discrete/RRTstar"
    argv = ["--seeds", "1", "--budgets", "0.2,0.3", "--planners", rows, "--corner-edges", "50"]
    assert bench.main([*argv, "--json", str(f)]) == 0
    data = json.loads(f.read_text())
    assert set(data["planners"]) == set(rows.split(","))
    for name in rows.split(","):
        for b in ("0.2", "0.3"):
            entry = data["planners"][name][b]
            assert entry["iterations_per_s"] > 0, (name, b, entry["errors"])
            assert "length" in entry and "length_simplified" in entry
    # Exact rows call our motion check; the discrete row never does (OMPL checks in C++).
    assert all(r["motion_calls"] > 0 for r in data["runs"]["ompl/RRTstar"]["0.2"])
    assert all(r["motion_calls"] == 0 for r in data["runs"]["ompl-discrete/RRTstar"]["0.2"])
    assert "| ompl/InformedRRTstar |" in capsys.readouterr().out


def test_ompl_run_solves() -> None:
    pytest.importorskip("ompl")
    out = bench.run_ompl("RRTstar", 0, 0.3)
    assert out["solved"], out
    assert out["exact_valid"] and out["failure"] is None
    assert out["iterations"] > 0 and out["validity_calls_per_iteration"] > 0
