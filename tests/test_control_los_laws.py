"""ILOS and ALOS guidance in a constant current, on a closed-loop kinematic plant (no MuJoCo).

The plant: water-relative surge u_r along the body x axis (no sway/heave relative to the water),
heading and pitch following psi_d, theta_d through a first-order lag, ground velocity
R(psi, theta) [u_r, 0, 0] + V_c, and an ideal surge loop that holds the body-axis component of
the ground velocity at u_d (as the mission's surge PI does): u_r = u_d - V_c . b. On a straight
path with a cross current V_c the steady state then has u_r - V_c^2/u_r = u_d and, under plain
LOS, the offset y_e = Delta tan(asin(V_c/u_r)) downstream of the path.
"""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from control import (
    DEFAULT_ALPHA_MAX,
    DEFAULT_BETA_MAX,
    ALOSLaw,
    ILOSLaw,
    LOSGuidance,
    wrap_angle,
)

U_D = 0.7  # ground surge speed held by the surge loop (m/s)
DT = 0.01
DELTA = 6.0
LEG = ((300.0, 0.0, 10.0),)  # 300 m north at 10 m depth, from START
START = (0.0, 0.0, 10.0)
TOL = 0.05  # steady cross-track error required of ILOS/ALOS (m)


def _water_speed(v_cross: float) -> float:
    """u_r solving u_r - v^2/u_r = U_D."""
    return 0.5 * (U_D + math.sqrt(U_D * U_D + 4.0 * v_cross * v_cross))


def _los_offset(v_cross: float) -> float:
    return DELTA * math.tan(math.asin(v_cross / _water_speed(v_cross)))


def _fly(guidance: LOSGuidance, pos, current, t_max: float = 500.0, tau: float = 0.5):
    """Closed loop; one row (t, x, y, z, cmd) per guidance step until done or t_max."""
    x, y, z = pos
    cx, cy, cz = current
    psi = theta = 0.0
    gain = DT / tau
    rows = []
    for i in range(round(t_max / DT)):
        cmd = guidance.update((x, y, z))
        rows.append((i * DT, x, y, z, cmd))
        if cmd.done:
            break
        psi += gain * wrap_angle(cmd.psi_d - psi)
        theta += gain * (cmd.theta_d - theta)
        bx = math.cos(theta) * math.cos(psi)
        by = math.cos(theta) * math.sin(psi)
        bz = -math.sin(theta)
        u_r = U_D - (cx * bx + cy * by + cz * bz)
        x += DT * (u_r * bx + cx)
        y += DT * (u_r * by + cy)
        z += DT * (u_r * bz + cz)
    return rows


@functools.cache
def _leg(law: str, current: tuple[float, float, float], y0: float = 0.0):
    g = LOSGuidance(LEG, mode="lookahead", lookahead=DELTA, law=law, dt=DT, start=START)
    return _fly(g, (0.0, y0, START[2]), current)


def _errors(rows, vertical: bool, x_min: float = 250.0, x_max: float = 290.0):
    key = "cross_track_vertical" if vertical else "cross_track_horizontal"
    return [getattr(r[4], key) for r in rows if x_min <= r[1] <= x_max]


def _at(rows, x: float = 280.0):
    """The command at the first step past ``x`` m north (before the end holds psi and theta)."""
    return next(r[4] for r in rows if r[1] >= x)


def _settling_time(rows, vertical: bool, band: float) -> float:
    """Last time the error is farther than ``band`` from its final value."""
    key = "cross_track_vertical" if vertical else "cross_track_horizontal"
    final = getattr(rows[-1][4], key)
    return max((r[0] for r in rows if abs(getattr(r[4], key) - final) > band), default=0.0)


def test_los_sits_downstream_at_the_theoretical_offset() -> None:
    rows = _leg("los", (0.0, 0.3, 0.0))
    ye = _errors(rows, vertical=False)
    theory = _los_offset(0.3)
    assert theory == pytest.approx(2.39, abs=0.01)
    # Downstream of an eastward current: starboard of a northward path, i.e. east (y > 0).
    assert min(ye) > 0.0
    assert all(r[2] > 0.0 for r in rows if r[1] > 250.0)
    assert sum(ye) / len(ye) == pytest.approx(theory, rel=0.10)
    assert _settling_time(rows, False, 0.01 * theory) < 60.0


@pytest.mark.parametrize("law", ["ilos", "alos"])
def test_integral_laws_remove_the_horizontal_offset(law: str) -> None:
    rows = _leg(law, (0.0, 0.3, 0.0))
    assert max(abs(e) for e in _errors(rows, vertical=False)) < TOL
    assert _settling_time(rows, False, TOL) < 200.0
    # The state holds the crab angle the current needs (positive: heading to port of the path).
    crab = math.asin(0.3 / _water_speed(0.3))
    assert _at(rows).beta_hat == pytest.approx(crab, rel=0.01)
    assert _at(rows).psi_d == pytest.approx(-crab, abs=0.01)


@pytest.mark.parametrize("law", ["los", "ilos", "alos"])
@pytest.mark.parametrize("w", [0.1, -0.1])
def test_vertical_current(law: str, w: float) -> None:
    rows = _leg(law, (0.0, 0.0, w))
    ze = _errors(rows, vertical=True)
    assert max(abs(e) for e in _errors(rows, vertical=False)) < 1e-9
    if law == "los":
        # A downward current (w > 0) leaves the vehicle below the path (z_e > 0, deeper).
        theory = math.copysign(_los_offset(abs(w)), w)
        assert min(e * math.copysign(1.0, w) for e in ze) > 0.0
        assert sum(ze) / len(ze) == pytest.approx(theory, rel=0.10)
        return
    assert max(abs(e) for e in ze) < TOL
    assert _settling_time(rows, True, TOL) < 150.0
    # Nose up against a downward current, down against an upward one.
    alpha = math.copysign(math.asin(abs(w) / _water_speed(w)), w)
    assert _at(rows).alpha_hat == pytest.approx(alpha, rel=0.01)
    assert _at(rows).theta_d == pytest.approx(alpha, abs=0.01)


@pytest.mark.parametrize("law", ["ilos", "alos"])
@pytest.mark.parametrize("y0", [30.0, -30.0])
def test_start_far_off_the_path_stays_bounded(law: str, y0: float) -> None:
    rows = _leg(law, (0.0, 0.3, 0.0), y0)
    assert max(abs(r[4].beta_hat) for r in rows) <= DEFAULT_BETA_MAX + 1e-12
    ye = [r[4].cross_track_horizontal for r in rows]
    # Crossing the path from y0, the vehicle overshoots by less than 5 m (a sixth of y0).
    assert max(-math.copysign(1.0, y0) * e for e in ye) < 5.0
    assert max(abs(e) for e in _errors(rows, vertical=False)) < TOL


@pytest.mark.parametrize("law", ["ilos", "alos"])
def test_projection_holds_a_vehicle_parked_off_the_path(law: str) -> None:
    """Pinned 30 m starboard and 20 m below for 5000 s: the states stop at their bounds."""
    g = LOSGuidance(LEG, mode="lookahead", law=law, start=START)
    for _ in range(5000):
        c = g.update((100.0, 30.0, 30.0), dt=1.0)
    assert c.beta_hat == pytest.approx(DEFAULT_BETA_MAX, rel=1e-12)
    assert c.alpha_hat == pytest.approx(DEFAULT_ALPHA_MAX, rel=1e-12)
    if law == "alos":
        expect = -DEFAULT_BETA_MAX - math.atan(30.0 / DELTA)
    else:  # sigma y_int at its bound Delta tan(beta_max)
        expect = -math.atan(30.0 / DELTA + math.tan(DEFAULT_BETA_MAX))
    assert c.psi_d == pytest.approx(expect, abs=1e-12)
    assert c.theta_d <= 0.5 * math.pi  # clamped: LOS 73 deg + alpha_max


_TURN = ((150.0, 0.0, 10.0), (150.0 - 106.066, 106.066, 10.0))  # 135 deg to starboard


@functools.cache
def _turn(law: str, on_switch: str = "project"):
    g = LOSGuidance(
        _TURN, mode="lookahead", lookahead=DELTA, law=law, start=START, on_switch=on_switch
    )
    return _fly(g, START, (0.0, 0.3, 0.0), t_max=400.0)


@pytest.mark.parametrize("law", ["ilos", "alos"])
def test_waypoint_switch_jump_is_the_geometry_plus_the_projected_state(law: str) -> None:
    rows = _turn(law)
    # Plain LOS at the same positions gives the jump the geometry alone implies.
    los_guidance = LOSGuidance(_TURN, mode="lookahead", lookahead=DELTA, start=START)
    los = [los_guidance.update(r[1:4]) for r in rows]
    i = next(k for k, r in enumerate(rows) if r[4].waypoint_index == 1)
    assert los[i].waypoint_index == 1 and los[i - 1].waypoint_index == 0
    before, after = rows[i - 1][4], rows[i][4]
    jump = wrap_angle(after.psi_d - before.psi_d)
    jump_los = wrap_angle(los[i].psi_d - los[i - 1].psi_d)
    # "project": the cross current seen on leg 1 re-expressed across leg 2 (cos 135 deg).
    turn = math.radians(135.0)
    assert math.sin(after.beta_hat) == pytest.approx(
        math.sin(before.beta_hat) * math.cos(turn), abs=1e-4
    )
    assert before.beta_hat > 0.3 and after.beta_hat < -0.2  # the current is now to port
    if law == "alos":
        assert jump - jump_los == pytest.approx(-(after.beta_hat - before.beta_hat), abs=1e-9)
    assert abs(jump - jump_los) <= abs(before.beta_hat) + abs(after.beta_hat) + 1e-9
    # And the second leg is followed without a standing offset.
    leg2 = [
        r[4].cross_track_horizontal
        for r in rows
        if r[4].waypoint_index == 1 and r[0] > rows[i][0] + 150
    ]
    assert leg2 and max(abs(e) for e in leg2) < TOL


def test_projecting_the_states_beats_keeping_or_zeroing_them_after_a_big_turn() -> None:
    def leg2_iae(on_switch: str) -> float:
        rows = _turn("alos", on_switch)
        return DT * sum(abs(r[4].cross_track_horizontal) for r in rows if r[4].waypoint_index)

    project, keep, reset = (leg2_iae(m) for m in ("project", "keep", "reset"))
    assert project < 0.5 * reset < 0.5 * keep


def _frame(azimuth_deg: float, elevation_deg: float) -> SimpleNamespace:
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return SimpleNamespace(ch=math.cos(a), sh=math.sin(a), cv=math.cos(e), sv=math.sin(e))


@pytest.mark.parametrize("cls", [ILOSLaw, ALOSLaw])
def test_switch_projects_the_cross_current_onto_the_new_normals(cls) -> None:
    law = cls(DELTA, 4.0, 0.2, 0.1, math.radians(30), math.radians(20), "project")

    def carried(h_angle, v_angle, old, new):
        law.h = law.v = 0.0
        law._set_ratios(math.sin(h_angle), math.sin(v_angle))
        assert law.beta_hat == pytest.approx(h_angle, abs=1e-12)
        law.switch(old, new)
        return law.beta_hat, law.alpha_hat

    level = _frame(0.0, 0.0)
    assert carried(0.3, 0.1, level, _frame(0.0, 0.0)) == pytest.approx((0.3, 0.1), abs=1e-12)
    assert carried(0.3, 0.1, level, _frame(180.0, 0.0)) == pytest.approx((-0.3, 0.1), abs=1e-12)
    assert carried(0.3, 0.1, level, _frame(90.0, 0.0)) == pytest.approx((0.0, 0.1), abs=1e-12)
    b, a = carried(0.3, 0.1, level, _frame(0.0, 30.0))  # start climbing 30 deg
    assert b == pytest.approx(0.3, abs=1e-12)
    assert math.sin(a) == pytest.approx(math.sin(0.1) * math.cos(math.radians(30.0)), abs=1e-12)
    # The bounds hold after projection.
    b, a = carried(0.5, 0.3, _frame(0.0, -45.0), _frame(90.0, 45.0))
    assert abs(b) <= math.radians(30) + 1e-12 and abs(a) <= math.radians(20) + 1e-12
    for mode, expect in (("keep", (0.3, 0.1)), ("reset", (0.0, 0.0))):
        law.on_switch = mode
        assert carried(0.3, 0.1, level, _frame(180.0, 0.0)) == pytest.approx(expect, abs=1e-12)


@pytest.mark.parametrize("law", ["ilos", "alos"])
def test_reset_zeroes_the_states_and_dt_scales_the_step(law: str) -> None:
    g = LOSGuidance(LEG, mode="lookahead", law=law, start=START)
    g.update((10.0, 2.0, 11.0))
    one = g.law_state
    assert one[0] > 0.0 and one[1] > 0.0
    g.reset()
    assert g.law_state == (0.0, 0.0)
    g.update((10.0, 2.0, 11.0), dt=0.1)
    assert g.law_state == pytest.approx((10 * one[0], 10 * one[1]), rel=1e-12)


def test_bad_law_arguments_raise() -> None:
    bad = [
        {"law": "pid"},
        {"law": "ilos", "mode": "point"},
        {"law": "alos", "gamma": -1.0},
        {"law": "ilos", "sigma": 0.0},
        {"law": "alos", "beta_max": 2.0},
        {"law": "ilos", "on_switch": "forget"},
        {"law": "alos", "dt": 0.0},
        {"law": "los", "lookahead_vertical": -1.0},
    ]
    for kw in bad:
        kw.setdefault("mode", "lookahead")
        with pytest.raises(ValueError):
            LOSGuidance(LEG, **kw)
    with pytest.raises(TypeError):
        LOSGuidance(LEG, mode="lookahead", law="ilos", sigma_h=0.2)
    # Gains of the other law are ignored (a scenario may carry both).
    g = LOSGuidance(LEG, mode="lookahead", law="ilos", gamma=-1.0, sigma=0.3)
    assert isinstance(g._law, ILOSLaw) and g._law.gain_h == 0.3


_angles = st.floats(-math.pi, math.pi)
_gains = st.floats(0.01, 2.0)


@settings(max_examples=40, deadline=None)
@given(
    azimuth=_angles,
    elevation=st.floats(-1.0, 1.0),
    start=st.tuples(*[st.floats(-100.0, 100.0)] * 3),
    dt=st.floats(0.005, 0.2),
    sigma=_gains,
    gamma=st.floats(1e-4, 0.1),
)
def test_without_current_on_the_path_all_laws_are_plain_los(
    azimuth, elevation, start, dt, sigma, gamma
) -> None:
    """Perfect attitude and no current from a start on the path: the states stay ~0."""
    end = tuple(
        s + 80.0 * d
        for s, d in zip(
            start,
            (
                math.cos(elevation) * math.cos(azimuth),
                math.cos(elevation) * math.sin(azimuth),
                -math.sin(elevation),
            ),
            strict=True,
        )
    )
    guides = [
        LOSGuidance([end], mode="lookahead", law=law, dt=dt, start=start, sigma=sigma, gamma=gamma)
        for law in ("los", "ilos", "alos")
    ]
    pos = [list(start) for _ in guides]
    for _ in range(400):
        cmds = [g.update(p) for g, p in zip(guides, pos, strict=True)]
        if cmds[0].done:
            break
        for c in cmds[1:]:
            # Rounding of the integrated positions leaves ~1e-13 m cross-track errors.
            assert abs(wrap_angle(c.psi_d - cmds[0].psi_d)) < 1e-12
            assert abs(c.theta_d - cmds[0].theta_d) < 1e-12
            assert abs(c.beta_hat) < 1e-12 and abs(c.alpha_hat) < 1e-12
        for p, c in zip(pos, cmds, strict=True):
            p[0] += dt * math.cos(c.theta_d) * math.cos(c.psi_d)
            p[1] += dt * math.cos(c.theta_d) * math.sin(c.psi_d)
            p[2] -= dt * math.sin(c.theta_d)


@settings(max_examples=60, deadline=None)
@given(
    pos=st.tuples(*[st.floats(-200.0, 200.0)] * 3),
    wp=st.tuples(*[st.floats(-200.0, 200.0)] * 3),
)
def test_the_first_command_of_every_law_is_plain_los(pos, wp) -> None:
    """The states start at 0 and the command uses them before they advance."""
    ref = LOSGuidance([wp], mode="lookahead", start=(0.0, 0.0, 0.0)).update(pos)
    for law in ("ilos", "alos"):
        c = LOSGuidance([wp], mode="lookahead", law=law, start=(0.0, 0.0, 0.0)).update(pos)
        assert (c.psi_d, c.theta_d, c.waypoint_index) == (
            ref.psi_d,
            ref.theta_d,
            ref.waypoint_index,
        )
