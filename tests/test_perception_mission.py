"""Perception in the mission: an uncharted wall is seen, replanned around and cleared;
the same seed replans the same way; the scenario keys and the run directory."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco import load_scenario, run_mission
from uuv_mujoco.cli import main
from uuv_mujoco.mission.log import COLUMNS
from uuv_mujoco.mission.routing import plan_route
from uuv_mujoco.mission.run_dir import write_run
from uuv_mujoco.outputs import csv_text
from uuv_mujoco.scenario import ScenarioError
from uuv_mujoco.scenario.loader import scenario_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "models" / "scenarios"
PERCEPTION_KEYS = {
    "map", "replans", "replan_wall_s_max", "replan_wall_s_median", "first_detection_range_m",
    "path_length_ratio_to_known", "map_cells",
}  # fmt: skip

# A wall 40 m across, on no chart, straight across a 90 m route; the planner's clock cap is
# far above what its iteration budget takes, so the replans are the same on any machine.
WALL = {
    "name": "uncharted_wall",
    "seed": 3,
    "workspace": {"x": [0.0, 100.0], "y": [-40.0, 40.0], "depth": [0.0, 15.0]},
    "route": {"start": [0.0, 0.0, 6.0], "goal": [90.0, 0.0, 6.0]},
    "obstacles": [
        {
            "type": "box",
            "name": "wall",
            "charted": False,
            "position": [50.0, 0.0, 7.5],
            "size": [2.0, 40.0, 17.0],
        },
    ],
    "planner": {
        "algorithm": "rrt_star",
        "max_iterations": 600,
        "range": 10.0,
        "vehicle_radius": 1.1,
        "clearance": 1.0,
        "pitch_limit_deg": 20.0,
        "min_segment": 8.0,
    },
    "guidance": {"mode": "point", "acceptance_radius": 3.0},
    "surge": {"cruise_speed": 0.7},
    "timing": {"control_dt": 0.01, "physics_dt": 0.01, "integrator": "RK4", "time_limit": 300.0},
    "perception": {"map": "partial", "replan_budget_s": 5.0, "replan_max_iterations": 300},
}


def _wall(**changes: dict) -> dict:
    doc = copy.deepcopy(WALL)
    for table, values in changes.items():
        doc[table] = {**doc.get(table, {}), **values}
    return doc


@pytest.fixture(scope="module")
def wall_result():
    return run_mission(scenario_from_dict(_wall(), base_dir=SCENARIOS))


def test_an_uncharted_wall_is_seen_far_off_replanned_around_and_cleared(wall_result) -> None:
    m = wall_result.metrics
    p = m["perception"]
    assert set(p) == PERCEPTION_KEYS and p["map"] == "partial"
    assert p["first_detection_range_m"]["wall"] >= 40.0
    assert p["replans"] >= 1 and p["map_cells"] > 100
    assert m["success"], m["failure"]
    assert m["contacts"] == 0 and m["clearance_violations"]["count"] == 0
    assert m["min_clearance"] > 0
    # The plan was a straight line through the wall; the flight went around its end.
    y = wall_result.log.column("y")
    assert np.max(np.abs(y)) > 20.0
    assert 1.0 < p["path_length_ratio_to_known"] < 1.6
    first = next(e for e in wall_result.events if e.kind == "replan")
    assert first.detail["reason"] == "route blocked" and first.detail["status"] == "EXACT_SOLUTION"
    cell = np.array(first.detail["blocking_cell"])
    assert abs(cell[0] - 49.0) <= 0.5 and abs(cell[1]) <= 20.5  # on the wall's near face


def test_the_same_seed_replans_the_same_way() -> None:
    doc = _wall(timing={"time_limit": 25.0})
    a, b = (run_mission(scenario_from_dict(doc, base_dir=SCENARIOS)) for _ in range(2))
    assert csv_text(COLUMNS, a.log.data) == csv_text(COLUMNS, b.log.data)

    def replans(r):
        return [(e.time, {k: v for k, v in e.detail.items() if not k.endswith("_s")})
                for e in r.events if e.kind == "replan"]  # fmt: skip

    assert replans(a) == replans(b) and len(replans(a)) >= 1


def test_the_run_directory_has_the_map_the_events_and_the_block(wall_result, tmp_path) -> None:
    write_run(tmp_path, wall_result, plots=False)
    with np.load(tmp_path / "map.npz") as z:
        occ, res = z["occupied_centres"], float(z["resolution"])
    assert res == 0.5 and len(occ) == wall_result.metrics["perception"]["map_cells"]
    # Occupied cells are the wall's (grown by a cell), the seabed and surface kept apart.
    lo, hi = np.array([49.0, -20.0, -1.0]) - res, np.array([51.0, 20.0, 16.0]) + res
    assert np.all((occ >= lo) & (occ <= hi))
    events = json.loads((tmp_path / "events.json").read_text())
    replan = [e for e in events if e["kind"] == "replan"]
    assert replan and {
        "time",
        "reason",
        "blocking_cell",
        "iterations",
        "wall_s",
        "path_length",
    } <= set(replan[0])
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert set(metrics["perception"]) == PERCEPTION_KEYS


def test_what_the_planner_is_told() -> None:
    known = scenario_from_dict(_wall(perception={"map": "known"}), base_dir=SCENARIOS)
    partial = scenario_from_dict(_wall(), base_dir=SCENARIOS)
    doc = _wall(perception={"map": "unknown"})
    doc["obstacles"][0]["charted"] = True
    unknown = scenario_from_dict(doc, base_dir=SCENARIOS)
    assert len(known.known_obstacles()) == 1
    assert partial.known_obstacles() == () and unknown.known_obstacles() == ()
    assert np.max(np.abs(plan_route(known).waypoints[:, 1])) > 20.0  # around the wall
    assert len(plan_route(partial).waypoints) == 2  # straight through: it is on no chart
    wreck = load_scenario(SCENARIOS / "uncharted_wreck.toml")
    assert wreck.perception.map == "partial"
    assert [o.name for o in wreck.obstacles if not o.charted] == ["uncharted_wreck"]
    assert len(wreck.known_obstacles()) == len(wreck.obstacles) - 1


def test_an_explicit_known_map_flies_as_without_the_table() -> None:
    base = load_scenario(SCENARIOS / "paper_mission.toml")
    doc = dict(base.document)
    doc["timing"] = {**doc["timing"], "time_limit": 15.0}
    plain = run_mission(scenario_from_dict(doc, base_dir=SCENARIOS))
    doc["perception"] = {"map": "known", "resolution": 0.25}
    known = run_mission(scenario_from_dict(doc, base_dir=SCENARIOS))
    assert csv_text(COLUMNS, plain.log.data) == csv_text(COLUMNS, known.log.data)
    assert "perception" not in known.metrics


@pytest.mark.parametrize(
    "perception,field",
    [
        ({"sonar": {"fov_h_deg": 0.0}}, "perception.sonar.fov_h_deg"),
        ({"sonar": {"fov_v_deg": 190.0}}, "perception.sonar.fov_v_deg"),
        ({"sonar": {"range": [30.0, 30.0]}}, "perception.sonar.range"),
        ({"resolution": 0.0}, "perception.resolution"),
        ({"resolution": -1.0}, "perception.resolution"),
        ({"map": "guess"}, "perception.map"),
    ],
)
def test_bad_perception_input_is_one_line_naming_the_field(
    perception: dict, field: str, tmp_path: Path, capsys
) -> None:
    from uuv_mujoco.scenario.document import toml_text

    doc = _wall(perception=perception)
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        scenario_from_dict(doc, base_dir=SCENARIOS)
    bad = tmp_path / "bad.toml"
    bad.write_text(toml_text(doc, "bad"))
    assert main(["run", str(bad), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err
    assert not (tmp_path / "o").exists()


def test_on_the_filters_estimate_the_map_is_built_from_the_estimated_pose() -> None:
    base = load_scenario(SCENARIOS / "paper_mission_ekf.toml")
    doc = dict(base.document)
    doc["timing"] = {**doc["timing"], "time_limit": 12.0}
    doc["perception"] = {"map": "unknown", "replan_budget_s": 5.0, "replan_max_iterations": 200}
    r = run_mission(scenario_from_dict(doc, base_dir=SCENARIOS))
    assert r.navigation is not None and r.perception_map is not None
    assert r.metrics["perception"]["map_cells"] > 50  # the reef, seen from the start
    assert any(e.kind == "replan" for e in r.events)
    # The cells sit on the reef's near face (x = 28.5), as far off as the estimate is.
    occ = r.perception_map["occupied_centres"]
    err = np.abs(r.navigation["position_ned"] - r.log.data[:, 1:4]).max()
    assert np.all(np.abs(occ[:, 0] - 28.5) <= 0.5 + 0.1 + err)
