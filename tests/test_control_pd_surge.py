"""PD (Eq. 19), the filtered-difference helper and the surge loop."""

from __future__ import annotations

import math

import pytest

from control import FilteredDifference, PDController, SurgeController, error_rate
from control.surge import DEFAULT_TAU1_LIMIT


def test_pd_paper_gains() -> None:
    p, y = PDController.paper_pitch(), PDController.paper_yaw()
    assert (p.kp, p.kd, p.limit) == (7000.0, 346.0, 200.0)
    assert (y.kp, y.kd, y.limit) == (7000.0, 155.25, 200.0)
    assert y.wrap_error and not p.wrap_error


def test_pd_linear_region_sign_and_saturation() -> None:
    p = PDController.paper_pitch()
    assert p(0.01, 0.0) == pytest.approx(70.0)
    assert p(0.0, 0.1) == pytest.approx(34.6)
    assert p(-0.01, 0.0) == pytest.approx(-70.0)
    assert p(0.01, -0.1) == pytest.approx(70.0 - 34.6)
    assert p(0.52, 0.0) == 200.0
    assert p(-0.52, 0.0) == -200.0
    assert p(0.02, 3.0) == 200.0


def test_pd_yaw_wraps() -> None:
    y = PDController.paper_yaw()
    assert y(2 * math.pi - 0.001, 0.0) == pytest.approx(-7.0)


def test_error_rate_and_filtered_difference() -> None:
    assert error_rate(0.3) == -0.3
    assert error_rate(0.3, desired_rate=0.5) == pytest.approx(0.2)
    raw = FilteredDifference(time_constant=0.0)
    assert raw.update(1.0, 0.01) == 0.0
    assert raw.update(1.02, 0.01) == pytest.approx(2.0)
    f = FilteredDifference(time_constant=0.1)
    x = 0.0
    for _ in range(300):  # ramp 0.5 rad/s
        x += 0.005
        r = f.update(x, 0.01)
    assert r == pytest.approx(0.5, rel=1e-6)
    w = FilteredDifference(time_constant=0.0, wrap=True)
    w.update(math.pi - 0.005, 0.01)
    assert w.update(-math.pi + 0.005, 0.01) == pytest.approx(1.0)


def _surge_run(ctrl: SurgeController, u0: float, seconds: float, xu=70.0, xuu=100.0, m=215.0):
    u = u0
    dt = 0.01
    taus = []
    for _ in range(round(seconds / dt)):
        tau = ctrl.update(u, dt)
        taus.append(tau)
        for _ in range(4):
            h = dt / 4
            u += h * (-xu * u - xuu * abs(u) * u + tau) / m
    return u, taus


def test_surge_converges_with_model_mismatch() -> None:
    ctrl = SurgeController(u_d=1.5)
    u, taus = _surge_run(ctrl, 0.0, 40.0, xu=85.0, xuu=110.0)  # plant differs from feedforward
    assert u == pytest.approx(1.5, rel=0.02)
    assert all(-DEFAULT_TAU1_LIMIT <= t <= DEFAULT_TAU1_LIMIT for t in taus)


def test_surge_output_range_and_anti_windup() -> None:
    ctrl = SurgeController(u_d=4.0, tau_min=-300.0, tau_max=300.0)
    u, taus = _surge_run(ctrl, 0.0, 30.0)
    assert max(taus) == 300.0 and min(taus) >= -300.0
    assert u < 4.0
    integral_saturated = ctrl.integral
    ctrl.u_d = 1.0
    u, _ = _surge_run(ctrl, u, 40.0)
    assert u == pytest.approx(1.0, rel=0.02)
    assert abs(integral_saturated) < 300.0  # the integrator did not wind up


def test_default_range_is_about_800_n() -> None:
    assert abs(DEFAULT_TAU1_LIMIT - 800.0) < 1e-9
    assert SurgeController(u_d=1.0).feedforward(1.0) == pytest.approx(170.0)
