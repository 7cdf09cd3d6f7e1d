"""uuv.fossen's shortcuts on a lone rigid hull equal its general path (to 1e-12).

The added-mass solve needs the hull's body-axes mass matrix M_b and MuJoCo's bias. On a
hull without joints below it M_b is constant, so the plugin factors M_b + A' once (after
init or a reset); on a hull without child bodies and gravcomp the bias is in closed form
instead of mj_rne. Both are checked against the general path on random states.
"""

from __future__ import annotations

import mujoco
import numpy as np

from uuv_mujoco.vehicle import plugin
from uuv_mujoco.vehicle import remus100 as mj_remus


def _model(gravcomp: float = 0.0) -> mujoco.MjModel:
    plugin.load()
    spec = mujoco.MjSpec.from_file(str(mj_remus.remus100_xml(scene=False)))
    spec.body("hull").gravcomp = gravcomp
    return spec.compile()


def _states(n: int):
    rng = np.random.default_rng(23)
    for _ in range(n):
        eta = np.concatenate([rng.uniform(-20, 20, 3), rng.uniform([-3, -1.3, -3], [3, 1.3, 3])])
        nu = np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.6, 3)])
        acts = np.array([*rng.uniform(-0.26, 0.26, 2), rng.uniform(-1525, 1525)])
        yield eta, nu, acts, rng.uniform(-1, 1, 3)


def _qacc(model, data, eta, nu, acts, current) -> np.ndarray:
    mj_remus.put_state(model, data, eta, nu, acts)
    data.plugin_state[:3] = current
    mujoco.mj_forward(model, data)
    return data.qacc.copy()


def test_the_closed_form_bias_equals_mj_rne() -> None:
    # gravcomp 1e-300 changes gravity by nothing but sends the plugin to mj_rne.
    fast, general = _model(), _model(gravcomp=1e-300)
    d_fast, d_general = mujoco.MjData(fast), mujoco.MjData(general)
    worst = 0.0
    for s in _states(200):
        a, b = _qacc(fast, d_fast, *s), _qacc(general, d_general, *s)
        worst = max(worst, np.abs(a - b).max() / (1.0 + np.abs(b).max()))
    assert worst < 1e-12, worst


def test_the_mass_matrix_factored_once_equals_the_one_of_each_state() -> None:
    model = _model()
    reused = mujoco.MjData(model)  # M_b from the first state's attitude, kept
    worst = 0.0
    for s in _states(200):
        fresh = mujoco.MjData(model)  # M_b from this state's attitude
        a, b = _qacc(model, reused, *s), _qacc(model, fresh, *s)
        worst = max(worst, np.abs(a - b).max() / (1.0 + np.abs(b).max()))
    assert worst < 1e-12, worst


def test_a_reset_takes_a_changed_mass_into_account() -> None:
    model = _model()
    data = mujoco.MjData(model)
    state = next(_states(1))
    before = _qacc(model, data, *state)
    model.body_mass[model.body("hull").id] *= 1.5  # heavier: it sinks, and its M_b changes
    mujoco.mj_resetData(model, data)
    after = _qacc(model, data, *state)
    fresh = _qacc(model, mujoco.MjData(model), *state)
    assert np.abs(after - before).max() > 1e-3
    np.testing.assert_allclose(after, fresh, rtol=0, atol=1e-12 * (1 + np.abs(fresh).max()))
