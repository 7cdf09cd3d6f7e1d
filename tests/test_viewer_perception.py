"""The viewer's perception overlay without a browser: the fan's outline (against an
independent rotation), and on a short mission with an uncharted box ahead, live and in
replay, the returns, the map cells and the replanned paths that the nodes show."""

from __future__ import annotations

import itertools
import math
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uuv_mujoco import run_mission
from uuv_mujoco.mission.run_dir import write_run
from uuv_mujoco.perception.config import SonarConfig
from uuv_mujoco.scenario import Scenario
from uuv_mujoco.scenario.loader import scenario_from_dict
from uuv_mujoco.viewer.perception_track import ARC_POINTS, SonarFan, fan_outline
from uuv_mujoco.viewer.runner import SimRunner

SCENARIOS = Path(__file__).resolve().parents[1] / "models" / "scenarios"
TO_VIEWER = np.diag([1.0, -1.0, -1.0])  # NED -> the viewer's z-up world, written out here
BOX_CENTRE, BOX_HALF = np.array([24.0, 0.0, 6.0]), np.array([1.0, 5.0, 3.0])
SEABED = 12.0
# An uncharted box 22 m ahead of a straight route; the planner's clock cap is far above what
# its iteration budget takes, so the replans are the same on any machine.
DOC = {
    "name": "viewer_perception",
    "seed": 5,
    "workspace": {"x": [0.0, 60.0], "y": [-20.0, 20.0], "depth": [0.0, SEABED]},
    "route": {"start": [2.0, 0.0, 6.0], "goal": [55.0, 0.0, 6.0]},
    "obstacles": [
        {
            "type": "box",
            "name": "block",
            "position": BOX_CENTRE.tolist(),
            "size": (2 * BOX_HALF).tolist(),
        },
    ],
    "planner": {
        "algorithm": "rrt_star",
        "max_iterations": 400,
        "range": 10.0,
        "vehicle_radius": 1.1,
        "clearance": 1.0,
        "min_segment": 8.0,
    },
    "guidance": {"mode": "point", "acceptance_radius": 3.0},
    "surge": {"cruise_speed": 0.7},
    "timing": {"time_limit": 15.0},
    "perception": {
        "map": "unknown",
        "replan_budget_s": 5.0,
        "replan_max_iterations": 300,
        "sonar": {"beams_h": 32, "beams_v": 4},
    },
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(cond, timeout: float = 20.0) -> bool:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.02)
    return False


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return scenario_from_dict(DOC, base_dir=SCENARIOS)


@pytest.fixture(scope="module")
def flown(scenario: Scenario) -> SimRunner:
    """A runner whose flight was stepped to its end on this thread (no sim thread)."""
    runner = SimRunner(scenario)
    while runner.flight.step():
        pass
    return runner


def _box_distance(p: np.ndarray) -> np.ndarray:
    """Distance of NED points (n, 3) from the box (0 inside)."""
    d = np.maximum(np.abs(p - BOX_CENTRE) - BOX_HALF, 0.0)
    return np.linalg.norm(d, axis=1)


def _viewer(p_ned: np.ndarray) -> np.ndarray:
    return np.asarray(p_ned, dtype=float) @ TO_VIEWER.T


# ---- the fan's geometry ----------------------------------------------------------------------
def test_fan_outline_is_the_field_of_view_at_the_site_pose() -> None:
    tilt = Rotation.from_euler("y", -15, degrees=True).as_matrix()  # site pitched 15 deg up
    fan = SonarFan(np.array([0.9, 0.1, 0.2]), tilt, 90.0, 30.0, 40.0)
    pose = (10.0, -5.0, 7.0, 0.1, 0.2, 2.0)
    seg = fan_outline(pose, fan).astype(float)
    assert seg.shape == (4 + 4 * (ARC_POINTS - 1), 2, 3)
    R = Rotation.from_euler("ZYX", [pose[5], pose[4], pose[3]]).as_matrix()  # body -> NED
    site = np.array(pose[:3]) + R @ fan.r_site
    ned = seg @ TO_VIEWER  # back to NED (TO_VIEWER is its own inverse)
    np.testing.assert_allclose(ned[:4, 0], np.tile(site, (4, 1)), atol=1e-4)
    # Every far point is at the maximum range, at an angle within the fields of view, and
    # the four edge beams are the corners (+-45 deg, +-15 deg) in the site frame.
    far = ned[:, 1] - site
    np.testing.assert_allclose(np.linalg.norm(far, axis=1), 40.0, atol=1e-3)
    in_site = far @ (R @ tilt)  # rows: the site frame (FRD)
    az = np.degrees(np.arctan2(in_site[:, 1], in_site[:, 0]))
    el = np.degrees(np.arcsin(-in_site[:, 2] / 40.0))
    assert np.all(np.abs(az) <= 45.0 + 1e-3) and np.all(np.abs(el) <= 15.0 + 1e-3)
    np.testing.assert_allclose(np.abs(az[:4]), 45.0, atol=1e-3)
    np.testing.assert_allclose(np.abs(el[:4]), 15.0, atol=1e-3)
    assert {(np.sign(a), np.sign(e)) for a, e in zip(az[:4], el[:4], strict=True)} == {
        (1, 1), (1, -1), (-1, 1), (-1, -1)
    }  # fmt: skip
    # The arcs are closed polylines along the boundary: segment k ends where k + 1 starts.
    arcs = seg[4:].reshape(4, ARC_POINTS - 1, 2, 3)
    np.testing.assert_allclose(arcs[:, 1:, 0], arcs[:, :-1, 1], atol=1e-5)


# ---- live ----------------------------------------------------------------------------------
def test_the_live_view_copies_the_returns_the_cells_and_the_replans(flown: SimRunner) -> None:
    f = flown.flight
    loop = f.perception
    assert loop is not None and f.finished and loop.n_scans > 10
    view = flown._make_snapshot().perception
    assert view is not None and view.scans == loop.n_scans
    # The returns: the latest ping's points, beams without a return dropped, in the viewer.
    _origin, points = loop.last_scan
    hit = ~np.isnan(points).any(axis=1)
    assert hit.sum() > 20
    np.testing.assert_allclose(view.returns, _viewer(points[hit]), atol=1e-4)
    # ... and they lie on the box, the seabed or the surface (0.05 m range noise).
    on = (_box_distance(points[hit]) < 0.3) | (np.abs(points[hit, 2] - SEABED) < 0.3)
    on |= np.abs(points[hit, 2]) < 0.3
    assert on.all()
    # The cells: the grid's occupied obstacle cells, their centres recomputed here.
    g = loop.grid
    idx = np.argwhere((g.logodds > 0) & g.obstacle)
    centres = g.origin + (idx + 0.5) * g.resolution
    assert len(centres) > 50
    np.testing.assert_allclose(view.cells, _viewer(centres), atol=1e-4)
    assert np.all(_box_distance(centres) <= math.sqrt(3) * g.resolution + 0.2)
    assert view.resolution == 0.5
    # The replans: one polyline per path found, from the vehicle then to the goal, clear of
    # the box all along (sampled every 2 % of each leg).
    found = [e for e in f.events if e.kind == "replan" and e.detail["status"] == "EXACT_SOLUTION"]
    assert len(found) >= 1 and len(view.paths) == len(found)
    t_log = f.log.data[: f.log.n, 0]
    for path, e in zip(view.paths, found, strict=True):
        ned = np.asarray(path, dtype=float) @ TO_VIEWER
        k = int(np.searchsorted(t_log, e.time - 1e-9))
        np.testing.assert_allclose(ned[0], f.log.data[k, 1:4], atol=0.05)
        np.testing.assert_allclose(ned[-1], DOC["route"]["goal"], atol=1e-3)
        along = np.concatenate([a + np.linspace(0, 1, 50)[:, None] * (b - a)
                                for a, b in itertools.pairwise(ned)])  # fmt: skip
        assert _box_distance(along).min() > 0.5  # the box's unseen edges are nearer 2.1 m
    # Nothing read twice: an unchanged flight gives the same view object.
    assert flown._make_snapshot().perception is flown._make_snapshot().perception


def test_the_viewer_shows_the_overlay_live_and_a_reset_clears_it(scenario: Scenario) -> None:
    from uuv_mujoco.viewer import ViewerApp
    from uuv_mujoco.viewer.perception_nodes import PERCEPTION_LABEL

    with ViewerApp(scenario, port=free_port(), speed=50.0, playing=True) as app:
        assert app.host == "127.0.0.1"
        nodes = app.perception_nodes
        assert nodes is not None and app.perception_cb.label == PERCEPTION_LABEL
        assert _wait(lambda: app.runner.snapshot.status == "time_limit")
        snap = app.runner.snapshot
        view = snap.perception
        assert _wait(lambda: nodes._view is view and all(nodes._avail.values()), timeout=5.0)
        for name in ("/perception/fan", "/perception/returns", "/perception/cells",
                     "/perception/replan_latest", "/perception/replans/0"):  # fmt: skip
            assert app.server.scene.get_handle_by_name(name) is not None, name
        np.testing.assert_allclose(nodes.fan.points, fan_outline(snap.pose, view.fan), atol=1e-5)
        loop = app.runner.flight.perception
        hit = ~np.isnan(loop.last_scan[1]).any(axis=1)
        np.testing.assert_allclose(nodes.returns.points, _viewer(loop.last_scan[1][hit]), atol=1e-4)
        cells = loop.grid.occupied_centres()
        np.testing.assert_allclose(nodes.cells.points, _viewer(cells), atol=1e-4)
        assert nodes.cells.point_size == 0.5
        assert len(nodes.replans) == len(view.paths) >= 1
        last = np.asarray(view.paths[-1])
        np.testing.assert_allclose(nodes.latest.points[:, 0], last[:-1], atol=1e-5)
        np.testing.assert_allclose(nodes.latest.points[-1, 1], last[-1], atol=1e-5)
        np.testing.assert_allclose(nodes.replans[0].points[0, 0], view.paths[0][0], atol=1e-5)
        app.perception_cb.value = False
        assert not any(h.visible for h in (nodes.fan, nodes.returns, nodes.cells, nodes.latest))
        assert not any(h.visible for h in nodes.replans)
        app.perception_cb.value = True
        assert _wait(lambda: nodes.fan.visible and nodes.cells.visible)
        app.runner.set_playing(False)
        gen = snap.generation
        app.runner.request_reset()  # a new flight: a new loop, nothing seen yet
        assert _wait(lambda: app.runner.snapshot.generation > gen)
        assert _wait(lambda: not nodes.replans and not nodes.cells.visible, timeout=5.0)
        assert not nodes.returns.visible and not nodes.latest.visible
        assert not app.runner.stats.errors


def test_a_scenario_without_perception_has_no_overlay(scenario: Scenario) -> None:
    from uuv_mujoco.viewer import ViewerApp

    doc = {k: v for k, v in DOC.items() if k != "perception"}
    plain = scenario_from_dict(doc, base_dir=SCENARIOS)
    runner = SimRunner(plain)
    assert runner.snapshot.perception is None
    with ViewerApp(plain, port=free_port()) as app:
        assert app.perception_nodes is None and not hasattr(app, "perception_cb")
        assert app.server.scene.get_handle_by_name("/perception/fan") is None
        assert app.server.scene.get_handle_by_name("/hull") is not None


# ---- replay --------------------------------------------------------------------------------
def test_replay_shows_the_saved_map_and_the_replans_up_to_the_time(
    scenario: Scenario, tmp_path: Path
) -> None:
    from uuv_mujoco.viewer import ViewerApp
    from uuv_mujoco.viewer.replay import ReplaySource, load_run

    result = run_mission(scenario)
    write_run(tmp_path, result, plots=False)
    run = load_run(tmp_path)
    assert run.perception is not None
    with np.load(tmp_path / "map.npz") as z:
        saved = z["occupied_centres"]
    assert len(saved) > 50
    times = [e["time"] for e in run.events if e["kind"] == "replan" and "path" in e]
    assert len(times) >= 2 and times == sorted(times)
    src = ReplaySource(run)
    for i, t in enumerate(times):  # pings are 0.2 s apart: t + 0.05 is before the next
        src.seek(t + 0.05)
        view = src._make_snapshot().perception
        assert view is not None and len(view.paths) == i + 1 and len(view.returns) == 0
        np.testing.assert_allclose(view.cells, _viewer(saved), atol=1e-4)
    path0 = next(e["path"] for e in run.events if e["kind"] == "replan" and "path" in e)
    np.testing.assert_allclose(view.paths[0], _viewer(np.array(path0)), atol=1e-4)
    assert view.fan is not None and view.fan.max_range == SonarConfig().range[1]
    with ViewerApp(None, port=free_port(), run_dir=tmp_path) as app:
        nodes = app.perception_nodes
        assert nodes is not None
        app.replay.seek(times[-1] + 0.05)
        assert _wait(lambda: len(nodes.replans) == len(times) and nodes.cells.visible)
        assert nodes.fan.visible and not nodes.returns.visible  # no returns are saved
        app.replay.seek(times[0] + 0.05)  # back in time: the later replans go
        assert _wait(lambda: len(nodes.replans) == 1)
        last = np.asarray(src.run.perception.view(times[0]).paths[0])
        np.testing.assert_allclose(nodes.latest.points[0, 0], last[0], atol=1e-5)
