"""Buoyancy from the scene's own gravity (issue 21): both vehicles are neutral in any scene.

uuv.hydrodynamics takes B = rho |g| V from hydro_density and hydro_volume and W = m |g| from
the hull's mass; uuv.fossen takes B = rho V |g| likewise. Neither MJCF sets a gravity, so a
user's scene keeps its own (MuJoCo's default 9.81) and attaching one warns of no gravity
conflict.
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np
import pytest

from uuv_mujoco.paths import models_dir, uuv_xml
from uuv_mujoco.vehicle import plugin
from uuv_mujoco.vehicle.model import VehicleConfig, build_vehicle

REMUS_XML = models_dir() / "remus100" / "remus100.xml"
VEHICLES = {"uuv": (uuv_xml(), "hull"), "remus100": (REMUS_XML, "hull")}


def _attached(vehicle: str, gravity: float | None) -> tuple[mujoco.MjModel, list[str]]:
    """The vehicle attached (MjSpec, prefix "auv1-") into a scene of a user's own, 5 m deep;
    gravity None keeps MuJoCo's default. Returns the model and the attach warnings."""
    plugin.load()
    xml, body = VEHICLES[vehicle]
    option = "" if gravity is None else f' gravity="0 0 {-gravity!r}"'
    scene = mujoco.MjSpec.from_string(
        f'<mujoco><option timestep="0.01" integrator="RK4"{option}/>'
        '<worldbody><geom type="plane" size="50 50 0.1" pos="0 0 -20"/></worldbody></mujoco>'
    )
    child = mujoco.MjSpec.from_file(str(xml))
    frame = scene.worldbody.add_frame(pos=[0.0, 0.0, -5.0])
    frame.attach_body(child.body(body), "auv1-", "")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = scene.compile()
    return model, [str(w.message) for w in caught]


@pytest.mark.parametrize("vehicle", sorted(VEHICLES))
@pytest.mark.parametrize("gravity", [None, 9.81, 9.8])
def test_attached_into_a_scene_it_floats_level_at_rest_for_60_s(
    vehicle: str, gravity: float | None, tmp_path, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs warnings to ./MUJOCO_LOG.TXT
    model, _ = _attached(vehicle, gravity)
    assert np.linalg.norm(model.opt.gravity) == (9.81 if gravity is None else gravity)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    z0, q0 = float(data.qpos[2]), data.qpos[3:7].copy()
    while data.time < 60.0:
        mujoco.mj_step(model, data)
    dz = abs(float(data.qpos[2]) - z0)
    assert dz < 1e-3, dz  # it sank 1.03 m at 9.81 when B was 1813 N for g = 9.8
    assert np.max(np.abs(data.qpos[3:7] - q0)) < 1e-9  # level: no attitude change
    assert data.ncon == 0


@pytest.mark.parametrize("vehicle", sorted(VEHICLES))
def test_the_attach_warns_of_no_gravity_conflict(vehicle: str, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    _, messages = _attached(vehicle, None)
    assert not any("gravity" in m for m in messages), messages
    # The check can fail: a child that sets a gravity of its own does conflict.
    plugin.load()
    scene = mujoco.MjSpec.from_string("<mujoco><worldbody/></mujoco>")
    child = mujoco.MjSpec.from_file(str(VEHICLES[vehicle][0]))
    child.option.gravity = [0.0, 0.0, -9.8]
    scene.worldbody.add_frame().attach_body(child.body("hull"), "auv1-", "")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene.compile()
    assert any("gravity: parent has 0 0 -9.81" in str(w.message) for w in caught)


def test_the_mjcf_sets_no_gravity_and_the_paper_runs_keep_9_8() -> None:
    for xml, _ in VEHICLES.values():
        assert "gravity=" not in xml.read_text().split("<option", 1)[1].split("/>", 1)[0]
    for dof in (5, 6):
        model, params = build_vehicle(VehicleConfig(dof=dof))  # type: ignore[arg-type]
        assert np.array_equal(model.opt.gravity, [0.0, 0.0, -9.8])
        # The paper's W = B = 1813 N, the same doubles as when they were numerics.
        assert params.weight == params.buoyancy == 1813.0 and params.gravity == 9.8


def _plugin_lines(err: Exception) -> list[str]:
    """The plugin's own message lines, distinct (MuJoCo prints its "plugin->init failed" and
    then the plugin's warning once per init call)."""
    return sorted({ln for ln in str(err).splitlines() if ln.startswith("uuv.")})


@pytest.mark.parametrize("name", ["hydro_density", "hydro_volume"])
def test_a_negative_density_or_volume_is_one_line_naming_it(name: str) -> None:
    plugin.load()
    spec = mujoco.MjSpec.from_file(str(uuv_xml()))
    spec.numeric(name).data = [-1.0]
    with pytest.raises(ValueError) as err:
        spec.compile()
    (line,) = _plugin_lines(err.value)
    assert line.startswith(f"uuv.hydrodynamics: {name} = -1 must be >= 0"), line


@pytest.mark.parametrize("name", ["fossen_rho", "fossen_volume"])
def test_the_remus_refuses_a_negative_density_or_volume(name: str) -> None:
    plugin.load()
    spec = mujoco.MjSpec.from_file(str(REMUS_XML))
    spec.numeric(name).data = [-1.0]
    with pytest.raises(ValueError) as err:
        spec.compile()
    (line,) = _plugin_lines(err.value)
    assert line.startswith(f"uuv.fossen: {name} = -1 must be"), line
