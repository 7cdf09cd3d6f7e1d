"""The REMUS 100 flying missions on fins: ``[vehicle] model``, ``actuation``, the simulator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from control import LOSGuidance
from control.los_laws import ILOSLaw
from uuv_mujoco import load_scenario, run_mission
from uuv_mujoco.cli import main
from uuv_mujoco.paths import scenarios_dir
from uuv_mujoco.scenario import scenario_from_dict
from uuv_mujoco.vehicle.remus_simulator import RemusSimulator, hull_radius

BASE = {
    "workspace": {"x": [0.0, 100.0], "y": [-30.0, 30.0], "depth": [0.0, 20.0]},
    "route": {"waypoints": [[0.0, 0.0, 5.0], [60.0, 0.0, 5.0]]},
}


def _scenario(**vehicle):
    return scenario_from_dict({**BASE, "vehicle": vehicle})


def test_the_defaults_keep_the_uuv_and_give_the_remus_its_fins() -> None:
    uuv = scenario_from_dict(BASE)
    assert (uuv.vehicle.model, uuv.vehicle.actuation, uuv.vehicle.dof) == ("uuv", "torques", 5)
    assert uuv.planner.vehicle_radius == 1.1
    remus = _scenario(model="remus100")
    assert (remus.vehicle.model, remus.vehicle.actuation, remus.vehicle.dof) == (
        "remus100",
        "fins",
        6,
    )
    # The planner's radius: the hull's bounding radius, or the file's when it gives one.
    assert remus.planner.vehicle_radius == hull_radius() == pytest.approx(0.801, abs=1e-3)
    given = scenario_from_dict(
        {**BASE, "vehicle": {"model": "remus100"}, "planner": {"vehicle_radius": 2.0}}
    )
    assert given.planner.vehicle_radius == 2.0


@pytest.mark.parametrize(
    ("vehicle", "needles"),
    [
        ({"model": "alvin"}, ("vehicle.model", "remus100")),
        ({"actuation": "fins"}, ("vehicle.actuation", "no", "fins")),
        ({"model": "uuv", "actuation": "fins"}, ("vehicle.actuation", "fins")),
        ({"model": "remus100", "actuation": "torques"}, ("vehicle.actuation", "fins")),
        ({"model": "remus100", "dof": 5}, ("vehicle.dof", "6")),
        ({"model": "remus100", "restoring": "stable"}, ("vehicle.restoring",)),
        ({"model": "remus100", "actuation": "rudder"}, ("vehicle.actuation",)),
    ],
)
def test_bad_vehicle_input_is_one_line_and_exit_2(tmp_path: Path, capsys, vehicle, needles):
    lines = ["[vehicle]"] + [f"{k} = {v!r}".replace("'", '"') for k, v in vehicle.items()]
    text = "\n".join(
        [
            *lines,
            "[workspace]",
            "x = [0.0, 100.0]",
            "y = [-30.0, 30.0]",
            "depth = [0.0, 20.0]",
            "[route]",
            "waypoints = [[0.0, 0.0, 5.0], [60.0, 0.0, 5.0]]",
        ]
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code = main(["plan", str(path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, (code, err)
    assert all(n in err[0] for n in needles), err[0]


def test_the_remus_simulator_steps_moments_through_the_fins() -> None:
    sim = RemusSimulator(control_dt=0.05)
    sim.reset((0.0, 0.0, 5.0), body_velocity=(1.5, 0, 0, 0, 0, 0))
    assert sim.actuators()[2] > 0  # the shaft starts at the rpm that holds 1.5 m/s
    for _ in range(200):  # 10 s: a yaw moment to starboard, level, holding the speed
        sim.step(sim.surge_plant()["xuu"] * 1.5**2, 0.0, 0.5)
    s = sim.state()
    assert s.t == pytest.approx(10.0)
    assert s.r > 0.02 and s.psi > 0.2  # turned to starboard (FRD: +r)
    assert s.u == pytest.approx(1.5, abs=0.1)
    rudder, _, rpm = sim.actuators()
    assert rudder > 0 and abs(rudder) <= math.radians(15) and 0 < rpm < 1525
    # A demand far past the fins: the rudder stops at its limit, the flag says so.
    sim.step(0.0, 0.0, 1e3)
    assert sim.last_allocation.saturated[2] == 1
    assert sim.last_allocation.fins[0] == pytest.approx(math.radians(15))


def test_the_current_reaches_the_plugin_and_survives_a_reset() -> None:
    import mujoco

    sim = RemusSimulator(current_ned=(0.4, -0.2, 0.0))
    adr = sim.model.plugin_stateadr[sim.model.body_plugin[sim.hull_id]]
    assert list(sim.data.plugin_state[adr : adr + 3]) == [0.4, -0.2, 0.0]
    sim.reset((0.0, 0.0, 5.0), psi=math.atan2(-0.2, 0.4), body_velocity=(math.hypot(0.4, 0.2),
              0, 0, 0, 0, 0))  # fmt: skip
    assert list(sim.data.plugin_state[adr : adr + 3]) == [0.4, -0.2, 0.0]
    sim.data.act[:] = 0.0  # shaft stopped: drifting with the water, no force at all
    mujoco.mj_forward(sim.model, sim.data)
    assert np.abs(sim.data.qacc).max() < 1e-12
    # The allocation plans for the speed through the water: none here, so the guard's.
    assert sim.allocate(0.0, 0.0, 0.1).fins == sim.allocator.allocate(0.0, 0.0, 0.1, 0.0).fins
    sim.set_current((0.0, 0.0, 0.0))
    assert list(sim.data.plugin_state[adr : adr + 3]) == [0.0, 0.0, 0.0]


def test_the_fast_state_is_the_frames_state() -> None:
    sim = RemusSimulator()
    rng = np.random.default_rng(3)
    for _ in range(50):
        sim.reset(rng.uniform(-5, 5, 3), theta=rng.uniform(-1.4, 1.4), psi=rng.uniform(-3, 3),
                  phi=rng.uniform(-3, 3), body_velocity=rng.normal(0, 1, 6))  # fmt: skip
        sim.step(*rng.normal(0, 2, 3))
        a, b = np.array(sim.state()), np.array(sim.state_reference())
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        assert sim.surge_speed() == pytest.approx(a[7], abs=1e-12)


def test_ilos_stops_integrating_against_a_saturated_moment() -> None:
    law = ILOSLaw(10.0, 10.0, 0.5, 0.5, math.radians(30), math.radians(20), "project")
    law.step(5.0, -5.0, 0.1, True)
    h, v = law.h, law.v
    assert h > 0 and v < 0
    law.hold_h, law.hold_v = 1, -1  # h may not grow, v may not shrink
    law.step(5.0, -5.0, 0.1, True)
    assert (law.h, law.v) == (h, v)
    law.step(-5.0, 5.0, 0.1, True)  # the other way they may move
    assert law.h < h and law.v > v
    g = LOSGuidance([[50.0, 0.0, 0.0]], mode="lookahead", law="ilos", start=(0.0, 0.0, 0.0))
    g.hold(-1, 1)  # a negative yaw moment and a positive pitch moment are out of reach
    assert (g._law.hold_h, g._law.hold_v) == (1, 1)


def _fly(name: str, controller: str) -> dict:
    scenario = load_scenario(scenarios_dir() / name).with_overrides(controller=controller)
    return run_mission(scenario).metrics


@pytest.mark.parametrize("controller", ["flc", "pd"])
def test_the_remus_flies_the_dense_field_on_fins(controller: str) -> None:
    m = _fly("remus100_dense_field.toml", controller)
    assert m["success"] and m["contacts"] == 0, m["failure"]
    assert m["clearance_radius"] == pytest.approx(hull_radius())
    assert m["cross_track_rms"] < 0.5
    # The steps whose moments the fins could not give: few for the FLC, most for the PD.
    sat = m["fin_saturation_fraction_yaw"]
    assert (sat < 0.3) if controller == "flc" else (sat > 0.5)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["flc", "pd"])
def test_the_remus_flies_the_scaled_paper_mission_on_fins(controller: str) -> None:
    m = _fly("remus100_paper.toml", controller)
    assert m["success"] and m["contacts"] == 0, m["failure"]
    assert m["min_clearance"] > 0 and np.isfinite(m["cross_track_rms"])


def test_the_step_response_on_fins_reports_the_fin_limit(tmp_path: Path) -> None:
    from uuv_mujoco.studies import remus_step, step_response

    pitch, yaw = step_response.controllers()["flc"]
    rows, limit = remus_step.simulate(pitch, yaw, duration=12.0)
    m = remus_step.metrics_of(rows, limit)
    assert limit == pytest.approx(math.radians(15))
    for angle in ("psi", "theta"):
        assert m[angle]["peak_fin_deg"] == pytest.approx(15.0, abs=1e-6)  # it saturates
        assert 0.0 < m[angle]["time_at_fin_limit_s"] < 12.0
        assert m[angle]["rise_time"] < 6.0 and m[angle]["overshoot"] < 0.05
    assert np.abs(rows[:, 13:15]).max() <= limit + 1e-12
    assert rows[-1, 5] == pytest.approx(remus_step.SURGE_SPEED, abs=0.15)
    code = main(["step-response", "--vehicle", "remus100", "--no-missions", "--out",
                 str(tmp_path / "s"), "--quiet"])  # fmt: skip
    assert code == 0 and "time at the fin limit" in (tmp_path / "s" / "table.md").read_text()


def test_the_exported_scene_is_the_remus(tmp_path: Path) -> None:
    import mujoco

    from uuv_mujoco.scenario.scene import export_scene
    from uuv_mujoco.vehicle import plugin

    sc = load_scenario(scenarios_dir() / "remus100_dense_field.toml")
    xml = export_scene(sc, tmp_path / "scene")
    text = xml.read_text()
    assert 'model="remus100 scene"' in text and "surge_force" not in text
    plugin.load()
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.body("hull").id > 0 and model.ngeom > 60  # the hull and the field
