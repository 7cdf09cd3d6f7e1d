"""The bundled MJCF: compiles in plain MuJoCo, steps clean, names and coefficients."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models" / "uuv"


@pytest.mark.parametrize("name", ["uuv.xml", "scene.xml"])
def test_compiles_and_steps_in_plain_mujoco(name: str) -> None:
    # A fresh interpreter that imports only mujoco: the mujoco.plugins entry point loads
    # the hydrodynamics plugin, and nothing else of ours is needed. The hull floats.
    code = (
        "import mujoco, sys\n"
        f"m = mujoco.MjModel.from_xml_path({str(MODELS / name)!r})\n"
        "d = mujoco.MjData(m)\n"
        "mujoco.mj_resetDataKeyframe(m, d, 0)\n"
        "z0 = d.qpos[2]\n"
        "while d.time < 1.0: mujoco.mj_step(m, d)\n"
        "assert not any(w.number for w in d.warning), [w.number for w in d.warning]\n"
        "assert m.nplugin == 1 and abs(d.qpos[2] - z0) < 1e-9, d.qpos[2]\n"
        "assert 'uuv_mujoco.vehicle.simulator' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")


def test_actuators_sensors_and_sites_are_named() -> None:
    m = mujoco.MjModel.from_xml_path(str(MODELS / "uuv.xml"))
    names = [m.actuator(i).name for i in range(m.nu)]
    assert names == ["surge_force", "pitch_torque", "yaw_torque"]
    assert np.allclose(m.actuator_ctrlrange[1], [-200, 200])
    assert np.allclose(m.actuator_ctrlrange[2], [-200, 200])
    sensors = {m.sensor(i).name for i in range(m.nsensor)}
    assert {"position", "orientation", "body_linear_velocity", "body_angular_velocity"} <= sensors
    assert m.body("hull").mass[0] == pytest.approx(185.0)


def test_mjcf_coefficients_equal_the_papers() -> None:
    m = mujoco.MjModel.from_xml_path(str(MODELS / "uuv.xml"))

    def num(name: str) -> list[float]:
        return list(m.numeric(name).data)

    m11, m22, m33, _, m55, m66 = num("hydro_mass_total")
    assert (m11, m22, m33, m55, m66) == (215, 255, 255, 80, 80)
    Xu, Yv, Zw, _, Mq, Nr = num("hydro_damping_linear")
    assert (Xu, Yv, Zw, Mq, Nr) == (70, 100, 100, 50, 50)
    Xuu, Yvv, Zww, _, Mqq, Nrr = num("hydro_damping_quadratic")
    assert (Xuu, Yvv, Zww, Mqq, Nrr) == (100, 200, 200, 100, 100)
    assert num("hydro_density") == [1025] and num("hydro_volume") == [185 / 1025]
    assert num("hydro_z_gravity") == num("hydro_z_buoyancy") == [0.01]
    # The body carries rigid plus rotational added inertia: m55 = m66 = 80 (the plugin checks).
    inertia = m.body("hull").inertia
    assert inertia[1] == pytest.approx(m55) and inertia[2] == pytest.approx(m66)


def test_simulator_reads_coefficients_from_the_model() -> None:
    from uuv_mujoco.vehicle.hydrodynamics import paper_params
    from uuv_mujoco.vehicle.model import VehicleConfig, build_vehicle

    _, params = build_vehicle(VehicleConfig())
    assert params == paper_params()
    over = VehicleConfig(overrides=(("hydro_damping_linear", (1, 2, 3, 4, 5, 6)),))
    _, p2 = build_vehicle(over)
    assert p2.damping_linear == (1, 2, 3, 4, 5, 6)


def test_five_dof_set_up_is_built_from_the_same_source() -> None:
    from uuv_mujoco.vehicle.model import JOINTS_5DOF, VehicleConfig, build_vehicle

    m5, _ = build_vehicle(VehicleConfig(dof=5))
    assert [m5.joint(i).name for i in range(m5.njnt)] == list(JOINTS_5DOF)
    m6, _ = build_vehicle(VehicleConfig(dof=6))
    assert m6.njnt == 1 and m6.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for m in (m5, m6):
        assert m.body("hull").mass[0] == pytest.approx(185.0)
