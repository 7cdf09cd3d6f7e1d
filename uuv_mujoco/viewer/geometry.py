"""Scene geometry in viser's z-up world, computed without viser (so it is unit-testable).

Every NED -> viewer conversion goes through ``uuv_mujoco.frames``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from .. import frames, paths
from ..scenario import Scenario
from ..scenario.obstacles import Obstacle


@dataclass(frozen=True)
class MeshPose:
    """A triangle mesh in its local frame, and its pose in the viewer world."""

    name: str
    vertices: np.ndarray  # (V, 3) float32, local frame (FLU for the hull)
    faces: np.ndarray  # (F, 3) uint32
    position: np.ndarray  # viewer world
    wxyz: np.ndarray


def obstacle_mesh(ob: Obstacle) -> MeshPose:
    """The obstacle as a mesh, posed like its MuJoCo geom (scene.py uses the same frames)."""
    pos = frames.ned_to_mj(ob.position)
    quat = frames.quat_mj_from_rotation_ned(ob.rotation)
    if ob.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=3, radius=float(ob.radius))
    elif ob.kind == "box":
        m = trimesh.creation.box(extents=np.asarray(ob.size, dtype=float))
    elif ob.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=float(ob.radius), height=float(ob.length), sections=32)
    elif ob.kind == "capsule":
        m = trimesh.creation.capsule(
            height=float(ob.length), radius=float(ob.radius), count=[24, 24]
        )
    else:
        # Mesh vertices are already NED world coordinates; convert and place at the origin.
        assert ob.vertices is not None and ob.faces is not None
        return MeshPose(
            ob.name,
            frames.ned_positions_to_viewer(np.asarray(ob.vertices)).astype(np.float32),
            np.asarray(ob.faces, dtype=np.uint32),
            np.zeros(3),
            np.array([1.0, 0.0, 0.0, 0.0]),
        )
    # These primitives are symmetric under T = diag(1, -1, -1), so the local FRD shape equals
    # its FLU image and only the pose needs converting.
    return MeshPose(
        ob.name,
        np.asarray(m.vertices, dtype=np.float32),
        np.asarray(m.faces, dtype=np.uint32),
        pos,
        quat,
    )


def vehicle_hull(scenario: Scenario) -> MeshPose:
    """The hull of the scenario's vehicle (``[vehicle] model``), from that vehicle's MJCF."""
    if scenario.vehicle.model == "remus100":
        from ..vehicle.remus100 import load_remus100

        return hull_mesh(load_remus100(scene=False))
    return hull_mesh()


def hull_mesh(model: mujoco.MjModel | None = None) -> MeshPose:
    """The hull's visual geom from the compiled MJCF, in the body's FLU frame.

    MuJoCo recentres mesh vertices on the mesh's own frame and stores the offset in the
    geom's pos/quat, so both are baked into the vertices here.
    """
    if model is None:
        model = mujoco.MjModel.from_xml_path(str(paths.uuv_xml()))
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hull_visual")
    if gid < 0:
        raise ValueError("the vehicle model has no geom named 'hull_visual'")
    mid = int(model.geom_dataid[gid])
    va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
    fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
    verts = np.array(model.mesh_vert[va : va + vn], dtype=float)
    faces = np.array(model.mesh_face[fa : fa + fn], dtype=np.uint32)
    R = frames.matrix_from_quat(model.geom_quat[gid])
    verts = verts @ R.T + model.geom_pos[gid]
    return MeshPose("hull", verts.astype(np.float32), faces, np.zeros(3), np.array([1.0, 0, 0, 0]))


def hull_pose(x: float, y: float, z: float, phi: float, theta: float, psi: float) -> tuple:
    """(position, wxyz) of the hull body in the viewer world from the NED state."""
    return frames.ned_to_mj(np.array([x, y, z])), frames.quat_mj_from_euler(phi, theta, psi)


def tree_segments(nodes: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """RRT edges (child <- parent) as (M, 2, 3) viewer points; roots (parent < 0) skipped."""
    nodes = np.asarray(nodes, dtype=float).reshape(-1, 3)
    parents = np.asarray(parents, dtype=np.int64).reshape(-1)
    keep = np.nonzero(parents >= 0)[0]
    if len(keep) == 0:
        return np.zeros((0, 2, 3), dtype=np.float32)
    seg = np.stack([nodes[parents[keep]], nodes[keep]], axis=1)
    return frames.ned_positions_to_viewer(seg).astype(np.float32)


def polyline_segments(points_ned: np.ndarray) -> np.ndarray:
    """A polyline (N, 3) NED as (N-1, 2, 3) viewer segments."""
    p = frames.ned_positions_to_viewer(np.asarray(points_ned, dtype=float).reshape(-1, 3))
    if len(p) < 2:
        return np.zeros((0, 2, 3), dtype=np.float32)
    return np.stack([p[:-1], p[1:]], axis=1).astype(np.float32)


def workspace_box(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """(centre, extents) of the workspace in the viewer world (z from surface to seabed)."""
    ws = scenario.workspace
    lo = np.array([ws.bounds_min[0], ws.bounds_min[1], 0.0])
    hi = np.array(ws.bounds_max, dtype=float)
    centre = frames.ned_to_mj((lo + hi) / 2)
    return centre, np.abs(hi - lo)


def current_grid(centre_ned: np.ndarray, spacing: float = 6.0, n: int = 5) -> np.ndarray:
    """An n x n horizontal grid of NED points about ``centre_ned``, at its depth."""
    offs = (np.arange(n) - (n - 1) / 2) * spacing
    gx, gy = np.meshgrid(offs, offs, indexing="ij")
    pts = np.zeros((n * n, 3))
    pts[:, 0] = centre_ned[0] + gx.ravel()
    pts[:, 1] = centre_ned[1] + gy.ravel()
    pts[:, 2] = centre_ned[2]
    return pts


def arrow_segments(points_ned: np.ndarray, vectors_ned: np.ndarray, scale: float) -> np.ndarray:
    """Arrows (shaft and a two-stroke head) as viewer line segments, shape (3 N, 2, 3).

    An arrow is ``scale`` seconds of the flow long, so 0.3 m/s at scale 10 is 3 m.
    """
    p = frames.ned_to_mj(np.asarray(points_ned, dtype=float))
    v = frames.ned_to_mj(np.asarray(vectors_ned, dtype=float)) * scale
    tip = p + v
    length = np.linalg.norm(v, axis=1, keepdims=True)
    along = v / np.maximum(length, 1e-12)
    side = np.cross(along, np.array([0.0, 0.0, 1.0]))
    side /= np.maximum(np.linalg.norm(side, axis=1, keepdims=True), 1e-12)
    side[np.linalg.norm(side, axis=1) < 0.5] = (1.0, 0.0, 0.0)  # a vertical arrow
    head = 0.3 * length
    back = tip - head * along
    segs = np.concatenate(
        [np.stack([p, tip], 1), np.stack([tip, back + 0.5 * head * side], 1),
         np.stack([tip, back - 0.5 * head * side], 1)]
    )  # fmt: skip
    return segs.astype(np.float32)
