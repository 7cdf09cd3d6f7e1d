"""The run's static geometry as Foxglove ``SceneUpdate`` messages, in the ENU world frame.

Obstacles become Foxglove primitives (a capsule is a cylinder and two spheres, a mesh a
triangle list), so the 3D panel draws them with no asset server. Every NED -> ENU conversion
goes through ``uuv_mujoco.frames``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

from .. import frames
from ..scenario import Scenario
from ..scenario.obstacles import Obstacle

WORLD = "world"  # the ENU display frame (x east, y north, z up), origin at the NED origin
ROCK = Color(r=0.55, g=0.45, b=0.35, a=0.85)
SAND = Color(r=0.76, g=0.70, b=0.50, a=0.6)
WATER = Color(r=0.2, g=0.5, b=0.9, a=0.12)
EDGE = Color(r=0.7, g=0.7, b=0.7, a=1.0)
PLAN = Color(r=0.1, g=0.8, b=0.3, a=1.0)
TREE = Color(r=0.6, g=0.6, b=0.6, a=0.5)
FLOWN = Color(r=1.0, g=0.55, b=0.0, a=1.0)


def timestamp(t: float) -> Timestamp:
    """Simulation time as a Foxglove timestamp (the runs start at t = 0, not at the epoch)."""
    ns = round(t * 1e9)
    return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def pose(position_ned: Sequence[float], wxyz: Sequence[float] = (1.0, 0.0, 0.0, 0.0)) -> Pose:
    """A Foxglove pose from a NED position and an ENU/FLU (w, x, y, z) quaternion."""
    e, n, u = (float(v) for v in frames.ned_to_enu(np.asarray(position_ned)))
    w, x, y, z = (float(v) for v in wxyz)
    return Pose(position=Vector3(x=e, y=n, z=u), orientation=Quaternion(x=x, y=y, z=z, w=w))


def points(points_ned: np.ndarray) -> list[Point3]:
    enu = frames.ned_to_enu(np.asarray(points_ned, dtype=float).reshape(-1, 3)).tolist()
    return [Point3(x=p[0], y=p[1], z=p[2]) for p in enu]


def _orientation(ob: Obstacle) -> np.ndarray:
    # The primitives are symmetric under the FRD -> FLU flip of their local frame, so only
    # the pose converts (the viewer's geometry.obstacle_mesh relies on the same symmetry).
    return frames.quat_from_matrix(frames.rotation_enu_flu_from_ned(ob.rotation))


def obstacle_entity(ob: Obstacle, t: float) -> SceneEntity:
    q = _orientation(ob)
    kw: dict[str, list] = {}
    if ob.kind == "sphere":
        d = 2.0 * float(ob.radius)  # type: ignore[arg-type]
        kw["spheres"] = [SpherePrimitive(pose=pose(ob.position, q), size=_v(d, d, d), color=ROCK)]
    elif ob.kind == "box":
        sx, sy, sz = (float(v) for v in ob.size)  # type: ignore[union-attr]
        kw["cubes"] = [CubePrimitive(pose=pose(ob.position, q), size=_v(sx, sy, sz), color=ROCK)]
    elif ob.kind in ("cylinder", "capsule"):
        r, length = float(ob.radius), float(ob.length)  # type: ignore[arg-type]
        kw["cylinders"] = [
            CylinderPrimitive(
                pose=pose(ob.position, q),
                size=_v(2 * r, 2 * r, length),
                bottom_scale=1.0,
                top_scale=1.0,
                color=ROCK,
            )
        ]
        if ob.kind == "capsule":  # its caps: spheres at the ends of the axis (local z)
            axis = np.asarray(ob.rotation, dtype=float)[:, 2] * (length / 2)
            kw["spheres"] = [
                SpherePrimitive(
                    pose=pose(ob.position + s * axis), size=_v(2 * r, 2 * r, 2 * r), color=ROCK
                )
                for s in (-1.0, 1.0)
            ]
    else:  # a mesh: its vertices are already NED world coordinates
        assert ob.vertices is not None and ob.faces is not None
        tris = np.asarray(ob.vertices, dtype=float)[np.asarray(ob.faces).reshape(-1)]
        kw["triangles"] = [
            TriangleListPrimitive(pose=pose((0, 0, 0)), points=points(tris), color=ROCK)
        ]
    return SceneEntity(timestamp=timestamp(t), frame_id=WORLD, id=f"obstacle/{ob.name}", **kw)


def _v(x: float, y: float, z: float) -> Vector3:
    return Vector3(x=x, y=y, z=z)


def _box_edges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 12 edges of an axis-aligned NED box as 24 points (a line list)."""
    c = np.array(
        [
            [
                lo[0] if i & 1 == 0 else hi[0],
                lo[1] if i & 2 == 0 else hi[1],
                lo[2] if i & 4 == 0 else hi[2],
            ]
            for i in range(8)
        ]
    )
    pairs = [(a, a | bit) for a in range(8) for bit in (1, 2, 4) if not a & bit]
    return c[np.array(pairs).reshape(-1)]


def scene_update(scenario: Scenario, t: float = 0.0) -> SceneUpdate:
    """/scene: the obstacles, the workspace box, the seabed and the surface."""
    ws = scenario.workspace
    lo, hi = np.asarray(ws.bounds_min, float), np.asarray(ws.bounds_max, float)
    mid, ext = (lo + hi) / 2, hi - lo
    ts = timestamp(t)
    box = LinePrimitive(
        type=LinePrimitiveLineType.LineList,
        pose=pose((0, 0, 0)),
        thickness=0.1,
        points=points(_box_edges(lo, hi)),
        color=EDGE,
    )
    # The seabed and the surface as thin slabs; north/east extents map to ENU y/x.
    seabed = CubePrimitive(
        pose=pose((mid[0], mid[1], hi[2] + 0.05)), size=_v(ext[1], ext[0], 0.1), color=SAND
    )
    surface = CubePrimitive(
        pose=pose((mid[0], mid[1], 0.0)), size=_v(ext[1], ext[0], 0.02), color=WATER
    )
    entities = [obstacle_entity(ob, t) for ob in scenario.obstacles]
    entities += [
        SceneEntity(timestamp=ts, frame_id=WORLD, id="workspace", lines=[box]),
        SceneEntity(timestamp=ts, frame_id=WORLD, id="seabed", cubes=[seabed]),
        SceneEntity(timestamp=ts, frame_id=WORLD, id="surface", cubes=[surface]),
    ]
    return SceneUpdate(entities=entities)


def plan_path_update(waypoints: np.ndarray, acceptance: float, t: float = 0.0) -> SceneUpdate:
    """/plan/path: the planned waypoints as a line strip, each with its acceptance sphere."""
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    d = 2.0 * acceptance
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        pose=pose((0, 0, 0)),
        thickness=0.15,
        points=points(wps),
        color=PLAN,
    )
    halo = Color(r=0.1, g=0.8, b=0.3, a=0.25)
    spheres = [SpherePrimitive(pose=pose(w), size=_v(d, d, d), color=halo) for w in wps[1:]]
    entity = SceneEntity(
        timestamp=timestamp(t), frame_id=WORLD, id="plan/path", lines=[line], spheres=spheres
    )
    return SceneUpdate(entities=[entity])


def tree_update(nodes: np.ndarray, parents: np.ndarray, t: float = 0.0) -> SceneUpdate:
    """/plan/tree: the planner's tree edges (child <- parent) as a line list."""
    nodes = np.asarray(nodes, dtype=float).reshape(-1, 3)
    parents = np.asarray(parents, dtype=np.int64).reshape(-1)
    keep = np.nonzero(parents >= 0)[0]
    seg = np.stack([nodes[parents[keep]], nodes[keep]], axis=1).reshape(-1, 3)
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineList,
        pose=pose((0, 0, 0)),
        thickness=0.05,
        points=points(seg),
        color=TREE,
    )
    entity = SceneEntity(timestamp=timestamp(t), frame_id=WORLD, id="plan/tree", lines=[line])
    return SceneUpdate(entities=[entity])


def flown_path_update(points_ned: np.ndarray, t: float) -> SceneUpdate:
    """/flown_path: the path flown up to ``t`` (each message replaces the previous one)."""
    line = LinePrimitive(
        type=LinePrimitiveLineType.LineStrip,
        pose=pose((0, 0, 0)),
        thickness=0.12,
        points=points(points_ned),
        color=FLOWN,
    )
    entity = SceneEntity(timestamp=timestamp(t), frame_id=WORLD, id="flown_path", lines=[line])
    return SceneUpdate(entities=[entity])
