"""control.allocation on the REMUS 100: moments and surge force -> fins and rpm, and back."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from control import SurgeController
from control.allocation import FinAllocator, FinSpec, PropellerSpec
from uuv_mujoco.vehicle import remus100 as mj_remus
from uuv_mujoco.vehicle.fossen import FossenVehicle, remus100
from uuv_mujoco.vehicle.remus_simulator import allocator_from_model, load_remus_spec

T6 = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # FLU <-> FRD


@pytest.fixture(scope="module")
def remus():
    model = mj_remus.load_remus100(scene=False)
    return model, mujoco.MjData(model), allocator_from_model(model)


def _wrench(model, data, nu, acts) -> np.ndarray:
    """The generalized force (about the CO, FRD) the actuators add at ``nu``: (M_RB + M_A)
    times the change of nu_dot they make, from MuJoCo and the uuv.fossen plugin."""
    vehicle = FossenVehicle(remus100())
    total = vehicle.m_rb + vehicle.m_a
    out = []
    for a in (acts, (0.0, 0.0, 0.0)):
        mj_remus.put_state(model, data, np.zeros(6), nu, a)
        mujoco.mj_forward(model, data)
        R = mj_remus.frames.matrix_from_quat(data.qpos[3:7])
        v, om = R.T @ data.qvel[:3], data.qvel[3:6]
        nu_dot = T6 * np.concatenate([R.T @ data.qacc[:3] - np.cross(om, v), data.qacc[3:6]])
        out.append(total @ nu_dot)
    return out[0] - out[1]


@pytest.mark.parametrize("u", [0.8, 1.8])
def test_allocated_fins_give_back_the_demanded_moments_below_saturation(remus, u) -> None:
    model, data, alloc = remus
    lim5, lim6 = alloc.moment_limits(u)
    for tau5, tau6 in [(0.6 * lim5, -0.4 * lim6), (-0.3 * lim5, 0.9 * lim6)]:
        a = alloc.allocate(0.0, tau5, tau6, u)
        assert a.saturated[1:] == (0, 0)
        w = _wrench(model, data, [u, 0, 0, 0, 0, 0], (*a.fins, 0.0))
        assert w[4] == pytest.approx(tau5, rel=1e-9) and w[5] == pytest.approx(tau6, rel=1e-9)
        assert a.achieved[1:] == pytest.approx((tau5, tau6), rel=1e-12)


@pytest.mark.parametrize("u", [0.8, 1.8])
def test_allocated_rpm_gives_back_the_demanded_surge_force(remus, u) -> None:
    model, data, alloc = remus
    for tau1 in (2.0, 15.0):
        a = alloc.allocate(tau1, 0.0, 0.0, u)
        assert a.saturated[0] == 0 and 0 < a.rpm < 1525
        w = _wrench(model, data, [u, 0, 0, 0, 0, 0], (0.0, 0.0, a.rpm))
        assert w[0] == pytest.approx(tau1, rel=1e-9)


def test_the_coefficients_are_the_models_not_hard_coded(remus) -> None:
    _, _, alloc = remus
    p = remus100()
    rudder, stern = p.fins
    q = 0.5 * p.rho
    # Rudder: lift along -y at x = -0.8 -> +N; stern: lift along -z at x = -0.8 -> -M.
    assert alloc.b0[1][0] == pytest.approx(q * rudder.area * rudder.lift_slope * 0.8, rel=1e-12)
    assert alloc.b0[0][1] == pytest.approx(-q * stern.area * stern.lift_slope * 0.8, rel=1e-12)
    assert alloc.b0[0][0] == 0.0 and alloc.b0[1][1] == 0.0
    assert alloc.fins[0].limit == pytest.approx(math.radians(15))
    assert alloc.propeller.max_rpm == 1525.0
    spec = load_remus_spec()
    d = list(spec.numeric("fossen_fin_rudder").data)
    d[0] *= 2.0  # twice the rudder area: half the deflection for the same moment
    spec.numeric("fossen_fin_rudder").data = d
    doubled = allocator_from_model(spec.compile())
    a, b = alloc.allocate(0, 0, 0.5, 1.2), doubled.allocate(0, 0, 0.5, 1.2)
    assert b.fins[0] == pytest.approx(a.fins[0] / 2, rel=1e-12)


def test_saturation_holds_the_fin_and_rpm_limits(remus) -> None:
    _, _, alloc = remus
    lim5, lim6 = alloc.moment_limits(1.0)
    a = alloc.allocate(1e4, -10 * lim5, 10 * lim6, 1.0)
    limit = math.radians(15)
    assert a.fins[0] == pytest.approx(limit) and a.fins[1] == pytest.approx(limit)
    assert a.rpm == 1525.0
    assert a.achieved[1:] == pytest.approx((-lim5, lim6), rel=1e-12)
    assert a.achieved[0] == pytest.approx(alloc.surge_limits(1.0)[1], rel=1e-12)
    assert a.saturated == (1, -1, 1)
    b = alloc.allocate(-1e4, 10 * lim5, -10 * lim6, 1.0)
    assert b.rpm == -1525.0 and b.saturated == (-1, 1, -1)


def test_no_blow_up_at_low_speed(remus) -> None:
    _, _, alloc = remus
    for u in (0.0, 1e-12, -1e-9, 0.05):
        a = alloc.allocate(5.0, 1.0, -1.0, u)
        assert all(math.isfinite(x) for x in (*a.fins, a.rpm, *a.achieved))
        assert max(abs(f) for f in a.fins) <= math.radians(15) + 1e-15
    # Below the guard the fins plan for min_speed: the same command at 0 and at 0.1 m/s.
    assert alloc.allocate(0, 0.01, 0.01, 0.0).fins == alloc.allocate(0, 0.01, 0.01, 0.1).fins
    assert alloc.allocate(0, 1.0, 1.0, 0.0).saturated[1:] == (1, 1)  # the fins cannot give it


def test_the_surge_integrator_stops_while_the_rpm_saturates(remus) -> None:
    _, _, alloc = remus
    u, dt = 1.0, 0.01
    lo, hi = alloc.surge_limits(u)
    held = SurgeController(u_d=3.0, kp=40.0, ki=10.0, tau_min=lo, tau_max=hi, xu=0, xuu=6.1)
    free = SurgeController(u_d=3.0, kp=40.0, ki=10.0, tau_min=-1e6, tau_max=1e6, xu=0, xuu=6.1)
    for _ in range(1000):  # 10 s wanting 3 m/s, which 1525 rpm cannot give
        assert held.update(u, dt) == hi  # at the limit, which 1525 rpm just gives
        assert alloc.allocate(free.update(u, dt), 0.0, 0.0, u).saturated[0] == 1
    assert held.integral == 0.0  # saturated from the first step: it never integrated
    assert free.integral == pytest.approx(10.0 * 2.0 * 10.0, rel=1e-9)
    # Back inside the limit it integrates again.
    held.u_d = 1.05
    held.update(u, dt)
    assert held.integral > 0.0


def test_a_general_fin_set_uses_the_pseudo_inverse() -> None:
    # Four X-tail fins (each gives pitch and yaw): B0 is 2 x 4; below saturation exact.
    s = math.sqrt(0.5)
    fins = tuple(
        FinSpec(f"f{k}", 0.01, 0.6, (-0.7, 0.0, 0.0), (0.0, sy * s, sz * s), math.radians(20))
        for k, (sy, sz) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    )
    prop = PropellerSpec(0.14, 0.4566, 0.1798, 0.6632, 0.056, 0.1, 1525.0)
    alloc = FinAllocator(1026.0, fins, prop)
    a = alloc.allocate(0.0, 0.3, -0.2, 1.5)
    assert alloc.moments(a.fins, 1.5) == pytest.approx((0.3, -0.2), rel=1e-12)
    assert a.saturated == (0, 0, 0)
