"""The benchmark world of issue 4, built from a seed (also used by tests)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planning.problem import PlanningProblem
from planning.world import World

FloatArray = NDArray[np.float64]

BOUNDS_MIN = (0.0, -60.0, 0.0)
BOUNDS_MAX = (120.0, 20.0, 15.0)
START = (0.0, 0.0, 2.0)
GOAL = (110.0, -40.0, 12.0)
VEHICLE_RADIUS = 1.0


def icosphere(subdivisions: int = 2) -> tuple[FloatArray, NDArray[np.int64]]:
    """Unit icosphere with outward-wound triangles."""
    t = (1 + math.sqrt(5)) / 2
    V = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    F = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    verts = [np.array(v, dtype=float) / np.linalg.norm(v) for v in V]
    faces = F
    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}

        def mid(i: int, j: int, cache: dict[tuple[int, int], int] = cache) -> int:
            key = (min(i, j), max(i, j))
            if key not in cache:
                m = verts[i] + verts[j]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(verts), np.array(faces, dtype=np.int64)


def rock_mesh(
    center: FloatArray, radii: FloatArray, rng: np.random.Generator, roughness: float = 0.15
) -> tuple[FloatArray, NDArray[np.int64]]:
    """A perturbed icosphere: radial noise keeps it star-shaped, hence closed and simple."""
    V, F = icosphere(2)
    scale = 1 + roughness * rng.uniform(-1, 1, size=len(V))
    return center + V * scale[:, None] * radii, F


def _yaw(psi: float) -> FloatArray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def bench_world(seed: int = 0, keep_out: float = 4.0) -> World:
    """25 spheres (r 3-8 m), 15 boxes (edges 4-16 m), a rock spanning the depth at mid-route."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(BOUNDS_MIN), np.array(BOUNDS_MAX)
    ends = np.array([START, GOAL])
    w = World()

    def clear_of_ends(c: FloatArray, reach: float) -> bool:
        return bool(np.all(np.linalg.norm(ends - c, axis=1) > reach + VEHICLE_RADIUS + keep_out))

    n = 0
    while n < 25:
        c, r = rng.uniform(lo, hi), rng.uniform(3, 8)
        if clear_of_ends(c, r):
            w.add_sphere(c, r)
            n += 1
    n = 0
    while n < 15:
        c, s, psi = rng.uniform(lo, hi), rng.uniform(4, 16, size=3), rng.uniform(0, math.pi)
        if clear_of_ends(c, float(np.linalg.norm(s)) / 2):
            w.add_box(c, s, _yaw(psi))
            n += 1
    mid = (np.array(START) + np.array(GOAL)) / 2
    mid[2] = (lo[2] + hi[2]) / 2
    V, F = rock_mesh(mid, np.array([7.0, 7.0, 9.5]), rng)
    w.add_mesh(V, F)
    return w


def bench_problem(
    seed: int = 0, clearance: float = 0.0, pitch_limit: float = 0.35
) -> PlanningProblem:
    return PlanningProblem(
        bench_world(seed),
        START,
        GOAL,
        BOUNDS_MIN,
        BOUNDS_MAX,
        vehicle_radius=VEHICLE_RADIUS,
        clearance=clearance,
        pitch_limit=pitch_limit,
    )
