"""Viewer pieces without a browser: frames use, scene geometry, the sim thread, errors, export."""

from __future__ import annotations

import math
import socket
import time
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco import frames
from uuv_mujoco.scenario import Scenario, load_scenario
from uuv_mujoco.viewer import geometry
from uuv_mujoco.viewer.runner import SimRunner, goal_problem, scenario_with

SCENARIO_TOML = """
name = "viewer_test"
seed = 3
[workspace]
x = [0.0, 80.0]
y = [-25.0, 25.0]
depth = [2.0, 25.0]
[route]
start = [5.0, 0.0, 10.0]
goal = [72.0, 8.0, 14.0]
[[obstacles]]
type = "sphere"
position = [35.0, 0.0, 11.0]
radius = 5.0
[[obstacles]]
type = "box"
position = [52.0, 8.0, 12.0]
size = [4.0, 4.0, 8.0]
orientation_deg = [0.0, 0.0, 30.0]
[[obstacles]]
type = "cylinder"
position = [20.0, -10.0, 14.0]
radius = 2.0
length = 10.0
[[obstacles]]
type = "capsule"
position = [60.0, -8.0, 14.0]
radius = 1.5
length = 6.0
[planner]
algorithm = "rrt"
max_iterations = 1500
[timing]
time_limit = 200.0
"""


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Scenario:
    p = tmp_path_factory.mktemp("sc") / "viewer_test.toml"
    p.write_text(SCENARIO_TOML)
    return load_scenario(p)


def test_hull_mesh_is_the_mjcf_visual_geom_in_flu() -> None:
    hull = geometry.hull_mesh()
    assert len(hull.vertices) > 100 and len(hull.faces) > 100
    ext = hull.vertices.max(axis=0) - hull.vertices.min(axis=0)
    # A torpedo: longest along body x (forward), round in y/z.
    assert ext[0] > 3 * ext[1] and abs(ext[1] - ext[2]) < 0.05 * ext[0]


def test_hull_pose_goes_through_frames() -> None:
    pos, q = geometry.hull_pose(10.0, 4.0, 7.0, 0.0, 0.2, math.pi / 2)
    np.testing.assert_allclose(pos, [10.0, -4.0, -7.0])  # z up: depth 7 is z = -7
    np.testing.assert_allclose(q, frames.quat_mj_from_euler(0.0, 0.2, math.pi / 2))
    # Heading east (psi = 90 deg) points the nose along viewer -y (y is west).
    nose = frames.matrix_from_quat(q) @ np.array([1.0, 0.0, 0.0])
    assert nose[1] < -0.9 and nose[2] > 0.1  # theta > 0 is nose up


def _farthest_point(ob) -> float:
    """Exact distance from the centre to the farthest surface point of a primitive."""
    if ob.kind == "sphere":
        return ob.radius
    if ob.kind == "box":
        return float(np.linalg.norm(ob.size) / 2)
    if ob.kind == "cylinder":
        return math.hypot(ob.radius, ob.length / 2)
    return ob.length / 2 + ob.radius  # capsule


def test_obstacle_meshes_match_their_records(scenario: Scenario) -> None:
    for ob in scenario.obstacles:
        m = geometry.obstacle_mesh(ob)
        np.testing.assert_allclose(m.position, frames.ned_to_mj(ob.position))
        R = frames.matrix_from_quat(m.wxyz)
        world = m.vertices @ R.T + m.position
        centre_ned = frames.mj_to_ned(world.mean(axis=0))
        np.testing.assert_allclose(centre_ned, ob.position, atol=0.05)
        r = np.linalg.norm(world - m.position, axis=1).max()
        assert r == pytest.approx(_farthest_point(ob), rel=0.02)


def test_tree_and_polyline_segments() -> None:
    nodes = np.array([[0.0, 0, 1], [1, 0, 1], [1, 1, 2]])
    seg = geometry.tree_segments(nodes, np.array([-1, 0, 1]))
    assert seg.shape == (2, 2, 3)
    np.testing.assert_allclose(seg[1], frames.ned_positions_to_viewer(nodes[[1, 2]]))
    assert geometry.polyline_segments(nodes).shape == (2, 2, 3)
    assert geometry.polyline_segments(nodes[:1]).shape == (0, 2, 3)


def _wait(cond, timeout: float = 10.0) -> bool:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.02)
    return False


def test_runner_play_pause_step_reset_speed(scenario: Scenario) -> None:
    r = SimRunner(scenario, speed=20.0)
    r.start()
    try:
        time.sleep(0.1)
        assert r.snapshot.t == 0.0  # paused until asked
        r.request_step(3)
        assert _wait(lambda: r.snapshot.rows == 3)
        r.set_playing(True)
        w0, t0 = time.perf_counter(), r.snapshot.t
        time.sleep(1.0)
        r.set_playing(False)
        rtf = (r.snapshot.t - t0) / (time.perf_counter() - w0)
        assert 12.0 < rtf < 25.0, rtf  # paced to the requested x20
        gen = r.snapshot.generation
        r.request_reset()
        assert _wait(lambda: r.snapshot.generation > gen and r.snapshot.t == 0.0)
        assert not r.stats.errors
    finally:
        r.stop()


def test_runner_replan_seed_planner_goal(scenario: Scenario) -> None:
    r = SimRunner(scenario)
    r.start()
    try:
        before = r.plan.waypoints.copy()
        r.request_replan(seed=11, planner="rrt_star", controller="pd")
        assert _wait(lambda: r.plan.seed == 11)
        assert r.scenario.planner.algorithm == "rrt_star"
        assert r.scenario.controller.type == "pd"
        assert r.plan.waypoints.shape != before.shape or not np.allclose(r.plan.waypoints, before)
        goal = np.array([70.0, -15.0, 8.0])
        r.request_replan(goal=goal)
        assert _wait(lambda: np.allclose(r.scenario.route.goal, goal))
        np.testing.assert_allclose(r.plan.waypoints[-1], goal)
        # A goal inside an obstacle is refused with a message; the plan stays.
        r.request_replan(goal=np.array([35.0, 0.0, 11.0]))
        assert _wait(lambda: "goal not moved" in r.snapshot.message)
        np.testing.assert_allclose(r.scenario.route.goal, goal)
    finally:
        r.stop()


def test_goal_problem_and_overrides(scenario: Scenario) -> None:
    assert goal_problem(scenario, np.array([70.0, 0.0, 10.0])) is None
    assert "outside" in goal_problem(scenario, np.array([500.0, 0.0, 10.0]))
    sc = scenario_with(scenario, goal=np.array([70.0, 0.0, 10.0]), planner="rrt_star")
    assert sc.route.goal[0] == 70.0 and sc.planner.algorithm == "rrt_star"
    assert scenario.route.goal[0] == 72.0  # the original is untouched


def test_busy_port_is_a_clear_error(scenario: Scenario) -> None:
    from uuv_mujoco.errors import UserInputError
    from uuv_mujoco.viewer import ViewerApp, ViewerError

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ViewerError, match=f"port {port} .* busy") as info:
            ViewerApp(scenario, port=port)
        assert isinstance(info.value, UserInputError)
        assert "\n" not in str(info.value)


def test_html_recording_is_self_contained(scenario: Scenario, tmp_path: Path) -> None:
    from uuv_mujoco.mission import run_mission
    from uuv_mujoco.viewer import write_html_recording

    res = run_mission(scenario)
    out = write_html_recording(res, scenario, tmp_path / "rec.html", speed=20.0, fps=10.0)
    html = out.read_text()
    assert "window.__VISER_EMBED_DATA__=" in html
    # No external script or stylesheet: it plays from the file alone.
    assert 'src="http' not in html and 'href="http' not in html
    assert out.stat().st_size > 500_000


def test_replay_of_a_run_directory(scenario: Scenario, tmp_path: Path) -> None:
    from uuv_mujoco.mission import run_mission
    from uuv_mujoco.mission.run_dir import write_run
    from uuv_mujoco.viewer.replay import ReplaySource, load_run

    res = run_mission(scenario)
    write_run(tmp_path, res, plots=False)
    run = load_run(tmp_path)
    np.testing.assert_allclose(run.log, res.log.data)
    np.testing.assert_allclose(run.plan.waypoints, res.plan.waypoints)
    src = ReplaySource(run, speed=50.0)
    src.seek(30.0)
    src._t = 30.0
    snap = src._make_snapshot()
    assert abs(snap.t - 30.0) < 0.02 and snap.rows == int(
        np.searchsorted(run.log[:, 0], 30.0, "right")
    )
    src.seek(1e9)
    assert src._make_snapshot().status in ("done", "time_limit")


def test_speed_dropdown_follows_a_speed_set_from_python(scenario: Scenario) -> None:
    from uuv_mujoco.viewer import ViewerApp

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with ViewerApp(scenario, port=port, speed=10.0) as app:
        assert app.speed_dd.value == "10"
        app.runner.set_speed(2.0)
        assert _wait(lambda: app.speed_dd.value == "2"), app.speed_dd.value
        # A speed between the choices shows the nearest one and is not rounded to it.
        app.runner.set_speed(30.0)
        assert _wait(lambda: app.speed_dd.value == "20"), app.speed_dd.value
        time.sleep(0.3)
        assert app.runner.speed == 30.0
        # Choosing in the GUI still sets the speed.
        app.speed_dd.value = "0.5"
        assert app.runner.speed == 0.5
        time.sleep(0.3)
        assert app.speed_dd.value == "0.5" and app.runner.speed == 0.5


def test_current_arrows_point_downstream_in_the_viewer_frame() -> None:
    pts = geometry.current_grid(np.array([10.0, 0.0, 5.0]), spacing=6.0, n=5)
    assert pts.shape == (25, 3) and np.allclose(pts[:, 2], 5.0)
    assert np.allclose(pts.mean(axis=0), (10.0, 0.0, 5.0))
    east = np.tile([0.0, 0.3, 0.0], (25, 1))  # NED east is the viewer's -y
    segs = geometry.arrow_segments(pts, east, scale=10.0)
    assert segs.shape == (75, 2, 3)
    shafts = segs[:25]
    d = shafts[:, 1] - shafts[:, 0]
    assert np.allclose(d, (0.0, -3.0, 0.0), atol=1e-5)
    down = geometry.arrow_segments(pts[:1], np.array([[0.0, 0.0, 0.2]]), scale=10.0)
    assert np.allclose(down[0, 1] - down[0, 0], (0.0, 0.0, -2.0), atol=1e-5)  # z up


def test_the_current_is_drawn_and_charted_live(tmp_path: Path) -> None:
    from uuv_mujoco.viewer import ViewerApp
    from uuv_mujoco.viewer.app import current_sampler
    from uuv_mujoco.viewer.charts import CHARTS

    still = load_scenario(paths_scenarios() / "paper_mission.toml")
    assert current_sampler(still) is None
    sc = load_scenario(paths_scenarios() / "paper_mission_current.toml")
    sample = current_sampler(sc)
    assert sample is not None
    here = np.array([0.1, 0.2, 0.0])
    assert np.array_equal(sample(3.0, np.zeros((4, 3)), here), np.tile(here, (4, 1)))
    assert "cross_track" in {key for key, _, _ in CHARTS}
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with ViewerApp(sc, port=port, speed=50.0, playing=True) as app:
        assert _wait(lambda: app.runner.snapshot.rows > 300, timeout=30.0)
        assert _wait(lambda: app.nodes.current.visible, timeout=5.0)
        xte = app.charts.handles["cross_track"].data
        assert len(xte) == 3 and len(xte[0]) > 10


def paths_scenarios() -> Path:
    from uuv_mujoco import paths

    return paths.scenarios_dir()
