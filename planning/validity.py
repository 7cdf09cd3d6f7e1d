"""State and motion validity: exact swept-sphere checks with fcl, bounds, depth and pitch.

A sphere of radius R swept along a straight segment is exactly a capsule, so one fcl
collide call per edge checks it with no sampling gap (fcl's continuous-collision call is
never used: its default solver segfaults on BVH meshes). The pitch limit bounds each
segment's climb or dive angle atan2(|dz|, horizontal), because LOS commands theta_d from
segment geometry.
"""

from __future__ import annotations

import math

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from planning.world import World, winding_numbers

FloatArray = NDArray[np.float64]


def segment_quaternion(ux: float, uy: float, uz: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) turning the local z axis onto the unit vector u."""
    w = 1.0 + uz
    if w < 1e-9:  # u is -z: half turn about x
        return (0.0, 1.0, 0.0, 0.0)
    n = math.sqrt(w * w + uy * uy + ux * ux)
    return (w / n, -uy / n, ux / n, 0.0)


def climb_angles(a: FloatArray, b: FloatArray) -> FloatArray:
    """Climb or dive angle atan2(|dz|, horizontal) of segments a->b (rows)."""
    d = np.atleast_2d(b) - np.atleast_2d(a)
    return np.arctan2(np.abs(d[:, 2]), np.hypot(d[:, 0], d[:, 1]))


class ValidityChecker:
    """Validity of vehicle centres and straight motions in one World.

    radius is the vehicle's bounding-sphere radius plus the clearance margin. Bounds apply
    to the centre; z bounds are the depth limits [min_depth, seabed_depth].
    """

    def __init__(
        self,
        world: World,
        bounds_min: ArrayLike,
        bounds_max: ArrayLike,
        radius: float,
        pitch_limit: float,
    ) -> None:
        world.setup()
        self.world = world
        self.lo = np.asarray(bounds_min, dtype=float)
        self.hi = np.asarray(bounds_max, dtype=float)
        self._lo = tuple(float(v) for v in self.lo)
        self._hi = tuple(float(v) for v in self.hi)
        self.radius = float(radius)
        self.pitch_limit = float(pitch_limit)
        # A tiny tolerance so a segment projected onto the limit cone is not rejected by rounding.
        self.tan_pitch = math.tan(min(self.pitch_limit, math.pi / 2 - 1e-9)) * (1 + 1e-9)
        self._req = fcl.CollisionRequest()
        self._sphere = fcl.CollisionObject(fcl.Sphere(self.radius), fcl.Transform())
        self._cap_geom = fcl.Capsule(self.radius, 1.0)
        self._capsule = fcl.CollisionObject(self._cap_geom, fcl.Transform())
        self._t = np.zeros(3)  # translation buffer: fcl copies it, so one array serves all
        self._hit: list = [False, None]  # [hit?, the obstacle hit last]
        self._manager = world.manager
        self._meshes = [
            (o.aabb_min - self.radius, o.aabb_max + self.radius, o) for o in world.closed_meshes
        ]
        req, res, collide = self._req, fcl.CollisionResult(), fcl.collide
        self._res = res

        def stop_at_first(o1: fcl.CollisionObject, o2: fcl.CollisionObject, hit: list) -> bool:
            # One reused result: only the returned contact count is read, and the manager
            # stops at the first True, so nothing accumulates but the cleared contact list.
            if collide(o1, o2, req, res):
                hit[0], hit[1] = True, o1  # o1 is the manager's object: the obstacle
                res.contacts.clear()
                return True
            return False

        self._stop_at_first = stop_at_first
        self.checks = 0  # fcl queries made (state + motion)
        self.state_calls = 0  # is_state_valid calls
        self.motion_calls = 0  # motion checks asked for (motion_ok, motion_from_valid, capsules)

    # ---- primitives ----------------------------------------------------------------------
    def in_bounds(self, p: FloatArray) -> bool:
        lo, hi = self._lo, self._hi
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        return lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]

    def flyable(self, a: FloatArray, b: FloatArray) -> bool:
        dx, dy, dz = float(b[0] - a[0]), float(b[1] - a[1]), float(b[2] - a[2])
        return abs(dz) <= self.tan_pitch * math.hypot(dx, dy)

    def flyable_many(self, a: FloatArray, B: FloatArray) -> NDArray[np.bool_]:
        d = B - a
        return np.abs(d[:, 2]) <= self.tan_pitch * np.hypot(d[:, 0], d[:, 1])

    def _collides(self, obj: fcl.CollisionObject) -> bool:
        self.checks += 1
        hit = self._hit
        hit[0] = False
        self._manager.collide(obj, hit, self._stop_at_first)
        return hit[0]

    def sphere_collides(self, p: FloatArray) -> bool:
        t = self._t
        t[0], t[1], t[2] = p[0], p[1], p[2]
        self._sphere.setTranslation(t)
        return self._collides(self._sphere)

    def segment_free(
        self, ax: float, ay: float, az: float, bx: float, by: float, bz: float
    ) -> bool:
        """Is the sphere swept from a to b clear of every surface (and solid primitive)?

        The shared capsule is placed with plain floats and in-place setters (no numpy call or
        fcl Transform per query), and stays placed for explain_invalid_motion.
        """
        self.motion_calls += 1
        dx, dy, dz = bx - ax, by - ay, bz - az
        L = math.sqrt(dx * dx + dy * dy + dz * dz)
        if L < 1e-12:
            return not self.sphere_collides((ax, ay, az))
        geom = self._cap_geom
        geom.lz = L
        geom.computeLocalAABB()
        cap = self._capsule
        cap.setQuatRotation(segment_quaternion(dx / L, dy / L, dz / L))
        t = self._t
        t[0], t[1], t[2] = ax + 0.5 * dx, ay + 0.5 * dy, az + 0.5 * dz
        cap.setTranslation(t)  # last: fcl recomputes the object's AABB on each set
        self.checks += 1
        hit = self._hit
        # Motions tried one after another from one point are mostly blocked by the same
        # obstacle (three times in four on the benchmark): one narrow-phase test against it
        # is cheaper than a broad-phase query. Exact either way: it is the same fcl test.
        if hit[1] is not None and fcl.collide(cap, hit[1], self._req, self._res):
            self._res.contacts.clear()
            return False
        hit[0] = False
        self._manager.collide(cap, hit, self._stop_at_first)
        return not hit[0]

    def capsule_collides(self, a: FloatArray, b: FloatArray) -> bool:
        """Does the sphere swept from a to b touch any obstacle surface (or solid primitive)?"""
        return not self.segment_free(
            float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2])
        )

    def inside_mesh(self, p: FloatArray) -> bool:
        """Is the centre inside a closed mesh (where fcl, testing surfaces only, sees nothing)?"""
        for lo, hi, o in self._meshes:
            if np.all(p >= lo) and np.all(p <= hi):
                assert o.vertices is not None and o.faces is not None
                if abs(winding_numbers(o.vertices, o.faces, np.asarray(p)[None])[0]) > 0.5:
                    return True
        return False

    # ---- public checks -------------------------------------------------------------------
    def is_state_valid(self, p: ArrayLike) -> bool:
        self.state_calls += 1
        q = np.asarray(p, dtype=float)
        # A sphere clear of every surface is either wholly outside or wholly inside a mesh.
        return self.in_bounds(q) and not self.sphere_collides(q) and not self.inside_mesh(q)

    def motion_ok(self, ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> bool:
        """Pitch, both ends in bounds, one capsule: exact when either end is a valid state.

        The capsule is connected and contains both end spheres, so if it touches no surface
        and one end is outside every mesh, all of it is: no interior test is needed. OMPL's
        motion validators assume the first state valid; RRTConnect's goal tree passes the
        known-valid one second, which this covers too.
        """
        lo, hi = self._lo, self._hi
        if (
            abs(bz - az) <= self.tan_pitch * math.hypot(bx - ax, by - ay)
            and lo[0] <= ax <= hi[0]
            and lo[1] <= ay <= hi[1]
            and lo[2] <= az <= hi[2]
            and lo[0] <= bx <= hi[0]
            and lo[1] <= by <= hi[1]
            and lo[2] <= bz <= hi[2]
        ):
            return self.segment_free(ax, ay, az, bx, by, bz)  # counts the call
        self.motion_calls += 1
        return False

    def motion_from_valid(self, a: ArrayLike, b: ArrayLike) -> bool:
        """Motion check when a (or b) is already known valid: pitch, bounds, one capsule."""
        return self.motion_ok(
            float(a[0]), float(a[1]), float(a[2]), float(b[0]), float(b[1]), float(b[2])
        )

    def is_motion_valid(self, a: ArrayLike, b: ArrayLike) -> bool:
        qa, qb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return self.is_state_valid(qa) and self.motion_from_valid(qa, qb)

    def is_path_valid(self, path: ArrayLike) -> bool:
        P = np.asarray(path, dtype=float)
        if len(P) == 0 or not self.is_state_valid(P[0]):
            return False
        return all(self.motion_from_valid(P[i], P[i + 1]) for i in range(len(P) - 1))

    # ---- explanations --------------------------------------------------------------------
    def explain_invalid_state(self, p: ArrayLike) -> str | None:
        """A human reason why the centre p is invalid, or None if it is valid."""
        q = np.asarray(p, dtype=float)
        names = ("x (north)", "y (east)")
        for i in range(2):
            if not self._lo[i] <= q[i] <= self._hi[i]:
                return (
                    f"outside bounds: {names[i]} = {q[i]:.3f} not in "
                    f"[{self._lo[i]:.3f}, {self._hi[i]:.3f}]"
                )
        if q[2] < self._lo[2]:
            return (
                f"outside bounds: depth {q[2]:.3f} m shallower than minimum depth {self._lo[2]:.3f}"
            )
        if q[2] > self._hi[2]:
            return f"outside bounds: depth {q[2]:.3f} m below seabed depth {self._hi[2]:.3f}"
        self._sphere.setTranslation(q)
        for ob in self.world.obstacles:
            res = fcl.CollisionResult()
            hit = fcl.collide(self._sphere, ob.obj, self._req, res) > 0 or res.is_collision
            d = self.world.signed_distance_to(ob, q)
            if d < 0:
                return f"inside {ob.label()}"
            if hit:
                return f"within {self.radius:.3f} m of {ob.label()} (distance {d:.3f} m)"
        return None

    def explain_invalid_motion(self, a: ArrayLike, b: ArrayLike) -> str | None:
        """A human reason why the straight motion a->b is invalid, or None if it is valid."""
        qa, qb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        for name, q in (("start", qa), ("end", qb)):
            why = self.explain_invalid_state(q)
            if why is not None:
                return f"{name} point {why}"
        if not self.flyable(qa, qb):
            ang = float(climb_angles(qa, qb)[0])
            return f"climb angle {ang:.3f} rad exceeds pitch limit {self.pitch_limit:.3f} rad"
        ax, ay, az, bx, by, bz = (float(v) for v in (*qa, *qb))
        if not self.segment_free(ax, ay, az, bx, by, bz) and math.dist(qa, qb) >= 1e-12:
            for ob in self.world.obstacles:  # the capsule is still placed on a -> b
                res = fcl.CollisionResult()
                if fcl.collide(self._capsule, ob.obj, self._req, res) > 0 or res.is_collision:
                    return f"segment passes within {self.radius:.3f} m of {ob.label()}"
        return None
