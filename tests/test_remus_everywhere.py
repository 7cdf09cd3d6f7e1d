"""The REMUS 100 beyond missions (issue 21): campaigns, the controller study, the Gymnasium
environments, the fin and rpm log, the viewer's replay."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from uuv_mujoco.campaigns.spec import load_campaign
from uuv_mujoco.campaigns.sweep import run_sweep
from uuv_mujoco.cli import main
from uuv_mujoco.errors import UserInputError
from uuv_mujoco.paths import scenarios_dir

# The REMUS's dense_field, FLC and PD, cut at 6 s (each run fails on its time limit): ~2 s.
CAMPAIGN = """
name = "remus_tiny"
scenarios = ["{scenario}"]
seed = 3
controllers = ["flc", "pd"]
[[axes]]
name = "limit"
path = "timing.time_limit"
values = [6.0]
"""


def _campaign(tmp_path: Path) -> Path:
    path = tmp_path / "remus.toml"
    scenario = (scenarios_dir() / "remus100_dense_field.toml").as_posix()
    path.write_text(CAMPAIGN.format(scenario=scenario))
    return path


def test_a_sweep_over_the_remus_runs_one_run_per_task(tmp_path: Path) -> None:
    campaign = load_campaign(_campaign(tmp_path))
    res = run_sweep(campaign, tmp_path / "out", workers=0, quiet=True, plots=False, batch=None)
    assert (res.total, res.ran, res.errors) == (2, 2, 0)
    rows = list(csv.DictReader((tmp_path / "out" / "runs.csv").open()))
    assert sorted(r["controller"] for r in rows) == ["flc", "pd"]
    assert all(r["status"] == "failed" and float(r["mission_time"]) > 5.0 for r in rows)
    assert all(r["fin_saturation_fraction_pitch"] != "" for r in rows)  # the fins flew


def test_a_batched_sweep_over_the_remus_is_refused_naming_batch(tmp_path: Path, capsys) -> None:
    path = _campaign(tmp_path)
    with pytest.raises(UserInputError, match="--batch 4"):
        run_sweep(load_campaign(path), tmp_path / "a", workers=0, quiet=True, batch=4)
    assert not (tmp_path / "a").exists()
    args = ["sweep", str(path), "--out", str(tmp_path / "b"), "--workers", "0", "--batch", "2"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--batch" in err and "remus100" in err


def test_the_controller_study_runs_on_the_remus(tmp_path: Path) -> None:
    from uuv_mujoco.studies import remus_study

    remus_study.write_study(tmp_path, quiet=True, duration=6.0, amplitudes=(0.2,), mission_names=())
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["vehicle"] == "remus100" and set(m["metrics"]) == {"flc", "pd", "pd_tuned"}
    assert set(m["heldout"]["0.2"]) == {"flc", "pd", "pd_tuned"} and "missions" not in m
    assert set(m["claims"]) >= {"pd_faster_psi", "flc_overshoot_below_pd_theta"}
    held = m["heldout"]["0.2"]["flc"]["psi"]
    assert held["rise_time"] < 6.0 and 0 < held["peak_fin_deg"] <= 15.0 + 1e-9
    assert "## Held-out steps" in (tmp_path / "table.md").read_text()
    assert (tmp_path / "trajectory_pd_tuned.csv").is_file()


def test_the_controller_study_flies_the_remus_missions(monkeypatch) -> None:
    """One mission, cut at 5 s: the rows and their fin columns are there."""
    import dataclasses

    from uuv_mujoco.studies import remus_study

    real = remus_study.load_scenario

    def short(path):
        sc = real(path)
        return dataclasses.replace(sc, timing=dataclasses.replace(sc.timing, time_limit=5.0))

    monkeypatch.setattr(remus_study, "load_scenario", short)
    out = remus_study.missions(("remus100_dense_field",))["remus100_dense_field"]
    assert set(out) == {"flc", "pd", "pd_tuned"}
    assert all(m["contacts"] == 0 and m["fin_saturation_fraction_pitch"] is not None
               for m in out.values())  # fmt: skip


@pytest.mark.parametrize("env_id", ["WaypointTracking-v0", "ObstacleMission-v0"])
def test_the_single_environments_fly_the_remus(env_id: str) -> None:
    import warnings

    import gymnasium as gym
    import numpy as np
    from gymnasium.utils.env_checker import check_env

    import uuv_mujoco.envs  # noqa: F401  (registers the ids)
    from uuv_mujoco.envs.world import remus_ranges
    from uuv_mujoco.vehicle.remus_simulator import RemusSimulator

    env = gym.make(f"uuv_mujoco/{env_id}", vehicle="remus100")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
    # Full action: the largest moments the fins give at 1.5 m/s, so the fins at their limit.
    (_, (_, pitch), (_, yaw)) = remus_ranges()
    assert env.unwrapped.action_limits == ((-pitch, -yaw), (pitch, yaw))
    assert 2.0 < pitch < 2.5 and 1.4 < yaw < 1.8
    env.reset(seed=1)
    for _ in range(50):  # 5 s
        _, reward, term, _, _ = env.step(np.array([0.0, 1.0], dtype=np.float32))
        assert np.isfinite(reward) and not term
    sim = env.unwrapped.world.sim
    assert isinstance(sim, RemusSimulator)
    # The allocation gave the demanded yaw moment (the rudder, within its limit at u > 1.5).
    alloc = sim.last_allocation
    assert alloc.achieved[2] == pytest.approx(yaw, rel=1e-9) and alloc.saturated[2] == 0
    assert 0.1 < alloc.fins[0] <= sim.allocator.fins[0].limit
    assert sim.state().u > 1.2  # the surge loop holds the REMUS's cruise speed
    env.close()


def test_the_environments_refuse_a_vehicle_they_do_not_fly() -> None:
    import gymnasium as gym

    import uuv_mujoco.envs  # noqa: F401
    from uuv_mujoco.envs.vector import WaypointTrackingVectorEnv

    with pytest.raises(ValueError, match="vehicle"):
        gym.make("uuv_mujoco/WaypointTracking-v0", vehicle="remus")
    with pytest.raises(ValueError, match="vehicle: the vector environments fly the uuv only"):
        WaypointTrackingVectorEnv(2, vehicle="remus100")
    env = gym.make("uuv_mujoco/ObstacleMission-v0")  # the uuv's: a REMUS scenario is refused
    path = scenarios_dir() / "remus100_dense_field.toml"
    with pytest.raises(UserInputError, match="vehicle='remus100'"):
        env.reset(seed=0, options={"scenario": str(path)})
    env.close()
    env = gym.make("uuv_mujoco/WaypointTracking-v0", vehicle="remus100", coefficient_range=0.1)
    with pytest.raises(ValueError, match="not randomised"):
        env.reset(seed=0)
    env.close()


@pytest.fixture(scope="module")
def remus_run(tmp_path_factory) -> Path:
    """The REMUS's dense_field flown for 4 s, written as ``uuv-sim run`` writes it."""
    import dataclasses

    from uuv_mujoco import load_scenario, run_mission
    from uuv_mujoco.mission.run_dir import write_run

    sc = load_scenario(scenarios_dir() / "remus100_dense_field.toml")
    sc = dataclasses.replace(sc, timing=dataclasses.replace(sc.timing, time_limit=4.0))
    out = tmp_path_factory.mktemp("remus_run")
    write_run(out, run_mission(sc), plots=False)
    return out


def test_the_remus_trajectory_logs_the_commanded_and_the_actual_fins(remus_run: Path) -> None:
    import numpy as np

    from uuv_mujoco.mission.log import FIN_COLUMNS
    from uuv_mujoco.mission.run_dir import TRAJECTORY_CSV_COLUMNS

    with (remus_run / "trajectory.csv").open() as f:
        header = f.readline().strip().split(",")
    assert tuple(header) == TRAJECTORY_CSV_COLUMNS + FIN_COLUMNS
    rows = np.loadtxt(remus_run / "trajectory.csv", delimiter=",", skiprows=1)
    col = {c: rows[:, i] for i, c in enumerate(header)}
    assert len(rows) == 402 and np.all(np.isfinite(rows))
    limit = np.radians(15.0)
    for fin in ("rudder", "stern"):
        assert np.all(np.abs(col[f"{fin}_cmd"]) <= limit + 1e-12)
        assert np.all(np.abs(col[fin]) <= limit + 1e-12)
        assert col[fin][0] == 0.0  # at rest at t = 0; the servo follows the command
    assert np.all((col["rpm_cmd"] >= 0.0) & (col["rpm_cmd"] <= 1525.0 + 1e-9))
    # The shaft's first-order lag: the actual rpm trails the command, then catches up.
    assert col["rpm"][0] == 0.0 and 0.0 < col["rpm"][10] < col["rpm_cmd"][0]
    z = np.load(remus_run / "trajectory.npz")
    np.testing.assert_array_equal(z["rudder_cmd"], col["rudder_cmd"])


def test_a_remus_run_directory_replays_with_the_remus_hull(remus_run: Path) -> None:
    import socket

    import numpy as np

    from uuv_mujoco.viewer import ViewerApp, geometry
    from uuv_mujoco.viewer.replay import ReplaySource, load_run

    run = load_run(remus_run)
    assert run.scenario.vehicle.model == "remus100" and len(run.log) == 402
    src = ReplaySource(run, speed=50.0)
    src.seek(2.0)
    src._t = 2.0
    assert abs(src._make_snapshot().t - 2.0) < 0.02
    hull = geometry.vehicle_hull(run.scenario)
    length, width, _ = hull.vertices.max(axis=0) - hull.vertices.min(axis=0)
    assert 1.5 < length < 1.7 and 0.17 < width < 0.21  # the REMUS's 1.6 m x 0.19 m
    uuv = geometry.hull_mesh()
    assert uuv.vertices.shape != hull.vertices.shape or not np.allclose(uuv.vertices, hull.vertices)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with ViewerApp(None, port=port, run_dir=remus_run) as app:
        np.testing.assert_array_equal(np.asarray(app.nodes.hull.vertices), hull.vertices)
