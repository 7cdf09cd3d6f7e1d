"""The compiled autopilot (control._autopilot) against its oracle, the numpy batch: the same
bits for the controls, the command fields and every law and loop state, on random inputs with
mixed guidance laws, modes, switch rules and controller kinds, and over a closed-loop flight."""

from __future__ import annotations

import numpy as np
import pytest

from control.autopilot_compiled import KERNEL, BatchAutopilot, step_numpy
from control.batched import AttitudeBatch, LOSBatch, SurgeBatch
from control.fuzzy import FuzzyController
from control.los import LOSGuidance
from control.pd import PDController
from control.surge import SurgeController

needs_c = pytest.mark.skipif(KERNEL != "c", reason="control._autopilot not built")


def _controllers(rng: np.random.Generator, n: int, axis: str) -> list:
    out = []
    for k in range(n):
        kind = k % 5
        base = FuzzyController.calibrated_yaw if axis == "yaw" else FuzzyController.calibrated_pitch
        if kind == 0:
            out.append(base())
        elif kind == 1:
            out.append(base(shape="gaussian"))
        elif kind == 2:
            out.append(base(tnorm="min"))
        elif kind == 3:
            out.append(
                PDController(rng.uniform(5, 50), rng.uniform(1, 20), wrap_error=axis == "yaw")
            )
        else:
            out.append(base(shape="gaussian", tnorm="min"))
    return out


def _fleet(seed: int, n: int):
    rng = np.random.default_rng(seed)
    guidances = []
    for k in range(n):
        m = int(rng.integers(1, 7))
        start = rng.uniform(-5, 5, 3)
        turns = rng.uniform(-np.pi, np.pi) + np.cumsum(rng.uniform(-1.5, 1.5, m))
        legs = np.stack([6 * np.cos(turns), 6 * np.sin(turns), rng.uniform(-3, 3, m)], 1)
        if k % 7 == 3:
            legs[0, :2] = 0.0  # a vertical segment
        law = ("los", "ilos", "alos")[k % 3]
        options = {"on_switch": ("project", "keep", "reset")[(k // 3) % 3]} if law != "los" else {}
        guidances.append(
            LOSGuidance(
                start + np.cumsum(legs, 0),
                acceptance_radius=float(rng.uniform(0.5, 2.0)),
                mode="point" if law == "los" and k % 2 else "lookahead",
                lookahead=float(rng.uniform(2, 8)),
                switch_on_pass=bool(k % 2),
                start=None if k % 5 == 2 else start,
                law=law,
                goal_on_pass=k % 6 == 0,
                **options,
            )
        )
    pitch = _controllers(rng, n, "pitch")
    yaw = _controllers(rng, n, "yaw")
    surge = [SurgeController(u_d=float(rng.uniform(0.3, 1.5))) for _ in range(n)]
    return guidances, pitch, yaw, surge


def _batches(fleet):
    guidances, pitch, yaw, surge = fleet
    return (
        LOSBatch.from_guidances(guidances),
        AttitudeBatch.from_controllers(pitch),
        AttitudeBatch.from_controllers(yaw),
        SurgeBatch.from_controllers(surge),
    )


def _assert_same(autopilot: BatchAutopilot, oracle, cmd, ctrl_c, ctrl_np) -> None:
    g, _, _, sb = oracle
    np.testing.assert_array_equal(ctrl_c.view(np.int64), ctrl_np.view(np.int64))
    got = autopilot.command
    for name, want in (
        ("psi_d", cmd.psi_d),
        ("theta_d", cmd.theta_d),
        ("cte", cmd.cross_track_error),
        ("ye", cmd.cross_track_horizontal),
        ("ze", cmd.cross_track_vertical),
        ("beta", cmd.beta_hat),
        ("alpha", cmd.alpha_hat),
    ):
        np.testing.assert_array_equal(got[name].view(np.int64), want.view(np.int64), name)
    np.testing.assert_array_equal(autopilot.index, g.index)
    np.testing.assert_array_equal(autopilot.done, g.done)
    for name, a, b in (("h", autopilot.h, g.h), ("v", autopilot.v, g.v)):
        np.testing.assert_array_equal(a.view(np.int64), b.view(np.int64), name)
    np.testing.assert_array_equal(autopilot.integral.view(np.int64), sb.integral.view(np.int64))


@needs_c
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_inputs_bit_identical(seed: int) -> None:
    """Random walks through random mixed fleets: waypoint switches, law carries, vertical
    segments, point aim, done vehicles, wrapped yaw errors, saturations."""
    n = 40
    fleet = _fleet(seed, n)
    oracle = _batches(fleet)
    autopilot = BatchAutopilot(*_batches(fleet))
    rng = np.random.default_rng(seed + 100)
    states = np.zeros((n, 13))
    states[:, 1:4] = np.array([g.waypoints[0] for g in fleet[0]]) + rng.normal(0, 4, (n, 3))
    ctrl_np = np.zeros((n, 3))
    switches = mixed = 0
    for t in range(400):
        target = np.array([g.waypoints[min(int(i), len(g.waypoints) - 1)]
                           for g, i in zip(fleet[0], oracle[0].index, strict=True)])  # fmt: skip
        states[:, 1:4] += 0.03 * (target - states[:, 1:4]) + rng.normal(0, 0.3, (n, 3))
        states[:, 4:7] = rng.normal(0, 1.0, (n, 3)) * (1 + 3 * (t % 9 == 0))
        states[:, 7:13] = rng.normal(0, 0.8, (n, 6))
        before = oracle[0].index.copy()
        cmd = step_numpy(*oracle, states, 0.1, ctrl_np)
        ctrl_c = autopilot.step(states, 0.1)
        switches += int(np.count_nonzero(oracle[0].index != before))
        _assert_same(autopilot, oracle, cmd, ctrl_c, ctrl_np)
        mixed += bool(oracle[0].done.any() and not oracle[0].done.all())
    assert switches > 20  # the walk exercised switching
    assert mixed > 50  # done vehicles beside flying ones


@needs_c
def test_closed_loop_flight_bit_identical() -> None:
    """16 paper vehicles flown closed loop by the compiled autopilot and, beside them, 16 by
    the numpy batch: the same states, controls and law states every period."""
    from uuv_mujoco.vehicle.batch import BatchSimulator
    from uuv_mujoco.vehicle.simulator import Simulator

    n, start = 16, (0.0, 0.0, 5.0)
    rng = np.random.default_rng(3)
    turns = rng.uniform(-0.8, 0.8, (n, 6)).cumsum(axis=1)
    legs = np.stack([8.0 * np.cos(turns), 8.0 * np.sin(turns), rng.uniform(-2, 2, (n, 6))], 2)
    routes = np.asarray(start) + legs.cumsum(axis=1)
    fleet = (
        [LOSGuidance(routes[k], mode="lookahead", start=start, law=("los", "ilos", "alos")[k % 3])
         for k in range(n)],
        [FuzzyController.calibrated_pitch() if k % 4 else PDController(40.0, 20.0)
         for k in range(n)],
        [FuzzyController.calibrated_yaw(shape="gaussian") if k % 5 == 0
         else FuzzyController.calibrated_yaw() for k in range(n)],
        [SurgeController() for _ in range(n)],
    )  # fmt: skip
    sims_a = [Simulator() for _ in range(n)]
    sims_b = [Simulator() for _ in range(n)]
    for sim in sims_a + sims_b:
        sim.reset(start, body_velocity=(0.5, 0, 0, 0, 0, 0))
    batch_a, batch_b = BatchSimulator(sims_a, nthread=2), BatchSimulator(sims_b, nthread=2)
    oracle = _batches(fleet)
    autopilot = BatchAutopilot(*_batches(fleet))
    dt = sims_a[0].control_dt
    ctrl_np = np.zeros((n, 3))
    try:
        for _ in range(600):
            sa, sb = batch_a.states(), batch_b.states()
            np.testing.assert_array_equal(sa.view(np.int64), sb.view(np.int64))
            cmd = step_numpy(*oracle, sb, dt, ctrl_np)
            ctrl_c = autopilot.step(sa, dt)
            _assert_same(autopilot, oracle, cmd, ctrl_c, ctrl_np)
            batch_a.step(ctrl_c, raise_on_divergence=False)
            batch_b.step(ctrl_np, raise_on_divergence=False)
        assert oracle[0].index.max() >= 1  # the flight switched waypoints
    finally:
        batch_a.close()
        batch_b.close()
        for sim in sims_a + sims_b:
            sim.close()


def test_fallback_matches_oracle() -> None:
    """The numpy fallback path (what runs without the extension) equals the oracle too."""
    import control.autopilot_compiled as mod

    n = 20
    fleet = _fleet(7, n)
    oracle = _batches(fleet)
    autopilot = BatchAutopilot(*_batches(fleet))
    rng = np.random.default_rng(8)
    states = np.zeros((n, 13))
    states[:, 1:4] = np.array([g.waypoints[0] for g in fleet[0]])
    ctrl_np = np.zeros((n, 3))
    saved, mod._step_c = mod._step_c, None
    try:
        for _ in range(100):
            states[:, 1:4] += rng.normal(0, 0.5, (n, 3))
            states[:, 4:13] = rng.normal(0, 0.5, (n, 9))
            cmd = step_numpy(*oracle, states, 0.1, ctrl_np)
            _assert_same(autopilot, oracle, cmd, autopilot.step(states, 0.1), ctrl_np)
    finally:
        mod._step_c = saved


def test_bad_input() -> None:
    fleet = _fleet(0, 4)
    g, p, y, s = _batches(fleet)
    with pytest.raises(ValueError, match="pitch"):
        BatchAutopilot(g, AttitudeBatch.from_controllers(fleet[1][:3]), y, s)
    autopilot = BatchAutopilot(g, p, y, s)
    with pytest.raises(ValueError, match="states"):
        autopilot.step(np.zeros((3, 13)), 0.1)
    with pytest.raises(ValueError, match="dt"):
        autopilot.step(np.zeros((4, 13)), 0.0)


@needs_c
def test_compiled_surge_update_equals_the_numpy_batch() -> None:
    """``surge_update`` (the vector env's speed loop) against ``SurgeBatch.update``: the same
    bits of tau1 and of the integrators, through both saturations, NaN speeds and set points
    changed between calls."""
    from test_control_batched import random_surges

    from control.autopilot_compiled import surge_update

    rng = np.random.default_rng(12)
    n = 48
    surges = random_surges(rng, n)
    oracle, compiled = SurgeBatch(surges), SurgeBatch(surges)
    u = rng.uniform(-0.5, 2.0, n)
    saturated = 0
    for t in range(300):
        if t == 100:
            oracle.u_d[::3] = compiled.u_d[::3] = 0.0
        if t == 200:
            u[5] = np.nan
        want = oracle.update(u, 0.05)
        got = surge_update(compiled, u, 0.05)
        np.testing.assert_array_equal(got.view(np.int64), want.view(np.int64), f"tau1, step {t}")
        np.testing.assert_array_equal(
            compiled.integral.view(np.int64), oracle.integral.view(np.int64)
        )
        saturated += int(np.count_nonzero((want == oracle.tau_max) | (want == oracle.tau_min)))
        u = u + 0.05 * (want - 70.0 * u - 100.0 * np.abs(u) * u) / 215.0 + rng.normal(0, 0.05, n)
    assert saturated > 0
    with pytest.raises(ValueError, match="dt must be positive"):
        surge_update(compiled, u, 0.0)
    with pytest.raises(ValueError, match=r"^u: expected 48"):
        surge_update(compiled, u[:3], 0.05)
