"""visualization_msgs/MarkerArray for the bag: the obstacles, the workspace and the RRT tree,
in ``map`` (ENU). Mirrors ``foxglove_scene`` for rviz: a capsule is a cylinder and two spheres,
a mesh a triangle list."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import frames
from ..scenario import Scenario
from ..scenario.obstacles import Obstacle
from .foxglove_scene import _box_edges

ROCK = (0.55, 0.45, 0.35, 0.85)
EDGE = (0.7, 0.7, 0.7, 1.0)
TREE = (0.6, 0.6, 0.6, 0.5)


def _marker(
    ros: Any,
    at: int,
    ns: str,
    mid: int,
    kind: str,
    pose: Any,
    scale: tuple,
    color: tuple,
    points_ned: np.ndarray | None = None,
) -> Any:
    T = ros.T
    M = T["visualization_msgs/msg/Marker"]
    pts = []
    if points_ned is not None:
        enu = frames.ned_to_enu(np.asarray(points_ned, float).reshape(-1, 3)).tolist()
        pts = [T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]) for p in enu]
    empty = np.zeros(0, np.uint8)
    return M(
        header=ros.header(at, "map"),
        ns=ns,
        id=mid,
        type=getattr(M, kind),
        action=M.ADD,
        pose=pose,
        scale=ros.vec(list(scale)),
        color=T["std_msgs/msg/ColorRGBA"](r=color[0], g=color[1], b=color[2], a=color[3]),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False,
        points=pts,
        colors=[],
        texture_resource="",
        texture=T["sensor_msgs/msg/CompressedImage"](
            header=ros.header(at, "map"), format="", data=empty
        ),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=empty),
        mesh_use_embedded_materials=False,
    )


def _obstacle_markers(ros: Any, at: int, ob: Obstacle, first_id: int) -> list[Any]:
    # As in foxglove_scene: the primitives are symmetric under the FRD -> FLU flip.
    q = frames.quat_from_matrix(frames.rotation_enu_flu_from_ned(ob.rotation)).tolist()
    p = frames.ned_to_enu(ob.position).tolist()
    ns = f"obstacle/{ob.name}"
    if ob.kind == "sphere":
        d = 2.0 * float(ob.radius)  # type: ignore[arg-type]
        return [_marker(ros, at, ns, first_id, "SPHERE", ros.pose(p, q), (d, d, d), ROCK)]
    if ob.kind == "box":
        size = tuple(float(v) for v in ob.size)  # type: ignore[union-attr]
        return [_marker(ros, at, ns, first_id, "CUBE", ros.pose(p, q), size, ROCK)]
    if ob.kind in ("cylinder", "capsule"):
        r, length = float(ob.radius), float(ob.length)  # type: ignore[arg-type]
        out = [
            _marker(ros, at, ns, first_id, "CYLINDER", ros.pose(p, q), (2 * r, 2 * r, length), ROCK)
        ]
        if ob.kind == "capsule":
            axis = np.asarray(ob.rotation, float)[:, 2] * (length / 2)
            for k, s in enumerate((-1.0, 1.0)):
                c = frames.ned_to_enu(ob.position + s * axis).tolist()
                out.append(
                    _marker(
                        ros,
                        at,
                        ns,
                        first_id + 1 + k,
                        "SPHERE",
                        ros.pose(c, [1.0, 0, 0, 0]),
                        (2 * r,) * 3,
                        ROCK,
                    )
                )
        return out
    assert ob.vertices is not None and ob.faces is not None
    tris = np.asarray(ob.vertices, float)[np.asarray(ob.faces).reshape(-1)]
    return [
        _marker(
            ros,
            at,
            ns,
            first_id,
            "TRIANGLE_LIST",
            ros.pose([0, 0, 0], [1, 0, 0, 0]),
            (1.0, 1.0, 1.0),
            ROCK,
            tris,
        )
    ]


def scene_markers(ros: Any, at: int, scenario: Scenario) -> Any:
    markers: list[Any] = []
    for ob in scenario.obstacles:
        markers += _obstacle_markers(ros, at, ob, len(markers))
    ws = scenario.workspace
    edges = _box_edges(np.asarray(ws.bounds_min, float), np.asarray(ws.bounds_max, float))
    markers.append(
        _marker(
            ros,
            at,
            "workspace",
            len(markers),
            "LINE_LIST",
            ros.pose([0, 0, 0], [1, 0, 0, 0]),
            (0.1, 0, 0),
            EDGE,
            edges,
        )
    )
    return ros.T["visualization_msgs/msg/MarkerArray"](markers=markers)


def tree_markers(ros: Any, at: int, nodes: np.ndarray, parents: np.ndarray) -> Any:
    nodes = np.asarray(nodes, float).reshape(-1, 3)
    parents = np.asarray(parents, np.int64).reshape(-1)
    keep = np.nonzero(parents >= 0)[0]
    seg = np.stack([nodes[parents[keep]], nodes[keep]], axis=1).reshape(-1, 3)
    m = _marker(
        ros,
        at,
        "plan/tree",
        0,
        "LINE_LIST",
        ros.pose([0, 0, 0], [1, 0, 0, 0]),
        (0.05, 0, 0),
        TREE,
        seg,
    )
    return ros.T["visualization_msgs/msg/MarkerArray"](markers=[m])
