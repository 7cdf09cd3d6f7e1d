"""The paper's UUV is one parameter set of uuv.fossen (issue 21, item 1).

models/uuv/uuv_fossen.xml is uuv.xml with the plugin swapped for the general Fossen-form
uuv.fossen and its numerics derived by vehicle/paper_fossen.py. On random states (position,
any attitude, velocities, a current, all three actuators) its accelerations and generalized
forces equal uuv.hydrodynamics' within 1e-9 (relative), and a 60 s open loop under the same
inputs stays within 1e-6 m and 1e-6 rad. Two set-ups: the 6-DOF paper runs'
(model.build_vehicle: g = 9.8, the surge added mass in the armature) and the plain MJCF files
(MuJoCo's g = 9.81, no armature: the surge added mass rides on the actuator's gear).
A coefficient off by 5 % fails both checks.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from uuv_mujoco import frames
from uuv_mujoco.paths import models_dir, uuv_xml
from uuv_mujoco.vehicle import paper_fossen, plugin
from uuv_mujoco.vehicle.fossen import FossenVehicle
from uuv_mujoco.vehicle.model import VehicleConfig, build_vehicle, load_spec, read_params_from_spec

FOSSEN_XML = models_dir() / "uuv" / "uuv_fossen.xml"
FORCE_TOL = 1e-9  # relative to max(1, the largest entry)
POS_TOL, ATT_TOL = 1e-6, 1e-6  # m, rad over the 60 s open loop
SETUPS = ("paper-run", "plain-mjcf")


def paper_params():
    plugin.load()
    return read_params_from_spec(mujoco.MjSpec.from_file(str(uuv_xml())), VehicleConfig(dof=6))


def models(setup: str, mutate: tuple[str, int, float] | None = None):
    """(uuv.hydrodynamics model, uuv.fossen model); ``mutate`` scales one fossen numeric."""
    plugin.load()
    if setup == "paper-run":
        hydro, params = build_vehicle(VehicleConfig(dof=6), load_spec(scene=False))
        spec = mujoco.MjSpec.from_file(str(FOSSEN_XML))
        spec.option.gravity = list(hydro.opt.gravity)
        fossen = spec.compile()
        fossen.dof_armature[:] = hydro.dof_armature  # translational X_udot, as build_vehicle
        fossen.actuator_gear[0, 0] = paper_fossen.surge_gear(params, float(hydro.dof_armature[0]))
        mujoco.mj_setConst(fossen, mujoco.MjData(fossen))
    else:
        hydro = mujoco.MjModel.from_xml_path(str(uuv_xml()))
        fossen = mujoco.MjModel.from_xml_path(str(FOSSEN_XML))
    if mutate is not None:  # before any MjData: the plugin reads its numerics at init
        name, index, factor = mutate
        fossen.numeric_data[fossen.numeric_adr[fossen.numeric(name).id] + index] *= factor
    return hydro, fossen


def put(model, data, qpos, qvel, current, ctrl) -> None:
    mujoco.mj_resetData(model, data)
    data.qpos[:], data.qvel[:], data.ctrl[:] = qpos, qvel, ctrl
    adr = model.plugin_stateadr[0]
    data.plugin_state[adr : adr + 3] = current  # both plugins: the NED current first
    mujoco.mj_forward(model, data)


def force_errors(hydro, fossen, n: int = 300, seed: int = 5) -> tuple[float, float]:
    """Worst relative difference of qacc and of qfrc_passive + qfrc_actuator on random states."""
    rng = np.random.default_rng(seed)
    dh, df = mujoco.MjData(hydro), mujoco.MjData(fossen)
    acc = force = 0.0
    for _ in range(n):
        quat = rng.normal(size=4)
        qpos = np.concatenate([rng.uniform(-50, 50, 3), quat / np.linalg.norm(quat)])
        qvel = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(-1.5, 1.5, 3)])
        current = rng.uniform(-1, 1, 3)
        ctrl = rng.uniform(-1, 1, 3) * [800, 200, 200]
        for m, d in ((hydro, dh), (fossen, df)):
            put(m, d, qpos, qvel, current, ctrl)
        acc = max(acc, np.abs(dh.qacc - df.qacc).max() / max(1.0, np.abs(dh.qacc).max()))
        a, b = dh.qfrc_passive + dh.qfrc_actuator, df.qfrc_passive + df.qfrc_actuator
        force = max(force, np.abs(a - b).max() / max(1.0, np.abs(a).max()))
    return float(acc), float(force)


def trajectory_errors(hydro, fossen, current, seed: int = 7) -> tuple[float, float]:
    """60 s open loop (RK4, 0.01 s), inputs held 5 s: worst position [m], attitude [rad]."""
    rng = np.random.default_rng(seed)
    dh, df = mujoco.MjData(hydro), mujoco.MjData(fossen)
    for m, d in ((hydro, dh), (fossen, df)):
        put(m, d, [0, 0, -5, 1, 0, 0, 0], np.zeros(6), current, np.zeros(3))
    pos = att = 0.0
    steps = round(5.0 / hydro.opt.timestep)
    for _ in range(12):
        ctrl = rng.uniform([0, -200, -200], [800, 200, 200])
        for m, d in ((hydro, dh), (fossen, df)):
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d, steps)
        err = np.zeros(3)
        mujoco.mju_subQuat(err, dh.qpos[3:7], df.qpos[3:7])
        pos = max(pos, float(np.abs(dh.qpos[:3] - df.qpos[:3]).max()))
        att = max(att, float(np.linalg.norm(err)))
    assert abs(dh.time - 60.0) < 1e-9
    assert np.linalg.norm(dh.qpos[:3] - [0, 0, -5]) > 5.0  # it went somewhere
    return pos, att


def check(setup: str, mutate: tuple[str, int, float] | None = None) -> None:
    hydro, fossen = models(setup, mutate)
    acc, force = force_errors(hydro, fossen)
    assert acc <= FORCE_TOL and force <= FORCE_TOL, (acc, force)
    for current in ([0.0, 0.0, 0.0], [0.3, -0.2, 0.05]):
        pos, att = trajectory_errors(hydro, fossen, current)
        assert pos <= POS_TOL and att <= ATT_TOL, (current, pos, att)


def test_the_mjcf_holds_the_derived_parameter_set() -> None:
    params = paper_params()
    model = mujoco.MjModel.from_xml_path(str(FOSSEN_XML))
    paper = mujoco.MjModel.from_xml_path(str(uuv_xml()))
    for name, want in paper_fossen.fossen_numerics(params).items():
        got = model.numeric(paper_fossen.PREFIX + name).data
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=0, err_msg=name)
    assert model.actuator("surge_force").gear[0] == paper_fossen.surge_gear(params, 0.0)
    # Same hull, inertia, actuators (but the surge gear), sensors and sites as uuv.xml.
    hull, ref = model.body("hull"), paper.body("hull")
    assert hull.mass == ref.mass and np.array_equal(hull.inertia, ref.inertia)
    assert np.array_equal(hull.ipos, ref.ipos)
    assert model.nu == paper.nu and model.nsensor == paper.nsensor and model.nsite == paper.nsite
    for k in range(1, 3):
        assert np.array_equal(model.actuator_gear[k], paper.actuator_gear[k])
        assert np.array_equal(model.actuator_ctrlrange[k], paper.actuator_ctrlrange[k])


@pytest.mark.parametrize("setup", SETUPS)
def test_uuv_fossen_reproduces_uuv_hydrodynamics(setup: str) -> None:
    check(setup)


MUTATIONS = [
    ("fossen_added_mass", 7, 1.05),  # Y_vdot
    ("fossen_added_mass", 0, 1.05),  # X_udot
    ("fossen_damping_linear", 5, 1.05),  # N_r
    ("fossen_damping_quadratic", 0, 1.05),  # X_uu
    ("fossen_r_cb", 2, 1.05),  # the restoring moment
    ("fossen_volume", 0, 1.05),  # buoyancy
]


@pytest.mark.parametrize("mutate", MUTATIONS, ids=lambda m: f"{m[0]}[{m[1]}]")
def test_a_coefficient_off_by_5_percent_fails(mutate) -> None:
    hydro, fossen = models("paper-run", mutate)
    acc, force = force_errors(hydro, fossen, n=50)
    assert max(acc, force) > 1e3 * FORCE_TOL, (acc, force)
    pos, att = trajectory_errors(hydro, fossen, [0.3, -0.2, 0.05])
    assert max(pos, att) > 1e3 * POS_TOL, (pos, att)
    with pytest.raises(AssertionError):
        check("paper-run", mutate)


def test_without_the_surge_gear_the_plain_mjcf_surges_on_the_rigid_mass() -> None:
    # The one difference by design: uuv.fossen's added-mass solve sees no actuator force.
    hydro, fossen = models("plain-mjcf")
    fossen.actuator_gear[0, 0] = 1.0
    dh, df = mujoco.MjData(hydro), mujoco.MjData(fossen)
    for m, d in ((hydro, dh), (fossen, df)):
        put(m, d, [0, 0, -5, 1, 0, 0, 0], np.zeros(6), np.zeros(3), [430.0, 0.0, 0.0])
    assert dh.qacc[0] == pytest.approx(430.0 / 215.0, rel=1e-12)
    assert df.qacc[0] == pytest.approx(430.0 / 185.0, rel=1e-12)


T6 = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # FRD <-> FLU


def test_uuv_fossen_equals_its_numpy_oracle_for_the_paper_set() -> None:
    # Issue 21: the plugin against fossen.py "for both parameter sets" (the REMUS's is in
    # test_vehicle_remus100.py): M dnu/dt from MuJoCo's qacc against fossen.py's right-hand
    # side, on random states with a current (no actuator force: fossen.py has none of these).
    params = paper_params()
    model = mujoco.MjModel.from_xml_path(str(FOSSEN_XML))
    data = mujoco.MjData(model)
    g = float(np.linalg.norm(model.opt.gravity))  # MuJoCo's 9.81: uuv_fossen.xml sets none
    rng = np.random.default_rng(13)
    worst = 0.0
    for _ in range(200):
        current = rng.uniform(-1, 1, 3)
        vehicle = FossenVehicle(paper_fossen.fossen_params(params, g), current=tuple(current))
        total = vehicle.m_rb + vehicle.m_a
        eta = np.concatenate([rng.uniform(-50, 50, 3), rng.uniform([-3, -1.4, -3], [3, 1.4, 3])])
        nu = np.concatenate([rng.uniform(-3, 3, 3), rng.uniform(-1.5, 1.5, 3)])
        quat = frames.quat_mj_from_euler(*eta[3:6])
        R = frames.matrix_from_quat(quat)  # world <- body FLU
        qpos = np.concatenate([frames.ned_to_mj(eta[:3]), quat])
        qvel = np.concatenate([R @ frames.ned_to_mj(nu[:3]), frames.ned_to_mj(nu[3:6])])
        put(model, data, qpos, qvel, current, np.zeros(3))
        v, om = R.T @ data.qvel[:3], data.qvel[3:6]
        nu_dot = T6 * np.concatenate([R.T @ data.qacc[:3] - np.cross(om, v), data.qacc[3:6]])
        rhs = vehicle.forces(eta, nu, np.zeros(1))
        worst = max(worst, np.abs(total @ nu_dot - rhs).max() / (1.0 + np.abs(rhs).max()))
    assert worst < 1e-12, worst
