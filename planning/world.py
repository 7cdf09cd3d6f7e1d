"""Static obstacles in NED metres (x north, y east, z down), held as fcl objects.

Every obstacle lives in one fcl collision manager for broad-phase queries. fcl only tests
mesh *surfaces*, so closed meshes also keep their triangles for a winding-number interior
test: a vehicle wholly inside a rock touches no triangle but is still in collision.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass
class Obstacle:
    """One obstacle: its kind and index (for explain messages) and its fcl object."""

    index: int
    kind: str  # "sphere" | "box" | "cylinder" | "capsule" | "mesh"
    obj: fcl.CollisionObject
    aabb_min: FloatArray
    aabb_max: FloatArray
    center: FloatArray
    rotation: FloatArray  # body -> NED
    params: dict[str, float] = field(default_factory=dict)
    vertices: FloatArray | None = None
    faces: NDArray[np.int64] | None = None
    closed: bool = False

    def label(self) -> str:
        return f"obstacle {self.index} ({self.kind})"


def _vec3(v: ArrayLike, name: str) -> FloatArray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")
    return a


def _rot(rotation: ArrayLike | None) -> FloatArray:
    if rotation is None:
        return np.eye(3)
    R = np.asarray(rotation, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6):
        raise ValueError("rotation must be a 3x3 orthonormal matrix (body -> NED)")
    return R


def _positive(x: float, name: str) -> float:
    x = float(x)
    if not (x > 0 and np.isfinite(x)):
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


def _is_closed(faces: NDArray[np.int64]) -> bool:
    # Closed (watertight) when every undirected edge is shared by exactly two triangles.
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def winding_numbers(
    vertices: FloatArray, faces: NDArray[np.int64], points: FloatArray
) -> FloatArray:
    """Generalised winding number of a triangle mesh at each point (van Oosterom-Strackee).

    ~1 inside a closed, consistently oriented mesh, ~0 outside; orientation-agnostic when
    its absolute value is used.
    """
    P = np.atleast_2d(points)
    A = vertices[faces[:, 0]][None] - P[:, None]
    B = vertices[faces[:, 1]][None] - P[:, None]
    C = vertices[faces[:, 2]][None] - P[:, None]
    a = np.linalg.norm(A, axis=2)
    b = np.linalg.norm(B, axis=2)
    c = np.linalg.norm(C, axis=2)
    det = np.einsum("nfi,nfi->nf", A, np.cross(B, C))
    den = (
        a * b * c
        + np.einsum("nfi,nfi->nf", A, B) * c
        + np.einsum("nfi,nfi->nf", B, C) * a
        + np.einsum("nfi,nfi->nf", C, A) * b
    )
    return np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)


class World:
    """A static obstacle field. Add obstacles, then query collisions and distances."""

    def __init__(self) -> None:
        self.obstacles: list[Obstacle] = []
        self.manager = fcl.DynamicAABBTreeCollisionManager()
        self._dirty = False
        self._aabb_min = np.empty((0, 3))
        self._aabb_max = np.empty((0, 3))
        self._point = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform())

    # ---- building -------------------------------------------------------------------------
    def _add(
        self,
        kind: str,
        geom: fcl.CollisionGeometry,
        center: FloatArray,
        R: FloatArray,
        half_extent: FloatArray,
        **extra: object,
    ) -> int:
        obj = fcl.CollisionObject(geom, fcl.Transform(R, center))
        idx = len(self.obstacles)
        ob = Obstacle(
            index=idx,
            kind=kind,
            obj=obj,
            aabb_min=center - half_extent,
            aabb_max=center + half_extent,
            center=center,
            rotation=R,
            **extra,  # type: ignore[arg-type]
        )
        self.obstacles.append(ob)
        self.manager.registerObject(obj)
        self._dirty = True
        return idx

    def add_sphere(self, center: ArrayLike, radius: float) -> int:
        c = _vec3(center, "center")
        r = _positive(radius, "radius")
        return self._add("sphere", fcl.Sphere(r), c, np.eye(3), np.full(3, r), params={"radius": r})

    def add_box(self, center: ArrayLike, size: ArrayLike, rotation: ArrayLike | None = None) -> int:
        c = _vec3(center, "center")
        s = _vec3(size, "size")
        for v in s:
            _positive(v, "size")
        R = _rot(rotation)
        half = np.abs(R) @ (s / 2.0)
        return self._add(
            "box", fcl.Box(*s), c, R, half, params={"sx": s[0], "sy": s[1], "sz": s[2]}
        )

    def add_cylinder(
        self, center: ArrayLike, radius: float, length: float, rotation: ArrayLike | None = None
    ) -> int:
        c = _vec3(center, "center")
        r, L = _positive(radius, "radius"), _positive(length, "length")
        R = _rot(rotation)
        axis = np.abs(R[:, 2])
        half = axis * L / 2 + r * np.sqrt(np.clip(1 - axis**2, 0, 1))
        return self._add(
            "cylinder", fcl.Cylinder(r, L), c, R, half, params={"radius": r, "length": L}
        )

    def add_capsule(
        self, center: ArrayLike, radius: float, length: float, rotation: ArrayLike | None = None
    ) -> int:
        c = _vec3(center, "center")
        r, L = _positive(radius, "radius"), _positive(length, "length")
        R = _rot(rotation)
        half = np.abs(R[:, 2]) * L / 2 + r
        return self._add(
            "capsule", fcl.Capsule(r, L), c, R, half, params={"radius": r, "length": L}
        )

    def add_mesh(self, vertices: ArrayLike, faces: ArrayLike) -> int:
        V = np.ascontiguousarray(vertices, dtype=float)
        F = np.ascontiguousarray(faces, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3 or len(F) == 0:
            raise ValueError("mesh needs vertices (N,3) and faces (M,3)")
        if F.min() < 0 or F.max() >= len(V):
            raise ValueError("mesh faces index outside the vertex array")
        bvh = fcl.BVHModel()
        bvh.beginModel(len(V), len(F))
        bvh.addSubModel(V, F.astype(np.int32))
        bvh.endModel()
        lo, hi = V.min(axis=0), V.max(axis=0)
        center = (lo + hi) / 2
        # The BVH is built in NED already, so the object transform is the identity.
        obj_center = np.zeros(3)
        idx = self._add(
            "mesh",
            bvh,
            obj_center,
            np.eye(3),
            np.zeros(3),
            vertices=V,
            faces=F,
            closed=_is_closed(F),
        )
        ob = self.obstacles[idx]
        ob.aabb_min, ob.aabb_max, ob.center = lo, hi, center
        return idx

    def __reduce__(self) -> tuple:
        # fcl objects do not pickle: rebuild from what each obstacle was made of (sent to
        # worker processes, e.g. OMPL's, as plain arrays).
        return (_rebuild_world, ([_obstacle_args(o) for o in self.obstacles],))

    # ---- queries --------------------------------------------------------------------------
    def setup(self) -> None:
        """Rebuild the broad phase after adding obstacles (called lazily by queries)."""
        if self._dirty:
            self.manager.setup()
            self._aabb_min = np.array([o.aabb_min for o in self.obstacles]).reshape(-1, 3)
            self._aabb_max = np.array([o.aabb_max for o in self.obstacles]).reshape(-1, 3)
            self._dirty = False

    @property
    def closed_meshes(self) -> list[Obstacle]:
        return [o for o in self.obstacles if o.kind == "mesh" and o.closed]

    def inside_closed_mesh(self, point: ArrayLike) -> Obstacle | None:
        """The closed mesh whose interior contains the point, if any."""
        p = np.asarray(point, dtype=float)
        for o in self.closed_meshes:
            if np.all(p >= o.aabb_min) and np.all(p <= o.aabb_max):
                assert o.vertices is not None and o.faces is not None
                if abs(winding_numbers(o.vertices, o.faces, p[None])[0]) > 0.5:
                    return o
        return None

    def signed_distance_to(self, ob: Obstacle, point: FloatArray) -> float:
        """Distance from a point to one obstacle; negative inside solids (mesh: if closed)."""
        return float(self._sdf(ob, point[None])[0])

    def _sdf(self, ob: Obstacle, P: FloatArray) -> FloatArray:
        # Exact analytic distances for primitives, in the obstacle's body frame.
        q = (P - ob.center) @ ob.rotation
        k = ob.kind
        if k == "sphere":
            return np.linalg.norm(q, axis=1) - ob.params["radius"]
        if k == "box":
            h = np.array([ob.params["sx"], ob.params["sy"], ob.params["sz"]]) / 2
            d = np.abs(q) - h
            return np.linalg.norm(np.maximum(d, 0), axis=1) + np.minimum(d.max(axis=1), 0)
        if k == "cylinder":
            r, hl = ob.params["radius"], ob.params["length"] / 2
            d = np.stack([np.hypot(q[:, 0], q[:, 1]) - r, np.abs(q[:, 2]) - hl], axis=1)
            return np.linalg.norm(np.maximum(d, 0), axis=1) + np.minimum(d.max(axis=1), 0)
        if k == "capsule":
            r, hl = ob.params["radius"], ob.params["length"] / 2
            q = q.copy()
            q[:, 2] -= np.clip(q[:, 2], -hl, hl)
            return np.linalg.norm(q, axis=1) - r
        # Mesh: fcl point-to-surface distance, negated inside a closed mesh.
        out = np.empty(len(P))
        req = fcl.DistanceRequest()
        for i, p in enumerate(P):
            self._point.setTranslation(p)
            res = fcl.DistanceResult()
            out[i] = max(fcl.distance(self._point, ob.obj, req, res), 0.0)
        if ob.closed:
            assert ob.vertices is not None and ob.faces is not None
            # Only a point in the mesh's bounding box can be inside it (the winding number
            # costs a pass over every triangle per point).
            lo, hi = ob.aabb_min, ob.aabb_max
            box = np.flatnonzero(np.all(np.greater_equal(P, lo) & np.less_equal(P, hi), axis=1))
            if len(box):
                inside = np.abs(winding_numbers(ob.vertices, ob.faces, P[box])) > 0.5
                out[box[inside]] *= -1
        return out

    def distances(self, points: ArrayLike) -> FloatArray:
        """Signed distance from each point (N,3) to the nearest obstacle (inf if none)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        out = np.full(len(P), np.inf)
        for ob in self.obstacles:
            if ob.kind != "mesh":
                out = np.minimum(out, self._sdf(ob, P))
        # Meshes last and only where their bounding box is nearer than the best so far: the
        # box distance is a lower bound on the mesh distance.
        for ob in self.obstacles:
            if ob.kind == "mesh":
                gap = np.maximum(np.maximum(ob.aabb_min - P, P - ob.aabb_max), 0.0)
                near = np.linalg.norm(gap, axis=1) < out
                if np.any(near):
                    out[near] = np.minimum(out[near], self._sdf(ob, P[near]))
        return out

    def distance(self, point: ArrayLike) -> float:
        """Signed distance to the nearest obstacle: <= 0 inside or touching one."""
        return float(self.distances(np.asarray(point, dtype=float)[None])[0])


def _obstacle_args(o: Obstacle) -> tuple:
    k, q = o.kind, o.params
    if k == "sphere":
        return (k, o.center, q["radius"])
    if k == "box":
        return (k, o.center, (q["sx"], q["sy"], q["sz"]), o.rotation)
    if k in ("cylinder", "capsule"):
        return (k, o.center, q["radius"], q["length"], o.rotation)
    return (k, o.vertices, o.faces)


def _rebuild_world(specs: list[tuple]) -> World:
    w = World()
    for kind, *args in specs:
        getattr(w, f"add_{kind}")(*args)
    return w
