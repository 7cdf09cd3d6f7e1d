"""The run's Foxglove channels on one ``foxglove.Context``: the MCAP file and the live server
publish through the same ``Publisher``, so they carry the same topics and messages.

Positions and attitudes are in ENU/FLU (the display frame ``world``); the JSON topics keep the
simulator's own NED/FRD numbers (``/vehicle/state`` is a ``trajectory.csv`` row, to the float).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np
from foxglove import Channel, Context
from foxglove.channels import (
    FrameTransformChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    FrameTransform,
    Log,
    LogLevel,
    Pose,
    PoseInFrame,
    Quaternion,
    Timestamp,
    Vector3,
)

from .. import frames
from ..mission.log import INDEX
from ..mission.run_dir import TRAJECTORY_CSV_COLUMNS
from ..scenario import Scenario
from . import foxglove_scene as fs
from . import json_topics as jt

_LEVELS = {
    "waypoint": LogLevel.Info,
    "done": LogLevel.Info,
    "contact": LogLevel.Warning,
    "time_limit": LogLevel.Error,
    "diverged": LogLevel.Error,
    "left_workspace": LogLevel.Error,
}


def ns(t: float) -> int:
    return round(float(t) * 1e9)


class Publisher:
    """The channels of one run. ``navigation`` adds the estimate's topics; ``sensors`` names
    the sensors whose topics exist (imu, dvl, depth, heading, fix)."""

    def __init__(self, context: Context, navigation: bool = False, sensors: Iterable[str] = ()):
        c = context
        self.tf = FrameTransformChannel("/tf", context=c)
        self.scene = SceneUpdateChannel("/scene", context=c)
        self.plan_path = SceneUpdateChannel("/plan/path", context=c)
        self.plan_tree = SceneUpdateChannel("/plan/tree", context=c)
        self.flown = SceneUpdateChannel("/flown_path", context=c)
        self.pose = PoseInFrameChannel("/vehicle/pose", context=c)
        self.state = Channel("/vehicle/state", context=c, schema=jt.STATE)
        self.guidance = Channel("/guidance", context=c, schema=jt.GUIDANCE)
        self.current = Channel("/current", context=c, schema=jt.CURRENT)
        self.events = LogChannel("/events", context=c)
        self.estimate = None
        if navigation:
            self.estimate = Channel("/navigation/estimate", context=c, schema=jt.ESTIMATE)
        self.sensors = {
            name: Channel(jt.SENSOR_TOPICS[name], context=c, schema=jt.sensor_schema(name))
            for name in sensors
            if name in jt.SENSOR_TOPICS
        }
        self._state_tmpl = jt.template(TRAJECTORY_CSV_COLUMNS)
        self._state_cols = [INDEX[k] for k in TRAJECTORY_CSV_COLUMNS]
        self._guid_tmpl = jt.template(jt.GUIDANCE_JSON)
        self._cur_tmpl = jt.template(jt.CURRENT_KEYS)
        self._est_tmpl = jt.template(jt.ESTIMATE_KEYS)

    def close(self) -> None:
        """Close every channel (a live server unadvertises them)."""
        for ch in (self.tf, self.scene, self.plan_path, self.plan_tree, self.flown, self.pose,
                   self.state, self.guidance, self.current, self.events, self.estimate,
                   *self.sensors.values()):  # fmt: skip
            if ch is not None:
                ch.close()

    # ---- once per run (or per plan) ---------------------------------------------------------
    def static(
        self,
        scenario: Scenario,
        waypoints: np.ndarray,
        nodes: np.ndarray,
        parents: np.ndarray,
        t: float = 0.0,
    ) -> None:
        """/scene, /plan/path, /plan/tree, and the fixed world -> ned transform."""
        at = ns(t)
        self.scene.log(fs.scene_update(scenario, t), log_time=at)
        self.plan_path.log(
            fs.plan_path_update(waypoints, scenario.guidance.acceptance_radius, t), log_time=at
        )
        self.plan_tree.log(fs.tree_update(nodes, parents, t), log_time=at)
        # The NED frame itself, so a panel can show the simulator's axes next to ENU's.
        w, x, y, z = frames.quat_from_matrix(frames.ned_to_enu(np.eye(3)).T)  # A itself
        self.tf.log(
            FrameTransform(
                timestamp=fs.timestamp(t),
                parent_frame_id=fs.WORLD,
                child_frame_id="ned",
                translation=Vector3(),
                rotation=Quaternion(x=x, y=y, z=z, w=w),
            ),
            log_time=at,
        )

    # ---- per control step -------------------------------------------------------------------
    def vehicle(self, rows: np.ndarray, waypoints: np.ndarray) -> None:
        """/tf (world -> hull), /vehicle/pose, /vehicle/state, /guidance, /current for each
        log row (mission.log.COLUMNS order)."""
        for _ in self.vehicle_blocks(rows, waypoints, [len(rows)]):
            pass

    def vehicle_blocks(
        self, rows: np.ndarray, waypoints: np.ndarray, ends: Iterable[int]
    ) -> Iterator[None]:
        """``vehicle`` in blocks: converts every row at once (numpy is slow on small arrays),
        then logs rows up to each of ``ends`` and yields, so other topics can interleave."""
        c = INDEX
        pos = frames.ned_to_enu(rows[:, [c["x"], c["y"], c["z"]]]).tolist()
        quat = frames.quat_enu_flu_from_euler(
            rows[:, c["phi"]], rows[:, c["theta"]], rows[:, c["psi"]]
        ).tolist()
        targets = np.asarray(waypoints, float).reshape(-1, 3)[1:]
        wp = np.clip(rows[:, c["waypoint"]].astype(int), 0, max(len(targets) - 1, 0))
        tgt = targets[wp] if len(targets) else np.zeros((len(rows), 3))
        cur = rows[:, [c["current_n"], c["current_e"], c["current_d"]]]
        state = jt.json_rows(self._state_tmpl, TRAJECTORY_CSV_COLUMNS, rows[:, self._state_cols])
        guid = jt.json_rows(
            self._guid_tmpl,
            jt.GUIDANCE_JSON,
            np.column_stack([rows[:, [c[k] for k in jt.GUIDANCE_KEYS]], wp, tgt]),
        )
        water = jt.json_rows(
            self._cur_tmpl, jt.CURRENT_KEYS, np.column_stack([cur, np.linalg.norm(cur, axis=1)])
        )
        world, hull = fs.WORLD, "hull"
        log_state, log_guid, log_cur = (
            self.state.base.log,
            self.guidance.base.log,
            self.current.base.log,
        )
        times = rows[:, c["t"]].tolist()
        lo = 0
        for hi in ends:
            for i in range(lo, hi):
                at = round(times[i] * 1e9)
                ts = Timestamp(at // 1_000_000_000, at % 1_000_000_000)
                (e, n, u), (qw, qx, qy, qz) = pos[i], quat[i]
                v3, q = Vector3(x=e, y=n, z=u), Quaternion(x=qx, y=qy, z=qz, w=qw)
                tf = FrameTransform(
                    timestamp=ts,
                    parent_frame_id=world,
                    child_frame_id=hull,
                    translation=v3,
                    rotation=q,
                )
                self.tf.log(tf, log_time=at)
                pose = PoseInFrame(
                    timestamp=ts, frame_id=world, pose=Pose(position=v3, orientation=q)
                )
                self.pose.log(pose, log_time=at)
                log_state(state[i], at)
                log_guid(guid[i], at)
                log_cur(water[i], at)
            lo = hi
            yield

    def flown_path(self, points_ned: np.ndarray, t: float) -> None:
        self.flown.log(fs.flown_path_update(points_ned, t), log_time=ns(t))

    def navigation(self, nav: dict[str, np.ndarray], rows: np.ndarray, truth: np.ndarray) -> None:
        """/tf (world -> hull_estimate) and /navigation/estimate for navigation.npz rows
        ``rows`` (indices), ``truth`` the log rows they pair with."""
        for _ in self.navigation_blocks(nav, rows, truth, [len(rows)]):
            pass

    def navigation_blocks(
        self,
        nav: dict[str, np.ndarray],
        rows: np.ndarray,
        truth: np.ndarray,
        ends: Iterable[int],
    ) -> Iterator[None]:
        """``navigation`` in blocks, as ``vehicle_blocks``."""
        if self.estimate is None:
            for _ in ends:
                yield
            return
        p, eul = nav["position_ned"][rows], nav["euler"][rows]
        enu = frames.ned_to_enu(p).tolist()
        quat = frames.quat_enu_flu_from_euler(eul[:, 0], eul[:, 1], eul[:, 2]).tolist()
        sd = np.sqrt(np.clip(np.diagonal(nav["position_cov"][rows], axis1=1, axis2=2), 0, None))
        err = p - truth[:, [INDEX["x"], INDEX["y"], INDEX["z"]]]
        table = np.column_stack(
            [
                nav["t"][rows],
                p,
                eul,
                nav["velocity_body"][rows],
                sd,
                err,
                np.linalg.norm(err, axis=1),
            ]
        )
        # dvl_lock as 0/1 in the numbers, then spelled as JSON's boolean
        table = np.column_stack([table, nav["dvl_lock"][rows].astype(float)])
        texts = jt.json_rows(self._est_tmpl, jt.ESTIMATE_KEYS, table)
        times, log_est = table[:, 0].tolist(), self.estimate.base.log
        lo = 0
        for hi in ends:
            for i in range(lo, hi):
                at, ts = ns(times[i]), fs.timestamp(times[i])
                (e, n, u), (qw, qx, qy, qz) = enu[i], quat[i]
                tf = FrameTransform(
                    timestamp=ts,
                    parent_frame_id=fs.WORLD,
                    child_frame_id="hull_estimate",
                    translation=Vector3(x=e, y=n, z=u),
                    rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
                )
                self.tf.log(tf, log_time=at)
                text = texts[i]  # the last field, dvl_lock, is 0 or 1: JSON wants a boolean
                head = text[: text.rindex(b":") + 1]
                log_est(head + (b"false}" if text.endswith(b":0}") else b"true}"), at)
            lo = hi
            yield

    def sensor(self, name: str, rec: dict[str, np.ndarray]) -> None:
        """Every sample of sensor ``name`` in ``rec`` (sensors.npz keys) on its topic."""
        channel = self.sensors.get(name)
        if channel is not None:
            for t, msg in jt.sensor_messages(name, rec):
                channel.log(msg, log_time=ns(t))

    # ---- events and the verdict -------------------------------------------------------------
    def event(self, ev: dict[str, Any]) -> None:
        kind = str(ev.get("kind", "?"))
        t = float(ev.get("time", 0.0))
        detail = {k: v for k, v in ev.items() if k not in ("time", "kind")}
        text = kind
        if kind == "waypoint":
            text = f"waypoint {int(detail['index']) + 1} reached"
            miss = float(detail.get("miss_distance", math.nan))
            if math.isfinite(miss):  # the live stream has no closest approach yet
                text += f" (closest approach {miss:.2f} m)"
        elif kind == "contact":
            text = f"contact with {detail.get('geom', '?')}"
        elif detail:
            text += ": " + ", ".join(f"{k} {v}" for k, v in detail.items())
        self.events.log(
            Log(
                timestamp=fs.timestamp(t),
                level=_LEVELS.get(kind, LogLevel.Info),
                message=text,
                name="mission",
            ),
            log_time=ns(t),
        )

    def verdict(self, metrics: dict[str, Any], t: float) -> None:
        self.events.log(
            Log(
                timestamp=fs.timestamp(t),
                level=LogLevel.Info if metrics.get("success") else LogLevel.Error,
                message=jt.verdict_text(metrics),
                name="verdict",
            ),
            log_time=ns(t),
        )
