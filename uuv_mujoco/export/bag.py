"""``uuv-sim export-bag``: a run directory as a ROS 2 bag (MCAP storage), written with rosbags.

No ROS installation is needed. Frames follow REP 103/105: the world is ``map`` (ENU: x east,
y north, z up) and the hull is ``base_link`` (FLU: x forward, y left, z up); the estimate is
``base_link_estimate``. Our NED/FRD numbers convert through ``uuv_mujoco.frames``.
"""

from __future__ import annotations

import heapq
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .. import frames
from ..errors import UserInputError
from ..mission.log import INDEX
from .mcap_writer import PATH_EVERY_S, PATH_SPACING_S, step_rows, stride_for
from .run_data import RunData

MAP, BASE, BASE_EST = "map", "base_link", "base_link_estimate"
TOPICS = {  # topic -> ROS 2 message type
    "/odometry": "nav_msgs/msg/Odometry",
    "/vehicle/pose": "geometry_msgs/msg/PoseStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/navigation/odometry": "nav_msgs/msg/Odometry",
    "/plan/path": "nav_msgs/msg/Path",
    "/flown_path": "nav_msgs/msg/Path",
    "/scene/markers": "visualization_msgs/msg/MarkerArray",
    "/plan/tree": "visualization_msgs/msg/MarkerArray",
    "/imu": "sensor_msgs/msg/Imu",
    "/dvl": "geometry_msgs/msg/TwistWithCovarianceStamped",
}
Item = tuple[int, str, Any]  # (ns, topic, message)


class _Ros:
    """Message constructors over one rosbags typestore (ROS 2 Humble's definitions)."""

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.store = get_typestore(Stores.ROS2_HUMBLE)
        self.T = self.store.types

    def header(self, at: int, frame: str) -> Any:
        T = self.T
        stamp = T["builtin_interfaces/msg/Time"](
            sec=at // 1_000_000_000, nanosec=at % 1_000_000_000
        )
        return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def pose(self, p: list[float], q: list[float]) -> Any:
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
        )

    def vec(self, v: list[float]) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2])

    def odometry(
        self,
        at: int,
        child: str,
        pose: Any,
        lin: list[float],
        ang: list[float],
        pose_cov: np.ndarray,
    ) -> Any:
        T = self.T
        twist = T["geometry_msgs/msg/Twist"](linear=self.vec(lin), angular=self.vec(ang))
        return T["nav_msgs/msg/Odometry"](
            header=self.header(at, MAP),
            child_frame_id=child,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=pose_cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )

    def transform(self, at: int, child: str, p: list[float], q: list[float]) -> Any:
        T = self.T
        tr = T["geometry_msgs/msg/Transform"](
            translation=self.vec(p),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[1], y=q[2], z=q[3], w=q[0]),
        )
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(at, MAP), child_frame_id=child, transform=tr
        )

    def path(self, at: int, points_ned: np.ndarray) -> Any:
        T = self.T
        enu = frames.ned_to_enu(np.asarray(points_ned, float).reshape(-1, 3)).tolist()
        ident = [1.0, 0.0, 0.0, 0.0]
        poses = [
            T["geometry_msgs/msg/PoseStamped"](
                header=self.header(at, MAP), pose=self.pose(p, ident)
            )
            for p in enu
        ]
        return T["nav_msgs/msg/Path"](header=self.header(at, MAP), poses=poses)


def _vehicle(ros: _Ros, data: RunData, rows: np.ndarray) -> Iterator[Item]:
    """/odometry, /vehicle/pose and /tf (with the estimate's frame) for each written row."""
    log, c = data.log[rows], INDEX
    pos = frames.ned_to_enu(log[:, [c["x"], c["y"], c["z"]]]).tolist()
    quat = frames.quat_enu_flu_from_euler(
        log[:, c["phi"]], log[:, c["theta"]], log[:, c["psi"]]
    ).tolist()
    lin = frames.frd_to_flu(log[:, [c["u"], c["v"], c["w"]]]).tolist()
    ang = frames.frd_to_flu(log[:, [c["p"], c["q"], c["r"]]]).tolist()
    nav = (
        data.navigation
        if data.navigation is not None and len(data.navigation["t"]) == len(data.log)
        else None
    )
    if nav is not None:
        p_est = frames.ned_to_enu(nav["position_ned"][rows]).tolist()
        e = nav["euler"][rows]
        q_est = frames.quat_enu_flu_from_euler(e[:, 0], e[:, 1], e[:, 2]).tolist()
        v_est = frames.frd_to_flu(nav["velocity_body"][rows]).tolist()
        # The position block of the pose covariance, rotated into ENU (A C A^T).
        A = frames.ned_to_enu(np.eye(3)).T
        cov = A @ nav["position_cov"][rows] @ A.T
    T = ros.T
    zeros36 = np.zeros(36)
    for i, t in enumerate(log[:, c["t"]].tolist()):
        at = round(t * 1e9)
        pose = ros.pose(pos[i], quat[i])
        yield at, "/odometry", ros.odometry(at, BASE, pose, lin[i], ang[i], zeros36)
        ps = T["geometry_msgs/msg/PoseStamped"](header=ros.header(at, MAP), pose=pose)
        yield at, "/vehicle/pose", ps
        tfs = [ros.transform(at, BASE, pos[i], quat[i])]
        if nav is not None:
            tfs.append(ros.transform(at, BASE_EST, p_est[i], q_est[i]))
            pc = np.zeros((6, 6))
            pc[:3, :3] = cov[i]
            est = ros.pose(p_est[i], q_est[i])
            yield (
                at,
                "/navigation/odometry",
                ros.odometry(at, BASE_EST, est, v_est[i], [0.0, 0.0, 0.0], pc.ravel()),
            )
        yield at, "/tf", T["tf2_msgs/msg/TFMessage"](transforms=tfs)


def _paths(ros: _Ros, data: RunData) -> Iterator[Item]:
    """/flown_path every PATH_EVERY_S (each the whole path so far), the last at the end."""
    t, pts = data.column("t"), data.log[:, [INDEX["x"], INDEX["y"], INDEX["z"]]]
    spacing = max(1, round(PATH_SPACING_S / data.dt))
    every = max(1, round(PATH_EVERY_S / data.dt))
    for k in step_rows(len(t), every)[1:]:
        yield (
            round(float(t[k]) * 1e9),
            "/flown_path",
            ros.path(round(float(t[k]) * 1e9), np.vstack([pts[: k + 1 : spacing], pts[k]])),
        )


def _imu(ros: _Ros, rec: dict[str, np.ndarray]) -> Iterator[Item]:
    """sensor_msgs/Imu: the raw gyro and accelerometer (specific force) in FLU; no
    orientation (orientation_covariance[0] = -1, as the message says for none)."""
    T = ros.T
    gyro = frames.frd_to_flu(rec["imu_gyro_raw"]).tolist()
    acc = frames.frd_to_flu(rec["imu_accelerometer_raw"]).tolist()
    no_orientation = np.zeros(9)
    no_orientation[0] = -1.0
    q0 = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    for i, t in enumerate(rec["imu_t"].tolist()):
        at = round(t * 1e9)
        yield (
            at,
            "/imu",
            T["sensor_msgs/msg/Imu"](
                header=ros.header(at, BASE),
                orientation=q0,
                orientation_covariance=no_orientation,
                angular_velocity=ros.vec(gyro[i]),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=ros.vec(acc[i]),
                linear_acceleration_covariance=np.zeros(9),
            ),
        )


def _dvl(ros: _Ros, rec: dict[str, np.ndarray]) -> Iterator[Item]:
    """The DVL's bottom-lock velocity (FLU) as TwistWithCovarianceStamped, locked pings only."""
    T = ros.T
    vel = frames.frd_to_flu(rec["dvl_velocity"]).tolist()
    for i, (t, lock) in enumerate(
        zip(rec["dvl_t"].tolist(), rec["dvl_lock"].tolist(), strict=True)
    ):
        if not lock:
            continue
        at = round(t * 1e9)
        tw = T["geometry_msgs/msg/Twist"](linear=ros.vec(vel[i]), angular=ros.vec([0.0] * 3))
        yield (
            at,
            "/dvl",
            T["geometry_msgs/msg/TwistWithCovarianceStamped"](
                header=ros.header(at, BASE),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36)),
            ),
        )


def _static(ros: _Ros, data: RunData) -> Iterator[Item]:
    from .bag_markers import scene_markers, tree_markers

    at = round(float(data.log[0, INDEX["t"]]) * 1e9)
    yield at, "/plan/path", ros.path(at, data.waypoints)
    yield at, "/scene/markers", scene_markers(ros, at, data.scenario)
    yield at, "/plan/tree", tree_markers(ros, at, data.tree_nodes, data.tree_parents)


def write_bag(
    data: RunData, bag_dir: Path, rate_hz: float | None = None, force: bool = False
) -> dict[str, int]:
    """Write ``bag_dir`` (a ROS 2 bag directory: metadata.yaml and one .mcap); returns the
    message count of each topic. ``rate_hz`` None: every control step."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    _check_target(bag_dir, force)
    ros = _Ros()
    rows = step_rows(len(data.log), stride_for(rate_hz, data.dt))
    streams = [_static(ros, data), _vehicle(ros, data, rows), _paths(ros, data)]
    rec = data.sensors or {}
    if len(rec.get("imu_t", ())):
        streams.append(_imu(ros, rec))
    if len(rec.get("dvl_t", ())):
        streams.append(_dvl(ros, rec))
    bag_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=bag_dir.parent, prefix=f".{bag_dir.name}.", suffix=".tmp"))
    counts: dict[str, int] = {}
    try:
        staged = tmp / bag_dir.name  # rosbags names the .mcap after its directory
        with Writer(staged, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns: dict[str, Any] = {}
            for at, topic, msg in heapq.merge(*streams, key=lambda item: item[0]):
                if topic not in conns:
                    conns[topic] = writer.add_connection(topic, TOPICS[topic], typestore=ros.store)
                writer.write(conns[topic], at, ros.store.serialize_cdr(msg, TOPICS[topic]))
                counts[topic] = counts.get(topic, 0) + 1
        if bag_dir.exists():
            shutil.rmtree(bag_dir)
        staged.rename(bag_dir)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return counts


def _check_target(bag_dir: Path, force: bool) -> None:
    """Refuse an existing --out unless --force, and even then unless it holds only a bag."""
    if not bag_dir.exists():
        return
    if not bag_dir.is_dir():
        raise UserInputError(f"{bag_dir}: exists and is not a directory")
    names = [p.name for p in bag_dir.iterdir()]
    if names and not force:
        raise UserInputError(f"{bag_dir}: exists (use --force to replace the bag)")
    foreign = [n for n in names if n != "metadata.yaml" and not n.endswith((".mcap", ".db3"))]
    if foreign:
        raise UserInputError(f"{bag_dir}: holds {foreign[0]}, not only a bag: choose another --out")
