"""The JSON topics' schemas and encodings (no Foxglove import: plain JSON and JSON Schema).

Numbers are written with ``%.17g``: 17 significant digits give back the same double, so a
``/vehicle/state`` message equals its ``trajectory.csv`` row to the float, and one C-level
format per message is several times faster than ``json.dumps`` (the MCAP's time budget).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..mission.run_dir import TRAJECTORY_CSV_COLUMNS

STATE_SCHEMA = "uuv_mujoco.VehicleState"
GUIDANCE_KEYS = ("psi_d", "theta_d", "cross_track", "cross_track_h", "cross_track_v")
GUIDANCE_JSON = (*GUIDANCE_KEYS, "waypoint", "target_north", "target_east", "target_down")
CURRENT_KEYS = ("north", "east", "down", "speed")
SENSOR_TOPICS = {
    "imu": "/sensors/imu",
    "dvl": "/sensors/dvl",
    "depth": "/sensors/depth",
    "heading": "/sensors/heading",
    "fix": "/sensors/fix",
}
ESTIMATE_KEYS = (
    "t",
    "x",
    "y",
    "z",
    "phi",
    "theta",
    "psi",
    "u",
    "v",
    "w",
    "sd_x",
    "sd_y",
    "sd_z",
    "error_x",
    "error_y",
    "error_z",
    "error",
    "dvl_lock",
)
NUM = {"type": "number"}
VEC = {"type": "object", "properties": {k: NUM for k in "xyz"}}


def schema(title: str, description: str, props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "title": title, "description": description, "properties": props}


STATE = schema(
    STATE_SCHEMA,
    "One trajectory.csv row: NED, SI, radians",
    {k: NUM for k in TRAJECTORY_CSV_COLUMNS},
)
GUIDANCE = schema(
    "uuv_mujoco.Guidance",
    "LOS demands (rad), cross-track errors (m), the active waypoint and its NED position (m)",
    {k: NUM for k in GUIDANCE_JSON} | {"waypoint": {"type": "integer"}},
)
CURRENT = schema(
    "uuv_mujoco.Current", "The water velocity at the hull, NED, m/s", {k: NUM for k in CURRENT_KEYS}
)
ESTIMATE = schema(
    "uuv_mujoco.NavigationEstimate",
    "The filter's estimate (NED, FRD), its 1-sigma position and its error against the truth (m)",
    {k: NUM for k in ESTIMATE_KEYS} | {"dvl_lock": {"type": "boolean"}},
)


def template(keys: Iterable[str]) -> str:
    """A JSON object's text with a ``%.17g`` per key."""
    return "{" + ",".join(f'"{k}":%.17g' for k in keys) + "}"


def json_rows(template: str, keys: tuple[str, ...], table: np.ndarray) -> list[bytes]:
    """One JSON object per row of ``table``; a nan or inf (not JSON) becomes null."""
    finite = np.isfinite(table).all(axis=1).tolist()
    out = []
    for ok, row in zip(finite, table.tolist(), strict=True):
        if ok:
            out.append((template % tuple(row)).encode())
        else:
            d = {k: v if math.isfinite(v) else None for k, v in zip(keys, row, strict=True)}
            out.append(json.dumps(d, separators=(",", ":")).encode())
    return out


def _vec(v: Iterable[float]) -> dict[str, float | None]:
    return {k: (float(x) if math.isfinite(x) else None) for k, x in zip("xyz", v, strict=True)}


def verdict_text(m: dict[str, Any]) -> str:
    head = "SUCCESS" if m.get("success") else f"FAILED: {m.get('failure')}"
    parts = [head]
    if m.get("waypoints_total") is not None:
        parts.append(f"{len(m.get('waypoints_reached') or [])}/{m['waypoints_total']} waypoints")
    for key, label, unit in (
        ("mission_time", "mission time", "s"),
        ("min_clearance", "min clearance", "m"),
    ):
        if isinstance(m.get(key), int | float):
            parts.append(f"{label} {m[key]:.2f} {unit}")
    parts.append(f"contacts {m.get('contacts', 0)}")
    return "; ".join(parts)


def sensor_schema(name: str) -> dict[str, Any]:
    props: dict[str, dict[str, Any]] = {
        "imu": {
            "delta_theta": VEC,
            "delta_v": VEC,
            "accelerometer": VEC,
            "gyro": VEC,
            "rate": VEC,
        },
        "dvl": {
            "velocity": VEC,
            "lock": {"type": "boolean"},
            "altitude": NUM,
            "ranges": {"type": "array", "items": NUM},
        },
        "depth": {"depth": NUM},
        "heading": {"heading": NUM},
        "fix": {"position_ned": VEC, "sd": VEC},
    }[name]
    desc = {
        "imu": "Increments (rad, m/s) and raw readings (rad/s, m/s^2), body FRD",
        "dvl": "Bottom-lock velocity (m/s, body FRD), beam ranges and altitude (m)",
        "depth": "Depth (m, positive down)",
        "heading": "AHRS heading (rad, from north)",
        "fix": "A position fix, NED (m), and its 1-sigma (m)",
    }[name]
    return schema(f"uuv_mujoco.sensors.{name}", desc, {"t": NUM, **props})


def sensor_messages(name: str, r: dict[str, np.ndarray]) -> Iterable[tuple[float, bytes]]:
    times = np.asarray(r.get(f"{name}_t", np.zeros(0)), float).tolist()
    if name == "imu":
        keys = ("delta_theta", "delta_v", "accelerometer", "gyro", "rate")
        src = (
            "imu_delta_theta",
            "imu_delta_v",
            "imu_accelerometer_raw",
            "imu_gyro_raw",
            "imu_rate",
        )
        vecs = [np.asarray(r[s], float).reshape(-1, 3).tolist() for s in src]
        for i, t in enumerate(times):
            yield (
                t,
                json.dumps(
                    {"t": t, **{k: _vec(v[i]) for k, v in zip(keys, vecs, strict=True)}}
                ).encode(),
            )
    elif name == "dvl":
        vel, lock = r["dvl_velocity"].tolist(), r["dvl_lock"].tolist()
        ranges, alt = r["dvl_ranges"].tolist(), r["dvl_altitude"].tolist()
        for i, t in enumerate(times):
            yield (
                t,
                json.dumps(
                    {
                        "t": t,
                        "velocity": _vec(vel[i]),
                        "lock": bool(lock[i]),
                        "ranges": [x if math.isfinite(x) else None for x in ranges[i]],
                        "altitude": alt[i] if math.isfinite(alt[i]) else None,
                    }
                ).encode(),
            )
    elif name in ("depth", "heading"):
        for t, v in zip(times, r[name].tolist(), strict=True):
            yield t, json.dumps({"t": t, name: v if math.isfinite(v) else None}).encode()
    elif name == "fix":
        pos, sd = r["fix_position"].tolist(), r["fix_sd"].tolist()
        for i, t in enumerate(times):
            yield t, json.dumps({"t": t, "position_ned": _vec(pos[i]), "sd": _vec(sd[i])}).encode()
