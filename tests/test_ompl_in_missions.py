"""OMPL's planners as a backend of missions, the CLI and the viewer's menu."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco.cli import main

pytest.importorskip("ompl")

LEG = """
seed = 2
[workspace]
x = [0.0, 60.0]
y = [-20.0, 20.0]
depth = [0.0, 20.0]
[route]
start = [2.0, 0.0, 10.0]
goal = [55.0, 0.0, 10.0]
[[obstacles]]
type = "sphere"
name = "rock"
position = [28.0, 0.0, 10.0]
radius = 5.0
[planner]
algorithm = "ompl:RRTstar"
max_iterations = 600
time_budget_s = 20.0
"""


def test_a_mission_plans_with_ompl_through_the_exact_checker(tmp_path: Path) -> None:
    from uuv_mujoco import load_scenario, run_mission

    (tmp_path / "s.toml").write_text(LEG)
    sc = load_scenario(tmp_path / "s.toml")
    a, b = run_mission(sc), run_mission(sc)
    assert a.plan.algorithm == "ompl:RRTstar" and a.metrics["success"], a.metrics["failure"]
    assert sc.planning_problem().is_path_valid(a.plan.raw_path)
    assert np.array_equal(a.plan.raw_path, b.plan.raw_path)  # same seed, iteration limit


def test_cli_plan_accepts_ompl_and_names_a_bad_planner(tmp_path: Path, capsys) -> None:
    (tmp_path / "s.toml").write_text(LEG)
    assert main(["plan", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    (tmp_path / "bad.toml").write_text(LEG.replace("ompl:RRTstar", "ompl:NoSuchPlanner"))
    assert main(["plan", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "planner.algorithm" in err and "NoSuchPlanner" in err


def test_missing_ompl_is_one_line_naming_the_extra(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text(LEG.replace("ompl:RRTstar", "ompl:BITstar"))
    code = (
        "import sys; sys.modules['ompl'] = None  # as if the extra were not installed\n"
        "from uuv_mujoco.cli import main\n"
        f"sys.exit(main(['plan', {str(tmp_path / 's.toml')!r}, '--out', "
        f"{str(tmp_path / 'o')!r}]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "uuv-mujoco[ompl]" in err and "ompl:BITstar" in err
    assert not (tmp_path / "o").exists()


def test_the_viewer_menu_offers_ompl_planners() -> None:
    from uuv_mujoco.viewer.app import planner_choices

    menu = planner_choices("rrt_star")
    assert menu["RRT*"] == "rrt_star" and menu["OMPL BIT*"] == "ompl:BITstar"
    assert planner_choices("ompl:PRMstar")["ompl:PRMstar"] == "ompl:PRMstar"
