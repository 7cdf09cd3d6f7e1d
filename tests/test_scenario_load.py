"""Scenario loading: bundled files load; every bad input is a one-line ScenarioError."""

from __future__ import annotations

import copy
import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

from uuv_mujoco import paths
from uuv_mujoco.scenario import (
    Scenario,
    ScenarioError,
    ScenarioWarning,
    load_scenario,
    scenario_from_dict,
)

BUNDLED = sorted(paths.scenarios_dir().glob("*.toml"))
ROCK = paths.models_dir() / "obstacles" / "rock.stl"

BASE = {
    "name": "t",
    "seed": 1,
    "workspace": {"x": [0.0, 100.0], "y": [-20.0, 20.0], "depth": [0.0, 15.0]},
    "route": {"start": [0.0, 0.0, 5.0], "goal": [90.0, 0.0, 8.0]},
    "obstacles": [
        {"type": "sphere", "position": [50.0, 0.0, 7.0], "radius": 4.0},
        {"type": "box", "position": [20.0, 10.0, 7.0], "size": [2.0, 2.0, 2.0]},
    ],
}


def _err(data: dict, base_dir: Path | str = ".") -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data, base_dir, label="case.toml")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("case.toml: ")
    return msg


def _mod(path: str, value: object, delete: bool = False) -> dict:
    """BASE with the dotted/indexed key set (or deleted)."""
    d = copy.deepcopy(BASE)
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    cur: object = d
    for k in keys[:-1]:
        cur = cur.setdefault(k, {}) if isinstance(cur, dict) else cur[k]  # type: ignore[index]
    if delete:
        del cur[keys[-1]]  # type: ignore[index]
    else:
        cur[keys[-1]] = value  # type: ignore[index]
    return d


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_bundled_scenarios_load(path: Path) -> None:
    s = load_scenario(path)
    assert isinstance(s, Scenario) and s.name == path.stem
    assert s.timing.physics_dt <= s.timing.control_dt
    assert s.warnings == ()


def test_bundled_set_is_complete() -> None:
    names = {p.stem for p in BUNDLED}
    assert {"paper_mission", "step_response", "arch_tunnel", "dense_field"} <= names


def test_units_and_frames_in_memory() -> None:
    d = _mod("obstacles.1.orientation_deg", [0.0, 0.0, 90.0])
    d["planner"] = {"pitch_limit_deg": 30.0}
    d["vehicle"] = {"initial": {"psi_deg": 180.0, "theta_deg": 10.0}}
    s = scenario_from_dict(d)
    assert s.planner.pitch_limit == pytest.approx(math.radians(30))
    assert s.vehicle.initial.psi == pytest.approx(math.pi)
    assert s.vehicle.initial.theta == pytest.approx(math.radians(10))
    # Yaw 90 deg: the box's body x points east in NED.
    np.testing.assert_allclose(s.obstacles[1].rotation[:, 0], [0, 1, 0], atol=1e-12)
    assert s.route.planned and s.name == "t"


def test_with_overrides() -> None:
    s = scenario_from_dict(BASE)
    t = s.with_overrides(seed=42, controller="pd")
    assert (t.seed, t.controller.type, s.seed, s.controller.type) == (42, "pd", 1, "flc")
    pitch, yaw = t.controller.build()
    assert yaw.wrap_error
    assert type(pitch).__name__ == "PDController" and pitch.kp == 7000.0
    with pytest.raises(ScenarioError):
        s.with_overrides(seed=-1)
    with pytest.raises(ScenarioError):
        s.with_overrides(controller="lqr")  # type: ignore[arg-type]


def test_fixed_waypoints() -> None:
    d = _mod("route", {"waypoints": [[0.0, 0.0, 5.0], [30.0, -10.0, 6.0], [90.0, 0.0, 8.0]]})
    s = scenario_from_dict(d)
    assert not s.route.planned and s.route.waypoints.shape == (3, 3)
    np.testing.assert_array_equal(s.route.start, [0, 0, 5])
    d["vehicle"] = {"initial": {"position": [1.0, 1.0, 5.0]}}
    s = scenario_from_dict(d)
    assert s.route.waypoints.shape == (4, 3) and s.route.start[0] == 1.0


def test_controller_params_file(tmp_path: Path) -> None:
    from control import FuzzyController

    tables = {
        "pitch": FuzzyController.calibrated_pitch(gain_e=3.0).to_params(),
        "yaw": FuzzyController.calibrated_yaw().to_params(),
    }
    import json

    (tmp_path / "flc.json").write_text(json.dumps(tables))
    s = scenario_from_dict({**BASE, "controller": {"params_file": "flc.json"}}, tmp_path)
    assert s.controller.build()[0].params.gain_e == 3.0
    (tmp_path / "bad.json").write_text('{"pitch": {}}')
    assert "controller.params_file" in _err(
        {**BASE, "controller": {"params_file": "bad.json"}}, tmp_path
    )


def test_random_field_is_deterministic_and_clear() -> None:
    d = {**BASE, "random_field": {"seed": 5, "spheres": 10, "boxes": 5, "columns": 3}}
    a, b = scenario_from_dict(d), scenario_from_dict(d)
    assert len(a.obstacles) == 2 + 18
    for oa, ob in zip(a.obstacles, b.obstacles, strict=True):
        np.testing.assert_array_equal(oa.position, ob.position)
    # Different planner seed, same field.
    c = scenario_from_dict({**d, "seed": 99})
    np.testing.assert_array_equal(c.obstacles[-1].position, a.obstacles[-1].position)


# ---- bad input -----------------------------------------------------------------------
BAD = [
    # (modification, expected fragments of the message)
    (_mod("obstacles.0.colour", "red"), ["obstacles[0].colour", "unknown key"]),
    (_mod("planner.speed", 3), ["planner.speed", "unknown key"]),
    (_mod("extra_top", 1), ["extra_top", "unknown key"]),
    (_mod("obstacles.0.radius", "4"), ["obstacles[0].radius", "wrong type"]),
    (_mod("seed", True), ["seed", "wrong type"]),
    (_mod("seed", 1.5), ["seed", "wrong type"]),
    (_mod("workspace.x", "0..100"), ["workspace.x", "wrong type"]),
    (_mod("route.goal", [1.0, 2.0]), ["route.goal", "3 items"]),
    (_mod("obstacles.0.radius", float("nan")), ["obstacles[0].radius", "finite"]),
    (
        _mod("obstacles.0.position", [1.0, float("inf"), 2.0]),
        ["obstacles[0].position[1]", "finite"],
    ),
    (
        _mod("current.velocity_ned", [0.0, float("-inf"), 0.0]),
        ["current.velocity_ned[1]", "finite"],
    ),
    (_mod("obstacles.0.radius", -1.0), ["obstacles[0].radius", "must be > 0"]),
    (_mod("obstacles.0.radius", 0.0), ["obstacles[0].radius", "must be > 0"]),
    (_mod("obstacles.1.size", [2.0, -2.0, 2.0]), ["obstacles[1].size[1]", "must be > 0"]),
    (_mod("obstacles.0.type", "cone"), ["obstacles[0]", "unknown type 'cone'"]),
    (_mod("obstacles.0.type", None, delete=True), ["obstacles[0]", "missing key 'type'"]),
    (_mod("route.goal", [50.0, 0.0, 7.0]), ["route.goal", "inside obstacle 0"]),
    (_mod("route.start", [50.0, 0.0, 2.0]), ["route.start", "within", "obstacle 0"]),
    (_mod("route.goal", [150.0, 0.0, 7.0]), ["route.goal", "outside bounds"]),
    (_mod("route.start", [10.0, 0.0, 16.0]), ["route.start", "outside bounds", "seabed"]),
    (_mod("route.start", [10.0, 0.0, -1.0]), ["route.start", "outside bounds", "minimum depth"]),
    (_mod("vehicle.initial.position", [50.0, 0.0, 7.0]), ["vehicle.initial.position", "inside"]),
    (_mod("timing.control_dt", 0.0), ["timing.control_dt", "must be > 0"]),
    (_mod("timing.physics_dt", -0.01), ["timing.physics_dt", "must be > 0"]),
    (
        _mod("timing", {"control_dt": 0.01, "physics_dt": 0.02}),
        ["timing.physics_dt", "<= control_dt"],
    ),
    (_mod("timing", {"control_dt": 0.01, "physics_dt": 0.003}), ["timing.control_dt", "multiple"]),
    (_mod("workspace.depth", [15.0, 0.0]), ["workspace.depth", "min < max"]),
    (_mod("route", None, delete=True), ["route", "missing required key"]),
    (_mod("route.waypoints", [[0.0, 0.0, 5.0]]), ["route.waypoints", "either"]),
    (_mod("vehicle.dof", 4), ["vehicle.dof", "must be 5 or 6"]),
    (_mod("vehicle.overrides", {"hydro_foo": 1.0}), ["vehicle.overrides.hydro_foo", "unknown"]),
    (_mod("vehicle.overrides", {"hydro_damping_linear": [1.0]}), ["hydro_damping_linear", "6"]),
    (
        _mod("vehicle.overrides", {"hydro_mass_total": [1.0] * 6}),
        ["vehicle.overrides", "added mass"],
    ),
    (_mod("planner.algorithm", "prm"), ["planner.algorithm", "'rrt'"]),
    (_mod("planner.pitch_limit_deg", 120.0), ["planner.pitch_limit_deg", "<= 90"]),
    (_mod("controller.type", "lqr"), ["controller.type"]),
    (_mod("controller.flc", {"pitch": {"gain_e": -1.0}}), ["controller.flc.pitch", "positive"]),
    (_mod("random_field", {"spheres": -1}), ["random_field.spheres", ">= 0"]),
    (
        _mod("random_field", {"spheres": 50, "radius": [30.0, 40.0], "keep_out": 50.0}),
        ["random_field.spheres", "could not place"],
    ),
]


@pytest.mark.parametrize(("data", "fragments"), BAD, ids=[f[0] for _, f in BAD])
def test_bad_input_names_the_field(data: dict, fragments: list[str]) -> None:
    msg = _err(data)
    for frag in fragments:
        assert frag in msg, msg


def _mesh_case(tmp_path: Path, name: str, **extra: object) -> dict:
    d = copy.deepcopy(BASE)
    d["obstacles"].append({"type": "mesh", "file": name, "position": [70.0, -10.0, 8.0], **extra})
    return d


def test_mesh_relative_to_scenario_file(tmp_path: Path) -> None:
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "rock.stl").write_bytes(ROCK.read_bytes())
    text = (
        "[workspace]\nx = [0, 100]\ny = [-20, 20]\ndepth = [0, 15]\n"
        "[route]\nstart = [0, 0, 5]\ngoal = [90, 0, 8]\n"
        '[[obstacles]]\ntype = "mesh"\nfile = "meshes/rock.stl"\nposition = [50, 0, 8]\n'
        "scale = [1, 2, 0.5]\norientation_deg = [0, 0, 45]\n"
    )
    (tmp_path / "m.toml").write_text(text)
    s = load_scenario(tmp_path / "m.toml")
    ob = s.obstacles[0]
    assert ob.kind == "mesh" and ob.watertight and ob.file == (tmp_path / "meshes/rock.stl")
    np.testing.assert_allclose(ob.vertices.mean(axis=0), [50, 0, 8], atol=1.0)


def test_mesh_missing(tmp_path: Path) -> None:
    msg = _err(_mesh_case(tmp_path, "nope.stl"), tmp_path)
    assert "obstacles[2].file" in msg and "not found" in msg and "nope.stl" in msg


def test_mesh_unsupported_format(tmp_path: Path) -> None:
    (tmp_path / "rock.xyz").write_text("1 2 3\n")
    msg = _err(_mesh_case(tmp_path, "rock.xyz"), tmp_path)
    assert "obstacles[2].file" in msg and "unsupported" in msg and "rock.xyz" in msg


@pytest.mark.parametrize("content", [b"", b"solid x\nendsolid x\n", b"\x00\x01garbage" * 7])
def test_mesh_empty_or_unreadable(tmp_path: Path, content: bytes) -> None:
    (tmp_path / "bad.stl").write_bytes(content)
    msg = _err(_mesh_case(tmp_path, "bad.stl"), tmp_path)
    assert "obstacles[2].file" in msg and "bad.stl" in msg
    assert "empty" in msg or "cannot read" in msg


def test_mesh_empty_obj(tmp_path: Path) -> None:
    (tmp_path / "e.obj").write_text("# nothing here\n")
    msg = _err(_mesh_case(tmp_path, "e.obj"), tmp_path)
    assert "obstacles[2].file" in msg and "e.obj" in msg


@pytest.mark.parametrize("scale", [-1.0, 0.0, [1.0, -2.0, 1.0]])
def test_mesh_negative_scale(tmp_path: Path, scale: object) -> None:
    (tmp_path / "rock.stl").write_bytes(ROCK.read_bytes())
    msg = _err(_mesh_case(tmp_path, "rock.stl", scale=scale), tmp_path)
    assert "obstacles[2].scale" in msg and "must be > 0" in msg


def test_non_watertight_mesh_warns(tmp_path: Path) -> None:
    m = trimesh.creation.box(extents=(4, 4, 4))
    open_box = trimesh.Trimesh(m.vertices, m.faces[:-2])  # one side missing
    open_box.export(str(tmp_path / "open.stl"))
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        s = scenario_from_dict(_mesh_case(tmp_path, "open.stl"), tmp_path)
    assert not s.obstacles[2].watertight
    assert any("not watertight" in w for w in s.warnings)
    assert any(issubclass(r.category, ScenarioWarning) for r in rec)


def test_missing_and_invalid_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"nope\.toml: file not found"):
        load_scenario(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text("[workspace\nx = 1\n")
    with pytest.raises(ScenarioError, match=r"bad\.toml: invalid TOML") as info:
        load_scenario(tmp_path / "bad.toml")
    assert "\n" not in str(info.value)
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(tmp_path / "bin.toml")
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path)  # a directory


def test_error_names_the_file(tmp_path: Path) -> None:
    text = (paths.scenarios_dir() / "paper_mission.toml").read_text()
    text = text.replace("radius = 6.0", "radius = -6.0", 1)
    (tmp_path / "paper_mission.toml").write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "paper_mission.toml")
    msg = str(info.value)
    assert msg.endswith("obstacles[1].radius: must be > 0.0, got -6.0"), msg
    assert "paper_mission.toml" in msg


def _toml_example(doc: str) -> dict:
    text = (Path(__file__).resolve().parents[1] / doc).read_text()
    return tomllib.loads(text.split("```toml\n", 1)[1].split("```", 1)[0])


def test_documented_example_loads() -> None:
    example = _toml_example("docs/scenario-format.md")
    # Its mesh path is relative to models/scenarios/, where the bundled files live.
    s = scenario_from_dict(example, paths.scenarios_dir(), label="example.toml")
    assert s.name == "paper_mission" and len(s.obstacles) == 5
    assert s.controller.build()[0].params.gain_e == 14.9


def test_the_readme_example_loads() -> None:
    s = scenario_from_dict(_toml_example("README.md"), paths.scenarios_dir(), label="readme.toml")
    assert s.seed == 7 and len(s.obstacles) == 1 and s.planner.max_iterations == 2500
