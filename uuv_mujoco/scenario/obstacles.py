"""Scenario obstacles as one canonical list of plain records in NED, and the planner's World.

Every consumer (planner, MuJoCo scene, metrics, plots) reads the same ``Obstacle`` records,
so the geometry the planner avoids is the geometry MuJoCo collides with. No mujoco import.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from planning import PlanningProblem, World

from .. import frames
from .errors import FieldError
from .schema import MAX_COORD, MeshFile, ObstacleFile, RandomFieldFile

FloatArray = NDArray[np.float64]
SUPPORTED_MESH_SUFFIXES = (".stl", ".obj", ".ply", ".glb", ".gltf", ".off")
MIN_FACE_AREA_REL = 1e-12  # a face smaller than this times the extent squared is degenerate


def _frozen(a: ArrayLike, dtype: type = np.float64) -> NDArray:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Obstacle:
    """One static obstacle in NED metres (x north, y east, z down).

    position/rotation: the obstacle frame (rotation = body -> NED, Fossen ZYX Euler).
    sphere: radius; box: size (full edges); cylinder/capsule: radius, length along local z.
    mesh: vertices (already in NED world coordinates), faces, local_vertices (scaled, in the
    obstacle frame; the convex-decomposition cache key), file, watertight.
    """

    index: int
    kind: str
    name: str
    position: FloatArray
    rotation: FloatArray
    source: str  # the scenario field it came from, for error messages
    radius: float | None = None
    length: float | None = None
    size: FloatArray | None = None
    vertices: FloatArray | None = None
    faces: NDArray[np.int64] | None = None
    local_vertices: FloatArray | None = None
    file: Path | None = None
    watertight: bool = True
    digest: str = field(default="")  # mesh content hash (local vertices + faces)
    convex_threshold: float = 0.05  # coacd threshold for MuJoCo's convex parts
    charted: bool = True  # on the chart: the planner is told of it under map = "partial"

    @property
    def bounding_radius(self) -> float:
        """Radius of a sphere about ``position`` that contains the obstacle."""
        if self.kind == "sphere":
            return float(self.radius)  # type: ignore[arg-type]
        if self.kind == "box":
            return float(np.linalg.norm(self.size) / 2)
        if self.kind in ("cylinder", "capsule"):
            extra = self.radius if self.kind == "capsule" else 0.0
            return float(math.hypot(self.radius, self.length / 2) + extra)  # type: ignore[operator]
        assert self.vertices is not None
        return float(np.linalg.norm(self.vertices - self.position, axis=1).max())


# ---- mesh files ---------------------------------------------------------------------------
def load_mesh_file(path: Path, loc: str) -> trimesh.Trimesh:
    """Read a mesh with trimesh and validate it; every failure is a FieldError naming the file."""
    if path.suffix.lower() not in SUPPORTED_MESH_SUFFIXES:
        raise FieldError(
            loc,
            f"unsupported mesh format {path.suffix or '(none)'!r} for {path} "
            f"(supported: {', '.join(SUPPORTED_MESH_SUFFIXES)})",
        )
    if not path.is_file():
        raise FieldError(loc, f"mesh file not found: {path}")
    try:
        # The raw file first: processing would silently drop NaN vertices or bad faces.
        raw = trimesh.load(str(path), force="mesh", process=False)
        if isinstance(raw, trimesh.Trimesh):
            check_mesh(np.asarray(raw.vertices), np.asarray(raw.faces), path, loc, raw=True)
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except FieldError:
        raise
    except Exception as exc:  # trimesh raises many types on bad input; all mean "unreadable"
        why = " ".join(str(exc).split())[:200]
        raise FieldError(loc, f"cannot read mesh {path}: {type(exc).__name__}: {why}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise FieldError(loc, f"mesh {path} is empty (no triangles)")
    check_mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), path, loc)
    return mesh


def check_mesh(
    vertices: FloatArray, faces: NDArray, path: Path, loc: str, raw: bool = False
) -> None:
    """What MuJoCo and fcl need of a mesh: finite vertices, valid faces, a 3-D hull.

    ``raw``: only the checks that processing could hide (NaN vertices, face indices).
    """
    V = np.asarray(vertices, dtype=float).reshape(-1, 3)
    F = np.asarray(faces).reshape(-1, 3) if np.size(faces) else np.zeros((0, 3), np.int64)
    name = path.name
    if len(F) == 0:
        raise FieldError(loc, f"mesh {name} is empty (no triangles)")
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        raise FieldError(
            loc,
            f"mesh {name} has {int(bad.sum())} non-finite vertices (first: {int(bad.argmax())})",
        )
    big = float(np.abs(V).max(initial=0.0))
    if big > MAX_COORD:
        raise FieldError(
            loc, f"mesh {name} has vertex coordinates up to {big:.3g}, beyond +-{MAX_COORD:g} m"
        )
    out_of_range = (F < 0) | np.greater_equal(F, len(V))
    if out_of_range.any():
        i = int(np.flatnonzero(out_of_range.any(axis=1))[0])
        raise FieldError(
            loc, f"mesh {name}: face {i} indexes a vertex out of range (it has {len(V)} vertices)"
        )
    if raw:
        return
    used = np.unique(F)
    P = V[used]
    extent = float(np.ptp(P, axis=0).max())
    if len(np.unique(P, axis=0)) < 4 or extent <= 0:
        raise FieldError(loc, f"mesh {name} has fewer than 4 distinct vertices: MuJoCo needs 4")
    # Thickness of the vertex cloud along its thinnest principal axis.
    sv = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-9 * sv[0]:
        raise FieldError(
            loc,
            f"mesh {name} is flat (its vertices are coplanar or collinear): MuJoCo cannot make a "
            "convex hull of it; use a box obstacle",
        )
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    tiny = area <= MIN_FACE_AREA_REL * extent * extent
    if tiny.any():
        raise FieldError(
            loc,
            f"mesh {name} has {int(tiny.sum())} zero-area faces (first: {int(tiny.argmax())}); "
            "remove them and save the mesh again",
        )


def _mesh_obstacle(
    index: int, spec: MeshFile, base_dir: Path, loc: str, warnings_out: list[str]
) -> Obstacle:
    path = (
        (base_dir / spec.file).resolve() if not Path(spec.file).is_absolute() else Path(spec.file)
    )
    mesh = load_mesh_file(path, f"{loc}.file")
    scale = np.broadcast_to(np.asarray(spec.scale, dtype=float), (3,))
    local = np.asarray(mesh.vertices, dtype=float) * scale
    faces = np.asarray(mesh.faces, dtype=np.int64)
    extent = local.max(axis=0) - local.min(axis=0)
    if np.sort(extent)[1] <= 1e-9:  # flat in two axes: a line, nothing to collide with
        raise FieldError(f"{loc}.file", f"mesh {path} is degenerate (zero extent)")
    R = frames.rotation_ned_from_euler(*np.radians(spec.orientation_deg))
    pos = np.asarray(spec.position, dtype=float)
    world = pos + local @ R.T
    if float(np.abs(world).max()) > MAX_COORD:
        raise FieldError(
            f"{loc}.scale", f"mesh {path.name} scaled and placed reaches beyond +-{MAX_COORD:g} m"
        )
    watertight = bool(mesh.is_watertight)
    if not watertight:
        # The planner then tests its surface only, and MuJoCo its decomposed parts.
        warnings_out.append(
            f"{loc}.file: mesh {path.name} is not watertight; treated as a surface only"
        )
    digest = hashlib.sha256(local.tobytes() + faces.tobytes()).hexdigest()
    return Obstacle(
        index=index,
        kind="mesh",
        name=spec.name or f"mesh{index}",
        position=_frozen(pos),
        rotation=_frozen(R),
        source=loc,
        vertices=_frozen(world),
        faces=_frozen(faces, np.int64),
        local_vertices=_frozen(local),
        file=path,
        watertight=watertight,
        digest=digest,
        convex_threshold=float(spec.convex_threshold),
        charted=spec.charted,
    )


# ---- resolution ---------------------------------------------------------------------------
def resolve_obstacle(
    index: int, spec: ObstacleFile, base_dir: Path, loc: str, warnings_out: list[str]
) -> Obstacle:
    if isinstance(spec, MeshFile):
        return _mesh_obstacle(index, spec, base_dir, loc, warnings_out)
    R = frames.rotation_ned_from_euler(*np.radians(spec.orientation_deg))
    common = dict(
        index=index,
        kind=spec.type,
        name=spec.name or f"{spec.type}{index}",
        position=_frozen(spec.position),
        rotation=_frozen(R),
        source=loc,
        charted=spec.charted,
    )
    if spec.type == "sphere":
        return Obstacle(**common, radius=float(spec.radius))  # type: ignore[arg-type]
    if spec.type == "box":
        return Obstacle(**common, size=_frozen(spec.size))  # type: ignore[arg-type]
    return Obstacle(**common, radius=float(spec.radius), length=float(spec.length))  # type: ignore[arg-type,union-attr]


def random_field(
    spec: RandomFieldFile,
    first_index: int,
    bounds_min: FloatArray,
    bounds_max: FloatArray,
    keep_clear: Sequence[FloatArray],
) -> list[Obstacle]:
    """A seeded field of spheres, boxes and full-depth columns, clear of ``keep_clear`` points.

    Deterministic: one numpy Generator seeded by ``spec.seed``, drawn in a fixed order.
    """
    rng = np.random.default_rng(spec.seed)
    lo = np.array(bounds_min, dtype=float)
    hi = np.array(bounds_max, dtype=float)
    for axis, key in enumerate(("x", "y", "depth")):
        r = getattr(spec, key)
        if r is not None:
            lo[axis], hi[axis] = r
    pts = np.array(keep_clear, dtype=float).reshape(-1, 3)
    eye = np.eye(3)
    out: list[Obstacle] = []

    def sphere(i: int, src: str) -> Obstacle:
        r = float(rng.uniform(*spec.radius))
        c = rng.uniform(lo, hi)
        return Obstacle(i, "sphere", f"rf_sphere{i}", _frozen(c), _frozen(eye), src, radius=r)

    def box(i: int, src: str) -> Obstacle:
        s = rng.uniform(spec.box_size[0], spec.box_size[1], size=3)
        c = rng.uniform(lo, hi)
        R = frames.rotation_ned_from_euler(0.0, 0.0, float(rng.uniform(0, 2 * math.pi)))
        return Obstacle(i, "box", f"rf_box{i}", _frozen(c), _frozen(R), src, size=_frozen(s))

    def column(i: int, src: str) -> Obstacle:
        r = float(rng.uniform(*spec.radius))
        xy = rng.uniform(lo[:2], hi[:2])
        # Spans the whole water column (and a metre beyond) so nothing passes over or under.
        top, bottom = bounds_min[2] - 1.0, bounds_max[2] + 1.0
        c = np.array([xy[0], xy[1], (top + bottom) / 2])
        name = f"rf_column{i}"
        return Obstacle(
            i, "cylinder", name, _frozen(c), _frozen(eye), src, radius=r, length=bottom - top
        )

    for kind, count, draw in (
        ("spheres", spec.spheres, sphere),
        ("boxes", spec.boxes, box),
        ("columns", spec.columns, column),
    ):
        for k in range(count):
            for _ in range(1000):
                ob = draw(first_index + len(out), f"random_field.{kind}[{k}]")
                # Columns span every depth, so only their horizontal distance counts.
                d = pts - ob.position
                dist = np.linalg.norm(d[:, :2] if kind == "columns" else d, axis=1)
                reach = ob.radius if kind == "columns" else ob.bounding_radius
                if np.all(dist > spec.keep_out + reach):
                    out.append(ob)
                    break
            else:
                raise FieldError(
                    f"random_field.{kind}",
                    f"could not place {kind}[{k}] clear of keep_out = {spec.keep_out} m",
                )
    return out


# ---- the planner's view -------------------------------------------------------------------
def planning_world(obstacles: Sequence[Obstacle]) -> World:
    """The obstacles as a ``planning.World``; world obstacle i is ``obstacles[i]``."""
    world = World()
    for ob in obstacles:
        if ob.kind == "sphere":
            world.add_sphere(ob.position, ob.radius)  # type: ignore[arg-type]
        elif ob.kind == "box":
            world.add_box(ob.position, ob.size, ob.rotation)  # type: ignore[arg-type]
        elif ob.kind == "cylinder":
            world.add_cylinder(ob.position, ob.radius, ob.length, ob.rotation)  # type: ignore[arg-type]
        elif ob.kind == "capsule":
            world.add_capsule(ob.position, ob.radius, ob.length, ob.rotation)  # type: ignore[arg-type]
        else:
            world.add_mesh(ob.vertices, ob.faces)  # type: ignore[arg-type]
    return world


def planning_problem(
    obstacles: Sequence[Obstacle],
    start: FloatArray,
    goal: FloatArray,
    bounds_min: FloatArray,
    bounds_max: FloatArray,
    vehicle_radius: float,
    clearance: float,
    pitch_limit: float,
    world: World | None = None,
) -> PlanningProblem:
    return PlanningProblem(
        world=world if world is not None else planning_world(obstacles),
        start=start,
        goal=goal,
        bounds_min=bounds_min,
        bounds_max=bounds_max,
        vehicle_radius=vehicle_radius,
        clearance=clearance,
        pitch_limit=pitch_limit,
    )
