"""World and validity: primitives, the closed-mesh interior, exact swept checks, pitch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planning import PlanningProblem, World
from planning.bench_world import icosphere, rock_mesh


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _open_problem(world: World, **kw: float) -> PlanningProblem:
    return PlanningProblem(world, (0, 0, 5), (50, 0, 5), (-60, -60, 0), (60, 60, 60), **kw)


def test_distances_match_geometry() -> None:
    w = World()
    w.add_sphere((0, 0, 10), 2.0)
    w.add_box((20, 0, 10), (2, 4, 6), rotation=_rot_y(0.3))
    w.add_cylinder((40, 0, 10), 1.0, 4.0)
    w.add_capsule((60, 0, 10), 1.0, 4.0)
    assert w.distance((0, 0, 5)) == pytest.approx(3.0)
    assert w.distance((0, 0, 10)) == pytest.approx(-2.0)
    assert w.distance((40, 0, 15)) == pytest.approx(3.0)  # cylinder cap at z = 12
    assert w.distance((60, 0, 15)) == pytest.approx(2.0)  # capsule tip at z = 13
    assert w.distance((60, 3, 10)) == pytest.approx(2.0)
    assert w.distances(np.array([[0, 0, 5], [40, 0, 15]])) == pytest.approx([3.0, 3.0])
    # Box rotated about y: the local x face normal is R[:, 0].
    R = _rot_y(0.3)
    assert w.distance(np.array([20, 0, 10]) + R[:, 0] * 3.0) == pytest.approx(2.0)


def test_state_validity_respects_radius_clearance_and_bounds() -> None:
    w = World()
    w.add_sphere((0, 0, 20), 3.0)
    p = _open_problem(w, vehicle_radius=1.0, clearance=0.5)
    assert p.is_state_valid((0, 0, 20 - 3 - 1.6))
    assert not p.is_state_valid((0, 0, 20 - 3 - 1.4))
    assert "within" in (p.explain_invalid_state((0, 0, 15.6)) or "")
    assert p.explain_invalid_state((0, 0, 20)) == "inside obstacle 0 (sphere)"
    assert "outside bounds" in (p.explain_invalid_state((0, 0, -1)) or "")
    assert "seabed" in (p.explain_invalid_state((0, 0, 61)) or "")
    assert "x (north)" in (p.explain_invalid_state((70, 0, 5)) or "")
    assert p.explain_invalid_state((30, 0, 5)) is None


def test_closed_mesh_interior_is_occupied() -> None:
    rng = np.random.default_rng(1)
    V, F = rock_mesh(np.array([0.0, 0.0, 30.0]), np.array([10.0, 10.0, 10.0]), rng)
    w = World()
    idx = w.add_mesh(V, F)
    assert w.obstacles[idx].closed
    p = _open_problem(w, vehicle_radius=1.0, clearance=0.0)
    centre = np.array([0.0, 0.0, 30.0])
    # Deep inside: the sphere touches no triangle, yet the state is occupied.
    assert not p.checker.sphere_collides(centre)
    assert not p.is_state_valid(centre)
    assert p.explain_invalid_state(centre) == "inside obstacle 0 (mesh)"
    assert w.distance(centre) < -5
    assert p.is_state_valid((0, 0, 5))
    # A motion wholly inside the rock touches no surface either, and is still invalid.
    assert not p.is_motion_valid(centre, centre + np.array([1.0, 0, 0]))


def test_open_mesh_is_surface_only() -> None:
    V, F = icosphere(1)
    w = World()
    w.add_mesh(V * 10 + (0, 0, 30), F[:-1])  # one face missing: not closed
    assert not w.obstacles[0].closed
    p = _open_problem(w, vehicle_radius=1.0, clearance=0.0)
    assert p.is_state_valid((0, 0, 30))


def test_swept_check_has_no_gaps_thin_wall() -> None:
    w = World()
    w.add_box((0, 0, 5), (0.05, 10, 10))
    p = PlanningProblem(w, (-3, 0, 5), (3, 0, 5), (-5, -5, 0), (5, 5, 10), 0.2, 0.0)
    a, b = np.array([-0.74, 0, 5.0]), np.array([0.74, 0, 5.0])
    assert p.is_state_valid(a) and p.is_state_valid(b)
    assert all(p.is_state_valid(a + f * (b - a)) for f in np.linspace(0, 1, 4))
    assert not p.is_motion_valid(a, b)
    assert "obstacle 0 (box)" in (p.explain_invalid_motion(a, b) or "")


@pytest.mark.parametrize("direction", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, -1), (1, -2, 0.3)])
def test_capsule_orientation_any_direction(direction: tuple[float, float, float]) -> None:
    w = World()
    w.add_sphere((0, 0, 30), 1.0)
    p = _open_problem(w, vehicle_radius=0.5, clearance=0.0, pitch_limit=math.pi / 2)
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    a, b = np.array([0, 0, 30.0]) - 5 * u, np.array([0, 0, 30.0]) + 5 * u
    # Through the sphere: invalid. Offset sideways by 1.6 (> 1 + 0.5): valid.
    side = np.cross(u, [0.3, 0.5, 0.8])
    side /= np.linalg.norm(side)
    assert p.checker.capsule_collides(a, b)
    assert not p.checker.capsule_collides(a + 1.6 * side, b + 1.6 * side)
    assert p.checker.capsule_collides(a + 1.4 * side, b + 1.4 * side)


def test_pitch_limit_on_segments() -> None:
    p = _open_problem(World(), pitch_limit=0.35)
    a = np.array([0.0, 0.0, 5.0])
    assert p.is_motion_valid(a, a + np.array([10, 0, 10 * math.tan(0.34)]))
    assert not p.is_motion_valid(a, a + np.array([10, 0, 10 * math.tan(0.36)]))
    assert not p.is_motion_valid(a, a + np.array([0, 10, -10 * math.tan(0.36)]))  # climbing too
    assert "pitch limit" in (p.explain_invalid_motion(a, a + np.array([1, 0, 5])) or "")


def test_bad_inputs_raise() -> None:
    w = World()
    with pytest.raises(ValueError):
        w.add_sphere((0, 0), 1.0)
    with pytest.raises(ValueError):
        w.add_box((0, 0, 0), (1, -1, 1))
    with pytest.raises(ValueError):
        w.add_mesh(np.zeros((3, 3)), [[0, 1, 5]])
    with pytest.raises(ValueError):
        PlanningProblem(w, (0, 0, 0), (1, 1, 1), (0, 0, 0), (-1, 1, 1))


def test_winding_number_agrees_with_ray_parity() -> None:
    from test_planning_planners import ray_parity_inside

    from planning.world import winding_numbers

    rng = np.random.default_rng(3)
    V, F = rock_mesh(np.zeros(3), np.array([5.0, 4.0, 6.0]), rng)
    pts = rng.uniform(-7, 7, size=(300, 3))
    wn = np.abs(winding_numbers(V, F, pts)) > 0.5
    parity = np.array([ray_parity_inside(V, F, p) for p in pts])
    assert wn.any() and (~wn).any()
    assert np.array_equal(wn, parity)
