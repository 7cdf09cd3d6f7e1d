"""Physics of the MuJoCo vehicle: signs, invariants, added mass, the Fossen terms."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uuv_mujoco import frames
from uuv_mujoco.vehicle.hydrodynamics import (
    added_mass_coriolis,
    damping,
    hydrodynamic_force,
    paper_params,
)
from uuv_mujoco.vehicle.model import VehicleConfig
from uuv_mujoco.vehicle.simulator import SimulationDivergedError, Simulator

finite = st.floats(-3, 3, allow_nan=False)


@pytest.fixture(scope="module")
def sim5():
    with Simulator(VehicleConfig(dof=5)) as s:
        yield s


def run(sim: Simulator, tau, seconds: float, **reset):
    sim.reset(**({"position_ned": (0, 0, 5)} | reset))
    for _ in range(round(seconds / sim.control_dt)):
        sim.step(*tau)
    return sim.state()


@pytest.mark.parametrize("dof", [5, 6])
def test_signs(dof: int) -> None:
    with Simulator(VehicleConfig(dof=dof, restoring="literal")) as sim:
        assert run(sim, (0, 0, 50), 2.0).psi > 0.05  # +tau6 turns to starboard
        assert run(sim, (0, 50, 0), 2.0).theta > 0.05  # +tau5 noses up
        s = run(sim, (200, 0, 0), 5.0)
        assert s.x > 1.0 and abs(s.y) < 1e-6 and abs(s.z - 5) < 1e-6  # +tau1 goes north
        # Pitched up and moving forward, the vehicle rises (z, the depth, decreases).
        s = run(sim, (200, 0, 0), 2.0, theta=0.3, body_velocity=(1, 0, 0, 0, 0, 0))
        assert s.z < 5.0 - 0.3


@pytest.mark.parametrize("dof", [5, 6])
def test_kinetic_energy_never_increases_without_input(dof: int) -> None:
    rng = np.random.default_rng(1)
    params = paper_params()
    with Simulator(VehicleConfig(dof=dof, restoring="literal")) as sim:
        for _ in range(3):
            nu = rng.uniform(-1, 1, 6)
            if dof == 5:
                nu[3] = 0.0
            sim.reset((0, 0, 5), theta=0.2, psi=0.3, body_velocity=nu)
            energies = []
            for _ in range(500):
                energies.append(_kinetic_energy(sim, params))
                sim.step(0, 0, 0)
            assert np.all(np.diff(energies) <= 1e-9 * energies[0])
            assert energies[-1] < energies[0]


def _kinetic_energy(sim: Simulator, params) -> float:
    """1/2 qdot' M qdot (rigid + armature + rotational added) + 1/2 nu' A' nu (the rest)."""
    m, d = sim.model, sim.data
    mqv = np.zeros(m.nv)
    mujoco.mj_mulM(m, d, mqv, d.qvel)
    s = sim.state()
    iso = min(params.added_mass[:3])
    aniso = np.array(params.added_mass[:3]) - iso
    return 0.5 * float(d.qvel @ mqv) + 0.5 * float(aniso @ np.array([s.u, s.v, s.w]) ** 2)


def test_neutrally_buoyant_vehicle_at_rest_stays_put(sim5: Simulator) -> None:
    s = run(sim5, (0, 0, 0), 60.0)
    drift = math.dist((s.x, s.y, s.z), (0, 0, 5))
    assert drift < 1e-3 and abs(s.theta) < 1e-6 and abs(s.psi) < 1e-6


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6))
def test_added_mass_coriolis_is_skew_symmetric(nu: list[float]) -> None:
    v = np.array(nu)
    ca = added_mass_coriolis(v, np.array(paper_params().added_mass))
    assert abs(v @ ca @ v) <= 1e-9 * (1 + v @ v) ** 1.5
    assert np.allclose(ca, -ca.T)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6))
def test_damping_dissipates(nu: list[float]) -> None:
    p = paper_params()
    v = np.array(nu)
    assert v @ damping(v, np.array(p.damping_linear), np.array(p.damping_quadratic)) >= 0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(finite, min_size=6, max_size=6),
    st.floats(-0.6, 0.6),
    st.floats(-0.6, 0.6),
    st.floats(-3, 3),
    st.lists(st.floats(-200, 200), min_size=3, max_size=3),
)
def test_six_dof_accelerations_equal_fossens_equations(nu, phi, theta, psi, tau) -> None:
    """MuJoCo's qacc for the free body against M nudot = tau - C_RB nu - (Fossen terms)."""
    p = paper_params().with_stable_restoring(0.01)
    v = np.array(nu)
    with Simulator(VehicleConfig(dof=6)) as sim:
        sim.reset((0, 0, 5), theta=theta, psi=psi, phi=phi, body_velocity=v)
        sim.data.ctrl[:] = tau
        sim.forward()
        R = frames.rotation_ned_from_quat_mj(sim.data.qpos[3:7])
        a_ned = frames.mj_to_ned(sim.data.qacc[:3])
        w = v[3:]
        nudot1 = R.T @ a_ned - np.cross(w, v[:3])
        nudot2 = frames.mj_to_ned(sim.data.qacc[3:6])
    m = p.mass
    inertia = np.array(p.inertia)
    crb = np.concatenate([m * np.cross(w, v[:3]), np.cross(w, inertia * w)])
    force = np.array([tau[0], 0, 0, 0, tau[1], tau[2]]) - crb + hydrodynamic_force(v, phi, theta, p)
    # The added rotational inertia's gyroscopic term sits in C_A; MuJoCo carries it in the body.
    expected = force / np.array(p.mass_total)
    assert np.allclose(np.concatenate([nudot1, nudot2]), expected, atol=1e-8, rtol=1e-8)


def test_added_mass_sets_the_initial_acceleration() -> None:
    p = paper_params()
    with Simulator(VehicleConfig(dof=5)) as sim:
        sim.reset((0, 0, 5))
        sim.data.ctrl[0] = 300.0
        sim.forward()
        assert sim.data.qacc[0] == pytest.approx(300.0 / p.mass_total[0], rel=1e-6)
        assert sim.data.qacc[0] != pytest.approx(300.0 / p.mass, rel=0.01)
        for axis, m_axis in ((1, p.mass_total[1]), (2, p.mass_total[2])):
            sim.reset((0, 0, 5))
            force = [0.0, 0.0, 0.0]
            force[axis] = 100.0
            sim.set_external_force(force)
            sim.forward()
            assert sim.data.qacc[axis] == pytest.approx(100.0 / m_axis, rel=1e-6)


def test_current_carries_an_unpowered_vehicle_along() -> None:
    with Simulator(VehicleConfig(dof=5), current_ned=(0.3, -0.2, 0.0)) as sim:
        sim.reset((0, 0, 5))
        for _ in range(6000):
            sim.step(0, 0, 0)
        # The 5-DOF qvel is the NED velocity: it matches the water's.
        assert tuple(sim.data.qvel[:3]) == pytest.approx((0.3, -0.2, 0.0), abs=1e-3)


def test_divergence_raises_a_clear_error(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the warning to ./MUJOCO_LOG.TXT
    with (
        Simulator(VehicleConfig(dof=5)) as sim,
        pytest.raises(SimulationDivergedError, match="BADCTRL"),
    ):
        sim.step(float("nan"), 0, 0)
    # Explicit Euler with a huge step on a fast spin blows up: caught at once.
    with Simulator(VehicleConfig(dof=5, integrator="Euler", physics_dt=0.5), 0.5) as sim:
        sim.reset((0, 0, 5), body_velocity=(50, 0, 0, 0, 30, 30))
        with pytest.raises(SimulationDivergedError, match="diverged at t ="):
            for _ in range(1000):
                sim.step(0, 0, 0)


def test_simulators_share_the_callback_without_crosstalk() -> None:
    def trajectory(sims):
        out = {id(s): [] for s in sims}
        for s in sims:
            s.reset((0, 0, 5))
        for _ in range(300):
            for s in sims:
                s.step(150, 5, 10)
                out[id(s)].append(s.state()[1:])
        return [np.array(out[id(s)]) for s in sims]

    with Simulator() as a, Simulator() as b:
        both = trajectory([a, b])
        # A plain model compiled and stepped meanwhile gets no forces and compiles fine.
        plain = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        mujoco.mj_step(plain, mujoco.MjData(plain))
    with Simulator() as c:
        alone = trajectory([c])[0]
    assert np.array_equal(both[0], alone) and np.array_equal(both[1], alone)


def test_control_period_must_be_a_multiple_of_the_timestep() -> None:
    with pytest.raises(ValueError, match="whole multiple"):
        Simulator(VehicleConfig(physics_dt=0.003), control_dt=0.01)
