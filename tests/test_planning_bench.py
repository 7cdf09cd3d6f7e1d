"""The benchmark script: its JSON shape, the thin-wall demonstration, the OMPL bridge."""

from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from planning import bench

ALLOWED = {"numpy", "scipy", "fcl", "planning", "__future__"}


def test_planning_imports_only_numpy_scipy_fcl() -> None:
    import sys

    root = Path(bench.__file__).parent
    for f in root.glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for n in names:
                top = n.split(".")[0]
                if f.name == "bench.py" and top == "ompl":
                    continue  # optional, imported lazily inside functions
                assert top in ALLOWED or top in sys.stdlib_module_names, f"{f.name}: {n}"


def test_thin_wall_discrete_check_steps_over_ours_rejects() -> None:
    out = bench.thin_wall(use_ompl=False)
    assert out["samples_clear"] and out["discrete_check_passes"]
    assert not out["ours_passes"] and "box" in out["ours_reason"]


def test_thin_wall_with_ompl() -> None:
    pytest.importorskip("ompl")
    out = bench.thin_wall(use_ompl=True)
    assert out["ompl_check_passes"] is True and out["ours_passes"] is False


def test_corner_grazing_reports_intrusion() -> None:
    out = bench.corner_grazing(n_edges=600)
    assert out["edges_passing_discrete_check"] > 0
    assert out["worst_clearance"] < out["required_clearance"]
    assert 0 < out["worst_intrusion_m"] <= out["analytic_worst_at_a_corner_m"] + 1e-6


def test_bench_json_shape_without_ompl(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "b.json"
    assert bench.main(["--no-ompl", "--seeds", "1", "--budgets", "0.2", "--json", str(f)]) == 0
    data = json.loads(f.read_text())
    entry = data["planners"]["ours/rrt_star"]["0.2"]
    for key in ("success_rate", "first_solution_ms", "length", "length_simplified"):
        assert key in entry
    assert entry["iterations_per_s"] > 0
    assert set(data["planners"]) == {"ours/rrt", "ours/rrt_star"}
    assert "| ours/rrt_star |" in capsys.readouterr().out


def test_ompl_worker_solves() -> None:
    pytest.importorskip("ompl")
    out = bench.run_ompl_subprocess("RRTstar", 0, 0.3)
    assert out["solved"], out
    assert out["length_simplified"] <= out["length"] + 1e-9
    assert out["iterations"] > 0
