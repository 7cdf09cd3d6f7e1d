"""Hard edges: bad meshes and extreme inputs fail cleanly, and safety is part of the verdict."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from uuv_mujoco import paths
from uuv_mujoco.cli import main
from uuv_mujoco.mission.metrics import METRIC_KEYS
from uuv_mujoco.vehicle.model import VehicleConfig, build_vehicle, hull_bounding_radius

LEG = """
seed = 1
[workspace]
x = [-10.0, 80.0]
y = [-20.0, 20.0]
depth = [0.0, 20.0]
[route]
waypoints = [[0.0, 0.0, 8.0], [60.0, 0.0, 8.0]]
[timing]
time_limit = 150.0
"""


def write(tmp: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def run_cli(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def assert_bad_input(code: int, err: str, *needles: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, (code, err)
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


# ---- meshes ------------------------------------------------------------------------------
def _bad_meshes(d: Path) -> dict[str, str]:
    """file name -> a word its error must contain."""
    m = trimesh.creation.icosphere(2)
    V = m.vertices.copy()
    V[5] = np.nan
    trimesh.Trimesh(V, m.faces, process=False).export(d / "nan.stl")
    tri = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False)
    tri.export(d / "triangle.stl")
    (d / "index.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 9\n")
    (d / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n")
    (d / "zero_area.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 2 0 0\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\nf 1 2 5\n"
    )
    (d / "empty.obj").write_text("# nothing here\n")
    return {
        "nan.stl": "non-finite",
        "triangle.stl": "4",
        "index.obj": "index",
        "flat.obj": "flat",
        "zero_area.obj": "zero-area",
        "empty.obj": "empty",
    }


@pytest.mark.parametrize("command", ["run", "plan"])
def test_bad_meshes_exit_2_with_one_line_and_write_nothing(tmp_path: Path, capsys, command):
    for name, word in _bad_meshes(tmp_path).items():
        text = LEG + (
            f'[[obstacles]]\ntype = "mesh"\nfile = "{name}"\nposition = [30.0, 10.0, 8.0]\n'
        )
        sc = write(tmp_path, text)
        out = tmp_path / f"out_{command}_{name}"
        code, _, err = run_cli([command, str(sc), "--out", str(out), "--quiet"], capsys)
        assert_bad_input(code, err, "obstacles[0].file", word)
        assert not out.exists(), name


def test_an_open_surface_mujoco_can_collide_is_still_allowed(tmp_path: Path) -> None:
    from uuv_mujoco.scenario import ScenarioWarning, load_scenario

    box = trimesh.creation.box(extents=(4, 4, 4))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)  # one side open
    open_box.export(tmp_path / "open.stl")
    text = LEG + '[[obstacles]]\ntype = "mesh"\nfile = "open.stl"\nposition = [30.0, 10.0, 8.0]\n'
    with pytest.warns(ScenarioWarning, match="not watertight"):
        sc = load_scenario(write(tmp_path, text))
    assert not sc.obstacles[0].watertight


# ---- clearance, workspace and contacts in the verdict -----------------------------------
WALL_NEAR_TRACK = """
[[obstacles]]
type = "box"
name = "quay"
position = [30.0, 1.1, 8.0]
size = [12.0, 1.0, 6.0]
"""


def test_broken_clearance_fails_the_mission_without_a_contact(tmp_path: Path, capsys) -> None:
    # The quay's face is 0.6 m from the track: inside the hull's bounding sphere (1.065 m)
    # though the slender hull (radius 0.195 m) never touches it.
    sc = write(tmp_path, LEG + WALL_NEAR_TRACK)
    out = tmp_path / "run"
    code, _, _ = run_cli(["run", str(sc), "--out", str(out), "--quiet", "--no-plots"], capsys)
    m = json.loads((out / "metrics.json").read_text())
    assert code == 1 and not m["success"] and m["contacts"] == 0
    v = m["clearance_violations"]
    assert v["count"] > 0 and 0.3 < v["worst_depth"] < 0.6 and "quay" in v["obstacle"]
    assert "clearance" in m["failure"] and "quay" in m["failure"] and "t = " in m["failure"]
    assert m["min_clearance"] == pytest.approx(-v["worst_depth"])
    # Under "warn" the same flight succeeds and still reports the violation.
    warn = write(tmp_path, LEG + WALL_NEAR_TRACK + '[mission]\nclearance_policy = "warn"\n')
    code, _, _ = run_cli(["run", str(warn), "--out", str(out), "--force", "--quiet"], capsys)
    m = json.loads((out / "metrics.json").read_text())
    assert code == 0 and m["success"] and m["clearance_violations"]["count"] == v["count"]


def test_leaving_the_workspace_fails_the_mission(tmp_path: Path, capsys) -> None:
    text = LEG.replace("y = [-20.0, 20.0]", "y = [-5.0, 5.0]") + (
        "[current]\nvelocity_ned = [0.0, 3.6, 0.0]\n"
    )
    out = tmp_path / "run"
    code, _, _ = run_cli(["run", str(write(tmp_path, text)), "--out", str(out), "--quiet"], capsys)
    m = json.loads((out / "metrics.json").read_text())
    assert code == 1 and m["left_workspace"] and m["ending"] == "left_workspace"
    assert m["failure"].startswith("left the workspace at t = ") and "y = " in m["failure"]
    y = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, usecols=2)
    assert y.max() <= 5.0 + m["clearance_radius"] + 0.05  # stopped as soon as it left


def test_a_route_into_an_obstacle_ends_in_contact(tmp_path: Path, capsys) -> None:
    text = LEG + (
        '[[obstacles]]\ntype = "box"\nname = "pier"\nposition = [30.0, 0.0, 8.0]\n'
        "size = [2.0, 8.0, 8.0]\n"
    )
    out = tmp_path / "run"
    code, _, _ = run_cli(["run", str(write(tmp_path, text)), "--out", str(out), "--quiet"], capsys)
    m = json.loads((out / "metrics.json").read_text())
    events = json.loads((out / "events.json").read_text())
    assert code == 1 and not m["success"] and m["contacts"] >= 1
    assert m["failure"].startswith("contact with obstacle/0/pier")
    hits = [e for e in events if e["kind"] == "contact"]
    assert hits and hits[0]["geom"].startswith("obstacle/0/pier") and 20 < hits[0]["time"] < 60


# A wall across the whole workspace: planning fails (TIMEOUT).
WALLED = LEG.replace("waypoints = [[0.0, 0.0, 8.0], [60.0, 0.0, 8.0]]", "").replace(
    "[route]", "[route]\nstart = [0.0, 0.0, 8.0]\ngoal = [60.0, 0.0, 8.0]"
) + (
    '[planner]\nmax_iterations = 200\n[[obstacles]]\ntype = "box"\n'
    "position = [30.0, 0.0, 10.0]\nsize = [2.0, 100.0, 100.0]\n"
)


def test_metrics_always_have_the_full_key_set(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert run_cli(["run", str(write(tmp_path, WALLED)), "--out", str(out), "--quiet"], capsys)[0]
    no_plan = json.loads((out / "metrics.json").read_text())
    assert no_plan["failure"] == "no plan: TIMEOUT"
    code, _, _ = run_cli(["run", str(write(tmp_path, LEG)), "--out", str(out), "--force"], capsys)
    flown = json.loads((out / "metrics.json").read_text())
    assert code == 0
    for m in (no_plan, flown):
        assert set(METRIC_KEYS) <= set(m), set(METRIC_KEYS) - set(m)
    assert no_plan["cross_track_rms"] is None and flown["cross_track_rms"] is not None
    assert [w["miss_distance"] for w in flown["waypoints_reached"]][-1] <= 3.0


# ---- the hull collides as drawn ------------------------------------------------------------
def test_the_collision_capsule_holds_every_visual_vertex() -> None:
    model, _ = build_vehicle(VehicleConfig(dof=6))
    g = model.geom("hull_visual")
    mesh = int(model.geom_dataid[g.id])
    adr, n = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, g.quat)
    V = model.mesh_vert[adr : adr + n] @ R.reshape(3, 3).T + g.pos
    c = model.geom("hull_collision")
    assert c.type == mujoco.mjtGeom.mjGEOM_CAPSULE
    Rc = np.zeros(9)
    mujoco.mju_quat2Mat(Rc, c.quat)
    axis = Rc.reshape(3, 3)[:, 2]
    radius, half = float(c.size[0]), float(c.size[1])
    t = np.clip((V - c.pos) @ axis, -half, half)
    dist = np.linalg.norm(V - (c.pos + t[:, None] * axis), axis=1)
    assert dist.max() <= radius + 1e-3, dist.max() - radius
    # The nose and the tail of the drawn hull are both covered.
    assert V[:, 0].max() > 1.06 and V[:, 0].min() < -0.93


def test_min_clearance_uses_the_hulls_bounding_sphere(tmp_path: Path) -> None:
    model, _ = build_vehicle(VehicleConfig(dof=5))
    r = hull_bounding_radius(model)
    assert r == pytest.approx(1.0654, abs=1e-3)
    doc = (paths.models_dir().parent / "docs" / "scenario-format.md").read_text()
    assert "bounding sphere" in doc and "1.065" in doc


# ---- extreme values ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("change", "needles"),
    [
        (("x = [-10.0, 80.0]", "x = [-1e300, 1e300]"), ("workspace.x", "1000000")),
        (("waypoints = [[0.0, 0.0, 8.0]", "waypoints = [[0.0, 0.0, 1e7]"), ("route.waypoints",)),
        (("seed = 1", 'seed = 1\nname = "a\\u0000b"'), ("name", "printable")),
        # Finite but absurd physics: bad input (exit 2), not a run that diverges (exit 1).
        (
            ("seed = 1", "seed = 1\n[current]\nvelocity_ned = [0.0, 1e300, 0.0]"),
            ("current.velocity_ned[1]", "10"),
        ),
        (
            ("seed = 1", "seed = 1\n[vehicle]\noverrides.hydro_volume = -1e300"),
            ("vehicle.overrides.hydro_volume", "[0, 1e+06]"),
        ),
        (("seed = 1", "seed = 1\n[surge]\ncruise_speed = 1e300"), ("surge.cruise_speed", "10")),
        (
            ("seed = 1", 'seed = 1\n[controller]\nparams_file = "a\\u0000b.json"'),
            ("controller.params_file", "printable", "\\x00"),
        ),
    ],
)
def test_extreme_values_are_one_line_errors(tmp_path: Path, capsys, change, needles) -> None:
    text = LEG.replace(*change)
    assert text != LEG
    out = tmp_path / "run"
    code, _, err = run_cli(["run", str(write(tmp_path, text)), "--out", str(out)], capsys)
    assert_bad_input(code, err, *needles)
    assert not out.exists()


def test_a_nul_in_a_mesh_path_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    text = (
        LEG
        + '[[obstacles]]\ntype = "mesh"\nfile = "rock\\u0000.stl"\nposition = [30.0, 9.0, 8.0]\n'
    )
    out = tmp_path / "o"
    code, _, err = run_cli(["run", str(write(tmp_path, text)), "--out", str(out)], capsys)
    assert_bad_input(code, err, "obstacles[0].file", "printable", "\\x00")
    assert "\x00" not in err and not out.exists()


def test_mesh_coordinates_are_bounded_without_numpy_warnings(tmp_path: Path, capsys) -> None:
    (tmp_path / "huge.obj").write_text(
        "v 0 0 0\nv 1e300 0 0\nv 0 1e300 0\nv 0 0 1e300\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 1 4 3\n"
    )
    text = LEG + '[[obstacles]]\ntype = "mesh"\nfile = "huge.obj"\nposition = [30.0, 9.0, 8.0]\n'
    out = tmp_path / "o"
    code, _, err = run_cli(["run", str(write(tmp_path, text)), "--out", str(out)], capsys)
    assert_bad_input(code, err, "obstacles[0].file", "huge.obj", "1e+06")
    assert not out.exists()


def test_run_files_are_strict_json_when_planning_fails(tmp_path: Path, capsys) -> None:
    text = WALLED  # no plan: the infinite path cost must be null
    out = tmp_path / "o"
    code, _, _ = run_cli(["run", str(write(tmp_path, text)), "--out", str(out), "--quiet"], capsys)

    def reject(token: str) -> None:
        raise AssertionError(f"non-standard JSON token {token}")

    assert code in (1, 2)
    for f in ("plan.json", "metrics.json", "events.json"):
        if (out / f).exists():
            json.loads((out / f).read_text(), parse_constant=reject)
    assert code == 1 and json.loads((out / "plan.json").read_text())["cost"] is None


def test_obstacle_names_must_be_printable(tmp_path: Path, capsys) -> None:
    text = LEG + (
        '[[obstacles]]\ntype = "sphere"\nname = "rock\\u0000x"\nposition = [30.0, 9.0, 8.0]\n'
        "radius = 2.0\n"
    )
    code, _, err = run_cli(
        ["plan", str(write(tmp_path, text)), "--out", str(tmp_path / "o")], capsys
    )
    assert_bad_input(code, err, "obstacles[0].name", "printable")


def test_cli_argument_errors_are_one_line(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["run", "--seed", "seven"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--seed" in err and "usage" not in err


def test_quiet_means_silent_even_when_start_equals_goal(tmp_path: Path) -> None:
    text = LEG.replace("waypoints = [[0.0, 0.0, 8.0], [60.0, 0.0, 8.0]]", "").replace(
        "[route]", "[route]\nstart = [0.0, 0.0, 8.0]\ngoal = [0.0, 0.0, 8.0]"
    )
    sc = write(tmp_path, text)
    proc = subprocess.run(
        [sys.executable, "-m", "uuv_mujoco.cli", "plan", str(sc), "--out", str(tmp_path / "o"),
         "--quiet"],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert proc.stdout == "" and proc.stderr == "", proc.stderr
    assert proc.returncode in (0, 1)


def test_a_diverged_run_fails_cleanly_and_keeps_the_log_in_out(tmp_path: Path, capsys) -> None:
    # Explicit Euler with a huge linear damping is unstable from the first steps.
    text = LEG + (
        "[vehicle.overrides]\nhydro_damping_linear = [1e7, 100, 100, 10, 50, 50]\n[timing]\n"
    ).replace("[timing]\n", "")
    text = text.replace("time_limit = 150.0", 'time_limit = 150.0\nintegrator = "Euler"')
    text = text.replace("[vehicle.overrides]", "[vehicle]\noverrides.hydro_damping_linear")
    text = text.replace(
        "overrides.hydro_damping_linear\nhydro_damping_linear =", "overrides.hydro_damping_linear ="
    )
    out = tmp_path / "run"
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        code, _, _ = run_cli(["run", str(write(tmp_path, text)), "--out", str(out)], capsys)
    finally:
        os.chdir(cwd)
    m = json.loads((out / "metrics.json").read_text())
    assert code == 1 and m["ending"] == "diverged" and m["failure"].startswith("diverged at t = ")
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    rows = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.all(np.isfinite(rows)) and m["theta_max_abs"] is not None
    assert m["contacts"] == 0


def test_force_replaces_a_run_and_refuses_other_folders(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    sc = write(tmp_path, LEG)
    assert run_cli(["run", str(sc), "--out", str(out), "--quiet", "--no-plots"], capsys)[0] == 0
    (out / "trajectory_old.csv").write_text("stale\n")  # a file an older run left
    assert run_cli(["plan", str(sc), "--out", str(out), "--force", "--quiet"], capsys)[0] == 0
    assert not (out / "trajectory.csv").exists() and not (out / "trajectory_old.csv").exists()
    assert (out / "plan.json").is_file()
    mine = tmp_path / "thesis"
    mine.mkdir()
    (mine / "chapter1.tex").write_text("precious\n")
    code, _, err = run_cli(["plan", str(sc), "--out", str(mine), "--force"], capsys)
    assert_bad_input(code, err, "chapter1.tex")
    assert (mine / "chapter1.tex").read_text() == "precious\n"
