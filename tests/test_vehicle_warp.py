"""The GPU path on the CPU device: the Warp kernel and MJWarp against the C plugin.

MJWarp computes in float32, so its figures are held to float32 bounds, with u = 2^-24:
- forces: |F_warp - F_C|_inf <= EPS * max(1, |F_C|_inf, T), EPS = 32 u, T the largest term
  the kernel sums (damping, Coriolis and added-mass products, the inputs, the buoyancy; up
  to ~25 times |F| here, since those terms cancel). Each output is a chain of about 25
  roundings (rotation entries, relative velocity, damping, the closed-form added mass, the
  rotation back, the sum), each at most u of a term; the C side is given the same
  float32-rounded state and inputs, so only the arithmetic differs.
- trajectories: after n steps, |q_warp - q_C|_inf <= n * EPS * S per world, S the largest
  |q| (or |qvel|) of its C run: float32 rounds every state entry at every step, and the
  damping keeps the errors from compounding faster than the count of steps.
The float64 overload of the same kernel is held to the plugin's own standard, 1e-12.
UUV_WARP_DEVICE=cuda runs the same checks on a GPU (docs/gpu.md); the default is the CPU.
"""

from __future__ import annotations

import os
import sys

import mujoco
import numpy as np
import pytest

from uuv_mujoco.vehicle.model import VehicleConfig
from uuv_mujoco.vehicle.warp_batch import (
    EXTRA_HINT,
    WarpBatch,
    WarpUnavailableError,
    cuda_available,
    require_warp,
    rotation_ned_from_quat_mj,
)

wp, _ = require_warp(quiet=True)
from uuv_mujoco.vehicle import warp_hydrodynamics as wh  # noqa: E402 (after the extra check)

DEVICE = os.environ.get("UUV_WARP_DEVICE", "cpu")
U32 = 2.0**-24
EPS = 32 * U32
CASES = [(5, "literal"), (5, "stable"), (6, "stable"), (6, "literal")]
N_DRIVEN, HORIZON_STEPS = 8, 1000  # 10 s at the model's dt = 0.01


def _batch(dof: int, restoring: str | None = None, nworld: int = 16) -> WarpBatch:
    config = VehicleConfig(dof=dof, restoring=restoring)  # type: ignore[arg-type]
    return WarpBatch(config, nworld=nworld, device=DEVICE, contacts=False)


def _random_inputs(batch: WarpBatch, rng: np.random.Generator):
    n = batch.nworld
    pos = rng.uniform([-50, -50, 0], [50, 50, 30], (n, 3))
    euler = rng.uniform([-0.6, -1.4, -7], [0.6, 1.4, 7], (n, 3))
    if batch.layout.dof == 5:
        euler[:, 0] = 0.0
    nu = rng.uniform(-1, 1, (n, 6)) * [4, 4, 4, 2, 2, 2]
    qpos, qvel = batch.coordinates(pos, euler[:, 1], euler[:, 2], euler[:, 0], nu)
    ctrl = np.zeros((n, batch.model.nu))
    ctrl[:, batch.actuator_ids] = rng.uniform(-1200, 1200, (n, 3))  # beyond the ctrlrange too
    return qpos, qvel, ctrl, rng.uniform(-2, 2, (n, 3)), rng.uniform(-300, 300, (n, 3))


def _c_forces(model: mujoco.MjModel, qpos, qvel, ctrl, current, external) -> np.ndarray:
    """The C plugin's qfrc_passive (the model has no other passive force) per row."""
    data, adr = mujoco.MjData(model), int(model.plugin_stateadr[0])
    out = np.zeros_like(qvel)
    for k in range(len(qpos)):
        data.qpos[:], data.qvel[:], data.ctrl[:] = qpos[k], qvel[k], ctrl[k]
        data.plugin_state[adr : adr + 6] = (*current[k], *external[k])
        mujoco.mj_forward(model, data)
        out[k] = data.qfrc_passive
    return out


def _f32(*arrays: np.ndarray) -> list[np.ndarray]:
    return [np.asarray(a, dtype=np.float32).astype(np.float64) for a in arrays]


@pytest.mark.parametrize(("dof", "restoring"), CASES)
def test_the_float64_kernel_equals_the_c_plugin(dof: int, restoring: str) -> None:
    batch = _batch(dof, restoring, nworld=400)
    inputs = _random_inputs(batch, np.random.default_rng(dof))
    expected = _c_forces(batch.plugin_model, *inputs)
    qpos, qvel, ctrl, cur, ext = (wp.array(a, dtype=wp.float64, device=DEVICE) for a in inputs)
    out = wp.zeros(expected.shape, dtype=wp.float64, device=DEVICE)
    coef = wp.array(batch.layout.coef, dtype=wp.float64, device=DEVICE)
    wh.launch(batch.layout, coef, qpos, qvel, ctrl, cur, ext, out)
    got = out.numpy()
    scale = np.maximum(1.0, np.abs(expected).max(axis=1, keepdims=True))
    assert np.max(np.abs(got - expected) / scale) <= 1e-12
    assert np.all(np.abs(expected).max(axis=1) > 0)


@pytest.mark.parametrize(("dof", "restoring"), CASES)
def test_mjwarp_passive_forces_equal_the_c_plugin_within_float32(dof: int, restoring: str):
    batch = _batch(dof, restoring, nworld=400)
    qpos, qvel, ctrl, cur, ext = _f32(*_random_inputs(batch, np.random.default_rng(10 + dof)))
    batch._ctrl[:] = ctrl
    batch.set_state(qpos, qvel)
    batch.set_current(cur)
    batch.set_external_force(ext)
    batch.forward()  # MJWarp's passive callback runs inside, as in every step
    got = batch.d.qfrc_passive.numpy().astype(np.float64)
    expected = _c_forces(batch.plugin_model, qpos, qvel, ctrl, cur, ext)
    scale = np.maximum(np.abs(expected).max(axis=1), _term_scale(batch, qpos, qvel, ctrl, cur, ext))
    err = np.abs(got - expected).max(axis=1) / np.maximum(1.0, scale)
    assert err.max() <= EPS, f"{err.max() / U32:.1f} u"


def _term_scale(batch: WarpBatch, qpos, qvel, ctrl, cur, ext) -> np.ndarray:
    """Per world, the largest term the kernel sums: damping, Coriolis and added-mass products
    of the body velocity relative to the water, the inputs, the buoyancy (magnitudes only)."""
    lay, c = batch.layout, batch.layout.coef
    qa, va = lay.qadr, lay.vadr
    if lay.dof == 5:
        psi, th = qpos[:, qa + 3], qpos[:, qa + 4]
        ct, st, cp, sp = np.cos(th), np.sin(th), np.cos(psi), np.sin(psi)
        xr, yr, zr = (qvel[:, va + k] - cur[:, k] for k in range(3))
        lin = np.column_stack([cp * ct * xr + sp * ct * yr - st * zr, cp * yr - sp * xr,
                               cp * st * xr + sp * st * yr + ct * zr])  # fmt: skip
        ang = np.column_stack([st * qvel[:, va + 3], qvel[:, va + 4], ct * qvel[:, va + 3]])
    else:
        R = rotation_ned_from_quat_mj(qpos[:, qa + 3 : qa + 7])
        lin = np.einsum("nji,nj->ni", R, qvel[:, va : va + 3] * [1, -1, -1] - cur)
        ang = qvel[:, va + 3 : va + 6]
    nu = np.abs(np.column_stack([lin, ang]))
    top = nu.max(axis=1)
    tau1 = np.minimum(np.abs(ctrl[:, lay.ctrladr]), np.abs(c[wh.CTRL_LO : wh.CTRL_HI + 1]).max())
    tau1 = tau1 * abs(c[wh.GEAR])
    return np.column_stack([
        (c[wh.LIN : wh.LIN + 6] + c[wh.QUAD : wh.QUAD + 6] * nu) * nu,
        np.abs(c[wh.A1 : wh.A3 + 1]).max() * nu[:, :3].max(axis=1) * top,
        c[wh.M_ISO] * top * top,
        np.abs(ext), tau1, np.full(len(nu), c[wh.BUOY]),
    ]).max(axis=1)  # fmt: skip


def _open_loop(dof: int) -> dict[str, np.ndarray]:
    """16 worlds for 10 s: 8 driven (own current, external force, inputs), 8 at rest."""
    batch = _batch(dof)
    n, rng = batch.nworld, np.random.default_rng(25 + dof)
    pos = np.column_stack([rng.uniform(-10, 10, (n, 2)), rng.uniform(3, 8, n)])
    psi = rng.uniform(-np.pi, np.pi, n)
    cur, ext = np.zeros((n, 3)), np.zeros((n, 3))
    cur[:N_DRIVEN] = rng.uniform(-0.5, 0.5, (N_DRIVEN, 3)) * [1, 1, 0.2]
    ext[:N_DRIVEN] = rng.uniform(-30, 30, (N_DRIVEN, 3))
    t = np.arange(HORIZON_STEPS)[:, None] * batch.control_dt
    i = np.arange(N_DRIVEN)
    controls = np.zeros((HORIZON_STEPS, n, 3))
    controls[:, :N_DRIVEN, 0] = 200 + 150 * np.sin(0.3 * t + i)
    controls[:, :N_DRIVEN, 1] = 20 * np.sin(0.5 * t + 0.7 * i)
    controls[:, :N_DRIVEN, 2] = 20 * np.cos(0.2 * t + 1.3 * i)
    controls = np.asarray(controls, dtype=np.float32).astype(np.float64)
    batch.reset(pos, psi=psi)
    batch.set_current(cur)
    batch.set_external_force(ext)
    cur, ext = _f32(cur, ext)
    shape = (HORIZON_STEPS + 1, n)
    out = {k: np.zeros((*shape, w)) for k, w in
           (("qw", batch.model.nq), ("vw", batch.model.nv), ("qc", batch.model.nq),
            ("vc", batch.model.nv))}  # fmt: skip
    out["qw"][0], out["vw"][0] = batch.qpos, batch.qvel
    for s in range(HORIZON_STEPS):
        batch.step(controls[s])
        out["qw"][s + 1], out["vw"][s + 1] = batch.qpos, batch.qvel
    # The C twin, from the same float32 start, with the same float32 inputs.
    model = batch.plugin_model
    adr = int(model.plugin_stateadr[0])
    for k in range(n):
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:] = out["qw"][0, k], out["vw"][0, k]
        data.plugin_state[adr : adr + 6] = (*cur[k], *ext[k])
        out["qc"][0, k], out["vc"][0, k] = data.qpos, data.qvel
        for s in range(HORIZON_STEPS):
            data.ctrl[batch.actuator_ids] = controls[s, k]
            mujoco.mj_step(model, data)
            out["qc"][s + 1, k], out["vc"][s + 1, k] = data.qpos, data.qvel
            assert data.ncon == 0
    return out


@pytest.fixture(scope="module", params=[5, 6])
def open_loop(request: pytest.FixtureRequest) -> tuple[int, dict[str, np.ndarray]]:
    return request.param, _open_loop(request.param)


def test_eight_worlds_follow_the_c_plugin_for_10_s(open_loop) -> None:
    dof, run = open_loop
    steps = np.arange(HORIZON_STEPS + 1)[:, None]
    for w, c in (("qw", "qc"), ("vw", "vc")):
        warp, ref = run[w][:, :N_DRIVEN], run[c][:, :N_DRIVEN]
        scale = np.maximum(1.0, np.abs(ref).max(axis=(0, 2)))  # per world
        err = np.abs(warp - ref).max(axis=2)  # (steps, worlds)
        assert np.all(err <= steps * EPS * scale), (dof, w, err.max())
    # The runs are not trivial: every driven world moved metres, each its own way.
    moved = np.abs(run["qc"][-1, :N_DRIVEN, :3] - run["qc"][0, :N_DRIVEN, :3]).max(axis=1)
    assert moved.min() > 1.0
    assert len({round(float(x), 3) for x in moved}) == N_DRIVEN


def test_every_world_at_rest_stays_put(open_loop) -> None:
    _, run = open_loop
    rest = run["qw"][:, N_DRIVEN:, :3]  # x, y, z of the resting worlds (either set-up)
    assert np.abs(rest[:, :, 2] - rest[0, :, 2]).max() < 1e-3
    assert np.abs(rest - rest[0]).max() < 1e-3


def test_states_read_back_as_the_simulator_reports_them() -> None:
    from uuv_mujoco.vehicle.simulator import Simulator

    rng = np.random.default_rng(3)
    for dof in (5, 6):
        batch = _batch(dof, nworld=6)
        pos = rng.uniform(-20, 20, (6, 3))
        th, ps = rng.uniform(-1.2, 1.2, 6), rng.uniform(-3, 3, 6)
        ph = rng.uniform(-0.5, 0.5, 6) if dof == 6 else np.zeros(6)
        nu = rng.uniform(-1, 1, (6, 6))
        batch.reset(pos, th, ps, ph, nu)
        got = batch.states()
        with Simulator(VehicleConfig(dof=dof)) as sim:
            for k in range(6):
                sim.reset(pos[k], theta=th[k], psi=ps[k], phi=ph[k], body_velocity=nu[k])
                want = np.array(sim.state())
                want[6] = want[6] + 2 * np.pi * np.round((got[k, 6] - want[6]) / (2 * np.pi))
                np.testing.assert_allclose(got[k], want, rtol=0, atol=1e-5)


def test_without_the_extra_the_error_is_one_line_naming_it(monkeypatch, capsys) -> None:
    from uuv_mujoco import cli

    monkeypatch.setitem(sys.modules, "warp", None)  # import warp now raises
    with pytest.raises(WarpUnavailableError, match="uuv-mujoco\\[gpu\\]"):
        require_warp()
    assert not cuda_available()
    assert cli.main(["bench", "--device", "cpu"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and EXTRA_HINT in err


@pytest.mark.skipif(cuda_available(), reason="this machine has a CUDA device")
def test_asking_for_cuda_without_one_is_a_clear_error() -> None:
    with pytest.raises(WarpUnavailableError, match="no CUDA device"):
        WarpBatch(nworld=2, device="cuda")


def test_the_warp_bench_reports_both_rates_and_skips_missing_cuda() -> None:
    from uuv_mujoco.studies.bench_warp import warp_bench

    figures = warp_bench(["cpu", "cuda"], nworlds=(1, 4), min_round_s=0.0, rounds=1,
                         contacts=False)  # fmt: skip
    rows = figures["cpu"]["rows"]
    assert [r["nworld"] for r in rows] == [1, 4]
    assert all(r["warp_steps_per_s"] > 0 and r["rollout_steps_per_s"] > 0 for r in rows)
    if not cuda_available():
        assert "no CUDA" in figures["cuda"]["skipped"]
