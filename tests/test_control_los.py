"""LOS guidance geometry (NED, z down), switching, lookahead convergence, yaw wrapping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control import LOSGuidance, wrap_angle


def _cmd(wp, pos=(0.0, 0.0, 0.0), **kw):
    return LOSGuidance([wp], start=(0.0, 0.0, 0.0), **kw).update(np.array(pos))


@pytest.mark.parametrize(
    ("wp", "psi"),
    [
        ((10.0, 10.0, 0.0), math.pi / 4),
        ((-10.0, 10.0, 0.0), 3 * math.pi / 4),
        ((-10.0, -10.0, 0.0), -3 * math.pi / 4),
        ((10.0, -10.0, 0.0), -math.pi / 4),
        ((0.0, 10.0, 0.0), math.pi / 2),  # east
        ((10.0, 0.0, 0.0), 0.0),  # north
    ],
)
def test_psi_all_quadrants(wp, psi) -> None:
    c = _cmd(wp)
    assert c.psi_d == pytest.approx(psi)
    assert c.theta_d == pytest.approx(0.0)
    assert not c.done


def test_west_is_pi_or_minus_pi() -> None:
    c = _cmd((-10.0, 0.0, 0.0))
    assert abs(abs(c.psi_d) - math.pi) < 1e-12


def test_deeper_is_nose_down_ned() -> None:
    assert _cmd((10.0, 0.0, 10.0)).theta_d == pytest.approx(-math.pi / 4)
    assert _cmd((10.0, 0.0, -10.0)).theta_d == pytest.approx(math.pi / 4)


def test_waypoint_straight_below_and_above() -> None:
    below = _cmd((0.0, 0.0, 20.0))
    above = _cmd((0.0, 0.0, -20.0))
    assert below.theta_d == pytest.approx(-math.pi / 2)
    assert above.theta_d == pytest.approx(math.pi / 2)
    assert _cmd((0.0, 0.0, 20.0), mode="lookahead").theta_d == pytest.approx(-math.pi / 2)


def test_switching_at_acceptance_radius() -> None:
    wps = [(10.0, 0.0, 0.0), (20.0, 0.0, 0.0)]
    los = LOSGuidance(wps, acceptance_radius=3.0, switch_on_pass=False, start=(0, 0, 0))
    assert los.update((6.9, 0.0, 0.0)).waypoint_index == 0
    c = los.update((7.1, 0.0, 0.0))
    assert c.waypoint_index == 1
    assert not c.done
    assert c.psi_d == pytest.approx(0.0)
    assert los.update((16.0, 0.0, 0.0)).waypoint_index == 1
    c = los.update((17.5, 0.0, 0.0))
    assert c.done
    assert c.waypoint_index == 1
    assert c.theta_d == 0.0


def test_switching_on_passing_the_plane() -> None:
    wps = [(10.0, 0.0, 0.0), (10.0, 20.0, 0.0)]
    off = LOSGuidance(wps, acceptance_radius=3.0, switch_on_pass=False, start=(0, 0, 0))
    on = LOSGuidance(wps, acceptance_radius=3.0, switch_on_pass=True, start=(0, 0, 0))
    pos = (10.5, -6.0, 0.0)  # beyond the plane x = 10, 6 m from the waypoint
    assert off.update(pos).waypoint_index == 0
    assert on.update(pos).waypoint_index == 1


def test_start_defaults_to_first_position_and_cross_track() -> None:
    los = LOSGuidance([(100.0, 0.0, 0.0)])
    c = los.update((0.0, 0.0, 0.0))
    assert c.cross_track_error == pytest.approx(0.0)
    c = los.update((50.0, 4.0, -3.0))
    assert c.cross_track_error == pytest.approx(5.0)
    assert c.cross_track_horizontal == pytest.approx(4.0)  # starboard
    assert c.cross_track_vertical == pytest.approx(-3.0)  # above the path


def test_yaw_error_across_pi() -> None:
    err = wrap_angle(math.radians(179.0) - math.radians(-179.0))
    assert err == pytest.approx(math.radians(-2.0))
    assert wrap_angle(math.radians(-179.0) - math.radians(179.0)) == pytest.approx(
        math.radians(2.0)
    )
    arr = wrap_angle(np.array([3 * math.pi, -3 * math.pi + 0.1, 0.5]))
    assert np.allclose(arr, [-math.pi, -math.pi + 0.1, 0.5])


def _fly(los: LOSGuidance, pos, speed=1.0, dt=0.1, steps=1200):
    """Perfect-attitude kinematics (Eq. 7 with v = w = 0)."""
    x, y, z = pos
    out = []
    for _ in range(steps):
        c = los.update((x, y, z))
        out.append((x, y, z, c))
        if c.done:
            break
        x += dt * speed * math.cos(c.psi_d) * math.cos(c.theta_d)
        y += dt * speed * math.sin(c.psi_d) * math.cos(c.theta_d)
        z += -dt * speed * math.sin(c.theta_d)
    return out


def test_lookahead_converges_to_path_from_offset() -> None:
    wps = [(100.0, 0.0, 10.0)]
    los = LOSGuidance(wps, mode="lookahead", lookahead=6.0, start=(0.0, 0.0, 0.0))
    track = _fly(los, (0.0, 12.0, -4.0))
    mid = [c.cross_track_error for x, _, _, c in track if 50.0 <= x <= 80.0]
    assert mid and max(mid) < 0.05
    assert track[-1][3].done
    # The point-mode LOS from the same start aims at the point and stays off the line.
    pt = _fly(LOSGuidance(wps, mode="point", start=(0.0, 0.0, 0.0)), (0.0, 12.0, -4.0))
    mid_pt = [c.cross_track_error for x, _, _, c in pt if 50.0 <= x <= 80.0]
    assert min(mid_pt) > 1.0


def test_lookahead_converges_on_a_climbing_turning_path() -> None:
    wps = [(60.0, 0.0, 0.0), (60.0, 60.0, -15.0), (0.0, 60.0, -15.0)]
    los = LOSGuidance(wps, mode="lookahead", lookahead=5.0, start=(0.0, 0.0, 0.0))
    track = _fly(los, (0.0, -5.0, 3.0), steps=3000)
    assert track[-1][3].done
    # Mid-way along the second segment the vehicle is on it.
    seg2 = [c.cross_track_error for x, y, _, c in track if c.waypoint_index == 1 and y > 30.0]
    assert seg2 and max(seg2) < 0.1


def test_bad_waypoints_raise() -> None:
    with pytest.raises(ValueError):
        LOSGuidance(np.zeros((2, 2)))
    with pytest.raises(ValueError):
        LOSGuidance([(0, 0, 0)], mode="pure")


def test_the_goal_is_reached_only_within_the_acceptance_radius() -> None:
    # Passing an intermediate waypoint's plane 10 m off switches it; the goal's does not.
    g = LOSGuidance([[50.0, 0.0, 5.0], [100.0, 0.0, 5.0]], acceptance_radius=3.0, start=(0, 0, 5))
    assert g.update((51.0, 10.0, 5.0)).waypoint_index == 1
    cmd = g.update((101.0, 10.0, 5.0))
    assert not cmd.done and cmd.waypoint_index == 1
    # Overshot: it now points back at the goal (south-west of the position), in both modes.
    assert math.pi / 2 < abs(cmd.psi_d) <= math.pi
    look = LOSGuidance([[100.0, 0.0, 5.0]], mode="lookahead", start=(0, 0, 5))
    c = look.update((104.0, 10.0, 5.0))
    assert not c.done and c.psi_d == pytest.approx(math.atan2(-10.0, -4.0))
    assert g.update((100.5, 1.0, 5.0)).done  # within 3 m
    old = LOSGuidance([[100.0, 0.0, 5.0]], start=(0, 0, 5), goal_on_pass=True)
    assert old.update((101.0, 10.0, 5.0)).done
