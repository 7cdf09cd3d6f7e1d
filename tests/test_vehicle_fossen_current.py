"""An ocean current in uuv.fossen (issue 21), against its oracle fossen.py.

The current is per MjData, NED m/s, in plugin_state[0:3] (as uuv.hydrodynamics has it; the
config key ``current`` sets it at reset). It is constant and irrotational: the forces see
nu_r = nu - [R^T v_c, 0], the added mass M_A d(nu_r)/dt, the rigid body nu.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_vehicle_remus100 import _nu_dot, _spec, remus_variant

from uuv_mujoco import frames
from uuv_mujoco.vehicle import remus100 as mj_remus
from uuv_mujoco.vehicle.fossen import FossenVehicle, remus100


def _set_current(model: mujoco.MjModel, data: mujoco.MjData, ned) -> None:
    instance = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PLUGIN, "fossen")
    adr = int(model.plugin_stateadr[instance])
    data.plugin_state[adr : adr + 3] = ned


@pytest.mark.parametrize("variant", ["remus100", "full added mass, armature"])
def test_with_a_current_mujoco_accelerations_equal_the_oracle(variant: str) -> None:
    model, params = remus_variant(variant)
    data = mujoco.MjData(model)
    vehicle = FossenVehicle(params)
    total = vehicle.m_rb + vehicle.m_a
    rng = np.random.default_rng(17)
    worst = 0.0
    for _ in range(200):
        eta = np.concatenate([rng.uniform(-20, 20, 3), rng.uniform([-3, -1.3, -3], [3, 1.3, 3])])
        nu = np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.6, 3)])
        acts = np.array([*rng.uniform(-0.26, 0.26, 2), rng.uniform(-1525, 1525)])
        current = rng.uniform(-1.5, 1.5, 3)
        vehicle.current = current
        mj_remus.put_state(model, data, eta, nu, acts)
        _set_current(model, data, current)
        mujoco.mj_forward(model, data)
        rhs = vehicle.forces(eta, nu, acts)
        err = np.abs(total @ _nu_dot(data) - rhs).max()
        worst = max(worst, err / (1.0 + np.abs(rhs).max()))
    assert worst <= 1e-12, worst


def test_the_current_changes_the_forces_as_the_relative_velocity_does() -> None:
    # The check can fail: the same state with and without the current differs, and a hull
    # moving with the water (nu = [R^T v_c, 0]) feels only what a hull at rest in still
    # water feels (buoyancy and weight), whatever its attitude.
    model, params = remus_variant("remus100")
    data = mujoco.MjData(model)
    vehicle = FossenVehicle(params, current=(0.7, -0.3, 0.2))
    eta = np.array([1.0, 2.0, 5.0, 0.2, -0.3, 1.1])
    v_c = vehicle.current_body(eta)
    moving = vehicle.forces(eta, np.concatenate([v_c, np.zeros(3)]), np.zeros(3))
    still = FossenVehicle(params).forces(eta, np.zeros(6), np.zeros(3))
    np.testing.assert_allclose(moving, still, rtol=0, atol=1e-12)
    mj_remus.put_state(model, data, eta, np.concatenate([v_c, np.zeros(3)]))
    _set_current(model, data, vehicle.current)
    mujoco.mj_forward(model, data)
    with_current = data.qacc.copy()
    _set_current(model, data, [0.0, 0.0, 0.0])
    mujoco.mj_forward(model, data)
    assert np.abs(with_current - data.qacc).max() > 1e-3


def test_at_rest_in_a_north_current_it_drifts_north_toward_the_current() -> None:
    model = mj_remus.load_remus100(scene=False)
    data = mujoco.MjData(model)
    mj_remus.put_state(model, data, [0, 0, 5, 0, 0, 0], np.zeros(6))
    _set_current(model, data, [0.5, 0.0, 0.0])
    states = []
    while data.time < 60.0 - 1e-9:
        mujoco.mj_step(model, data, 50)  # 0.5 s
        states.append(mj_remus.read_state(model, data)[:12])
    north = np.array([frames.rotation_ned_from_euler(*s[3:6])[0] @ s[6:9] for s in states])
    early = north[:20]  # the first 10 s: speeding up from rest toward the water's 0.5 m/s
    assert early[0] > 0.0 and np.all(np.diff(early) > 0) and np.all(early < 0.5), early
    assert np.all(np.abs(north[30:] - 0.5) < 5e-3), north[30:]  # from 15 s on: with the water
    final = states[-1]
    assert final[0] > 25.0 and abs(final[1]) < 1e-12, final[:3]
    # (The hull also rises, 0.7 m in 60 s: the flow comes from astern, at PVS's angle of
    # attack alpha = atan2(w_r, u_r) = +-pi, where its hull lift is that of a wing at pi, its
    # sign that of the zero w_r.)


def test_a_drift_in_a_crosswise_current_follows_the_oracle() -> None:
    # Heading 2.5 rad in a north current: the water comes from ahead and from port (hull
    # lift and drag near alpha = 0, cross-flow); MuJoCo against fossen.py, RK4 both.
    eta0, current = np.array([0.0, 0.0, 5.0, 0.0, 0.0, 2.5]), (0.5, 0.0, 0.1)
    model = mj_remus.load_remus100(scene=False)
    data = mujoco.MjData(model)
    mj_remus.put_state(model, data, eta0, np.zeros(6))
    _set_current(model, data, current)
    mujoco.mj_step(model, data, 3000)
    final = mj_remus.read_state(model, data)[:12]
    vehicle = FossenVehicle(remus100(), current=current)
    x = np.concatenate([eta0, np.zeros(6 + vehicle.n_actuators)])
    dt, command = 0.01, np.zeros(vehicle.n_actuators)
    for _ in range(3000):
        k1 = vehicle.derivative(x, command)
        k2 = vehicle.derivative(x + dt / 2 * k1, command)
        k3 = vehicle.derivative(x + dt / 2 * k2, command)
        k4 = vehicle.derivative(x + dt * k3, command)
        x = vehicle.clamp_actuators(x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    assert final[0] > 10.0  # it drifted north with the water
    assert np.abs(x[:12] - final).max() < 1e-7, np.abs(x[:12] - final).max()


def test_the_config_current_is_the_state_at_reset_and_bad_text_is_refused() -> None:
    spec = _spec()
    spec.plugins[0].config = {**spec.plugins[0].config, "current": "0.25 -0.5 0.125"}
    model = spec.compile()
    data = mujoco.MjData(model)
    adr = int(model.plugin_stateadr[0])
    assert model.plugin_statenum[0] == 3
    assert list(data.plugin_state[adr : adr + 3]) == [0.25, -0.5, 0.125]
    data.plugin_state[adr : adr + 3] = 0.0
    mujoco.mj_resetData(model, data)
    assert list(data.plugin_state[adr : adr + 3]) == [0.25, -0.5, 0.125]
    for bad in ("0 nan 0", "1 2", "1 2 3 4"):
        spec = _spec()
        spec.plugins[0].config = {**spec.plugins[0].config, "current": bad}
        with pytest.raises(ValueError, match=r"uuv\.fossen: current='.*', expected three finite"):
            spec.compile()
