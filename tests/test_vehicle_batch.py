"""BatchSimulator: N vehicles stepped together on threads, each bit-identical to flying a fresh
copy of it alone with Simulator.step (the oracle), contacts and divergence included."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from uuv_mujoco.scenario import scenario_from_dict
from uuv_mujoco.scenario.scene import compose_spec
from uuv_mujoco.vehicle.batch import BatchSimulator
from uuv_mujoco.vehicle.model import VehicleConfig
from uuv_mujoco.vehicle.simulator import SimulationDivergedError, Simulator

STEPS = 300
SPHERES = {
    "workspace": {"x": [0.0, 50.0], "y": [-20.0, 20.0], "depth": [0.0, 20.0]},
    "route": {"start": [0.0, 0.0, 5.0], "goal": [45.0, 0.0, 5.0]},
    "obstacles": [
        {"type": "box", "position": [20.0, 0.0, 5.0], "size": [1.0, 30.0, 12.0]},  # a wall
        {"type": "sphere", "position": [17.0, 8.0, 5.0], "radius": 1.5},
    ],
}


def _vehicle(i: int, rng: np.random.Generator) -> Callable[[], Simulator]:
    """A recipe for vehicle i (called twice: the batch's copy and the lone oracle)."""
    dof = 5 if i % 2 else 6
    obstacles = i % 4 == 3  # 3, 7, 11, 15: pushed into the wall (7 past the sphere)
    # Vehicles 1 and 3 step twice per control period (substep contacts at distinct times).
    physics_dt, integrator = (0.005, "Euler") if i in (1, 3) else (0.01, "RK4")
    if i == 0:  # at rest, level, still water: exact zeros everywhere in state()
        pose, nu = ((0.0, 0.0, 5.0), 0.0, 0.0, 0.0), np.zeros(6)
    elif obstacles:
        y = 8.0 if i == 7 else rng.uniform(-3.0, 3.0)
        pose = ((17.0, y, 5.0), 0.0, rng.uniform(-0.1, 0.1), 0.0)
        nu = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    else:
        pose = (tuple(rng.uniform([-5, -5, 3], [5, 5, 10])), *rng.uniform(-0.4, 0.4, 2), 0.0)
        nu = rng.uniform(-0.5, 0.5, 6)
    phi = 0.0 if dof == 5 else float(rng.uniform(-0.3, 0.3))
    current = (0.0, 0.0, 0.0) if i == 0 else tuple(rng.uniform(-0.4, 0.4, 3))
    external = (0.0, 0.0, 0.0) if i == 0 else tuple(rng.uniform(-30, 30, 3))

    def make() -> Simulator:
        config = VehicleConfig(dof=dof, physics_dt=physics_dt, integrator=integrator)  # type: ignore[arg-type]
        spec = compose_spec(scenario_from_dict(SPHERES)) if obstacles else None
        sim = Simulator(config, control_dt=0.01, spec=spec)
        position, theta, psi, _ = pose
        sim.reset(position, theta=theta, psi=psi, phi=phi, body_velocity=nu)
        sim.set_current(current)
        sim.set_external_force(external)
        return sim

    return make


def _history(sim: Simulator) -> tuple[np.ndarray, np.ndarray, float]:
    return np.array(sim.data.qpos), np.array(sim.data.qvel), sim.data.time


def test_sixteen_vehicles_fly_as_they_would_alone() -> None:
    rng = np.random.default_rng(2024)
    recipes = [_vehicle(i, rng) for i in range(16)]
    ctrl = rng.uniform((-300, -40, -40), (600, 40, 40), (STEPS, 16, 3))
    ctrl[:, 3::4] *= (0.0, 0.1, 0.1)  # the obstacle vehicles push on forward, hardly turning
    ctrl[:, 3::4, 0] += 800.0
    sims = [make() for make in recipes]
    batch_runs: list[list] = [[] for _ in sims]
    batch_contacts: list[list] = [[] for _ in sims]
    states = []
    with BatchSimulator(sims, nthread=3) as batch:
        assert batch.nthread == 3
        for k in range(STEPS):
            mask = batch.step(ctrl[k])
            assert not mask.any()
            states.append(batch.states())
            assert batch.touched == any(batch.contact_counts)
            for i, sim in enumerate(sims):
                batch_runs[i].append(_history(sim))
                batch_contacts[i].append(list(batch.substep_contacts[i]))
    touched = 0
    for i, make in enumerate(recipes):
        alone = make()
        for k in range(STEPS):
            alone.step(*ctrl[k, i])
            qpos, qvel, t = batch_runs[i][k]
            ref_qpos, ref_qvel, ref_t = _history(alone)
            assert_array_equal(qpos, ref_qpos, err_msg=f"vehicle {i} step {k}")
            assert_array_equal(qvel, ref_qvel, err_msg=f"vehicle {i} step {k}")
            assert t == ref_t
            assert batch_contacts[i][k] == alone.substep_contacts, (i, k)
            # Bit for bit, signed zeros too: the int64 views must agree.
            state = np.array(alone.state(), dtype=float)
            assert_array_equal(states[k][i].view(np.int64), state.view(np.int64), f"{i} {k}")
            touched += len(alone.substep_contacts)
        alone.close()
    assert touched > 100  # contacts did happen, so comparing them meant something
    assert all(any(batch_contacts[i]) for i in (3, 7, 11, 15))


def test_a_diverging_vehicle_is_named_by_index(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to ./MUJOCO_LOG.TXT
    sims = [Simulator(VehicleConfig(dof=5 + i % 2)) for i in range(4)]
    for sim in sims:
        sim.reset((0.0, 0.0, 5.0))
    ctrl = np.tile([100.0, 0.0, 5.0], (4, 1))
    ctrl[2, 0] = np.nan
    with BatchSimulator(sims, nthread=2) as batch:
        batch.set_external_forces([[0, 0, 0], [1e200, 0, 0], [0, 0, 0], [0, 0, 0]])
        mask = batch.step(ctrl, raise_on_divergence=False)
        assert mask.tolist() == [False, True, True, False]
        # The same reasons as flying vehicles 1 and 2 alone gives (the oracle).
        for i, external, tau in ((1, (1e200, 0, 0), ctrl[1]), (2, (0, 0, 0), ctrl[2])):
            with Simulator(VehicleConfig(dof=5 + i % 2)) as alone:
                alone.reset((0.0, 0.0, 5.0))
                alone.set_external_force(external)
                with pytest.raises(SimulationDivergedError) as err:
                    alone.step(*tau)
            assert batch.divergence[i] in str(err.value), (batch.divergence[i], err.value)
        assert "BADCTRL" in batch.divergence[2]
        for i in (1, 2):
            sims[i].reset((0.0, 0.0, 5.0))
            sims[i].set_external_force((0.0, 0.0, 0.0))
        ctrl[2, 0] = 100.0
        assert not batch.step(ctrl).any()  # the others flew on; the reset ones do again
        ctrl[3, 1] = np.nan
        with pytest.raises(SimulationDivergedError, match=r"^vehicle 3 .*BADCTRL"):
            batch.step(ctrl)


def test_currents_and_forces_are_set_per_vehicle() -> None:
    sims = [Simulator() for _ in range(2)]
    with BatchSimulator(sims, nthread=2) as batch:
        batch.set_currents([[0.3, 0.0, 0.0], [0.0, -0.2, 0.1]])
        batch.set_external_forces([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
        wanted = ([0.3, 0, 0, 0, 0, 0], [0, -0.2, 0.1, 5, 0, 0])
        for sim, state in zip(sims, wanted, strict=True):
            adr = sim.model.plugin_stateadr[sim.model.body_plugin[sim.hull_id]]
            assert_array_equal(sim.data.plugin_state[adr : adr + 6], state)
        with pytest.raises(ValueError, match="currents_ned"):
            batch.set_currents([0.1, 0.0, 0.0])
        with pytest.raises(ValueError, match="forces_body"):
            batch.set_external_forces(np.zeros((3, 3)))


def test_bad_input_is_refused_naming_the_argument() -> None:
    sims = [Simulator(), Simulator()]
    with pytest.raises(ValueError, match=r"sims: .*empty"):
        BatchSimulator([])
    with pytest.raises(ValueError, match=r"sims\[1\]: control_dt 0.02 differs"):
        BatchSimulator([sims[0], Simulator(control_dt=0.02)])
    with (
        Simulator(VehicleConfig(backend="python")) as python_sim,
        pytest.raises(ValueError, match=r"sims\[1\]: uses the 'python'"),
    ):
        BatchSimulator([sims[0], python_sim])
    with pytest.raises(ValueError, match=r"sims\[0\]: expected a Simulator"):
        BatchSimulator([mujoco.MjData(sims[0].model)])  # type: ignore[list-item]
    for nthread in (0, -1, 1.5):
        with pytest.raises(ValueError, match="nthread"):
            BatchSimulator(sims, nthread=nthread)  # type: ignore[arg-type]
    with BatchSimulator(sims, nthread=8) as batch:
        assert batch.nthread == 2  # at most one thread per vehicle
        before = [_history(s) for s in sims]
        for bad in (np.zeros((2, 2)), np.zeros(3), np.zeros((3, 3)), [[1.0, 2.0, 3.0]], 1.0):
            with pytest.raises(ValueError, match=r"ctrl: expected shape \(2, 3\)"):
                batch.step(bad)
        with pytest.raises(ValueError, match="ctrl: expected numbers"):
            batch.step([["a", "b", "c"]] * 2)
        for sim, (qpos, qvel, t) in zip(sims, before, strict=True):  # nothing stepped
            assert sim.data.time == t
            assert_array_equal(sim.data.qpos, qpos)
            assert_array_equal(sim.data.qvel, qvel)
    with pytest.raises(RuntimeError, match="closed"):
        batch.step(np.zeros((2, 3)))


def test_five_dof_states_in_c_equal_each_simulators_state() -> None:
    """An all-5-DOF batch takes its states from C (``states5``): bit for bit
    ``Simulator.state`` and the numpy rows (``_states_5dof``), on random poses and speeds."""
    from uuv_mujoco.vehicle.batch import _states_5dof

    rng = np.random.default_rng(7)
    sims = [_vehicle(i, rng)() for i in (1, 5, 9, 13)]  # odd: 5-DOF, no obstacles
    with BatchSimulator(sims, nthread=2) as batch:
        for k in range(200):
            for sim in sims:  # any pose: angles past pi, speeds either way, exact zeros
                sim.data.qpos[:5] = rng.uniform(-4.0, 4.0, 5) * (k % 7 != 0)
                sim.data.qvel[:5] = rng.uniform(-2.0, 2.0, 5) * (k % 5 != 0)
            got = batch.states()
            into = np.full((len(sims), 13), np.nan)
            assert batch.states(into) is into
            assert_array_equal(into.view(np.int64), got.view(np.int64))
            raw = batch.raw_states(np.zeros((len(sims), 14)))
            assert_array_equal(got.view(np.int64), _states_5dof(raw).view(np.int64))
            for i, sim in enumerate(sims):
                want = np.array(sim.state(), dtype=float)
                assert_array_equal(got[i].view(np.int64), want.view(np.int64), f"{i} {k}")
            batch.step(np.zeros((len(sims), 3)))
