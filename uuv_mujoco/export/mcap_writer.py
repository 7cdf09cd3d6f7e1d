"""``run.mcap``: a run as Foxglove's well-known schemas, written with the Foxglove SDK.

It is written after the flight from the logged arrays, so it cannot change the trajectory,
and in time order (one-second blocks) so Foxglove streams it without seeking. The per-step
topics go at ``rate_hz`` (the control rate divided by a whole number; the last row is always
written), the sensors at their own rates; see docs/export.md.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserInputError
from ..mission.log import INDEX
from ..outputs import write_atomic
from .run_data import RunData

if TYPE_CHECKING:
    from ..mission.result import MissionResult

MCAP_NAME = "run.mcap"
DEFAULT_RATE_HZ = 10.0
PATH_EVERY_S = 2.0  # /flown_path is republished this often (each message is the whole path)
PATH_SPACING_S = 1.0  # ... with a point this often along it


def stride_for(rate_hz: float | None, dt: float) -> int:
    """Control steps between two per-step messages: ``rate_hz`` None or 0 is every step."""
    if not rate_hz:
        return 1
    if rate_hz < 0:
        raise UserInputError(f"MCAP rate: must be > 0 Hz, got {rate_hz:g}")
    return max(1, round(1.0 / (rate_hz * dt)))


def step_rows(n: int, stride: int) -> np.ndarray:
    """The log rows written: every ``stride``-th from the first, and the last."""
    rows = np.arange(0, n, stride)
    return rows if not n or rows[-1] == n - 1 else np.append(rows, n - 1)


def mcap_bytes(data: RunData, rate_hz: float | None = DEFAULT_RATE_HZ) -> bytes:
    """The whole MCAP file of ``data`` in memory."""
    import foxglove
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions

    from .topics import Publisher

    log, n = data.log, len(data.log)
    stride = stride_for(rate_hz, data.dt)
    rows = step_rows(n, stride)
    sensors = [
        s
        for s in ("imu", "dvl", "depth", "heading", "fix")
        if data.sensors is not None and len(data.sensors.get(f"{s}_t", ()))
    ]
    nav = (
        data.navigation
        if data.navigation is not None and len(data.navigation.get("t", ())) == n
        else None
    )
    ctx = foxglove.Context()
    buf = io.BytesIO()
    # LZ4 chunks: a third of zstd's compression time for 1.5x the size (measured on the
    # paper mission, docs/export.md), and every MCAP reader has it.
    options = MCAPWriteOptions(compression=MCAPCompression.Lz4)
    writer = foxglove.open_mcap(buf, context=ctx, writer_options=options)
    pub = None
    try:
        writer.write_metadata("uuv_mujoco", _metadata(data, stride))
        pub = Publisher(ctx, navigation=nav is not None, sensors=sensors)
        t = log[:, INDEX["t"]]
        pub.static(data.scenario, data.waypoints, data.tree_nodes, data.tree_parents, t[0])
        spacing = max(1, round(PATH_SPACING_S / data.dt))
        path_pts = log[:, [INDEX["x"], INDEX["y"], INDEX["z"]]]
        events = sorted(data.events, key=lambda e: float(e.get("time", 0.0)))
        # Blocks of PATH_EVERY_S: block k holds the rows with t < edges[k] (the last: all).
        edges = [*np.arange(t[0] + PATH_EVERY_S, t[-1], PATH_EVERY_S).tolist(), np.inf]
        ends = np.searchsorted(t[rows], edges, side="left").tolist()
        vehicle = pub.vehicle_blocks(log[rows], data.waypoints, ends)
        estimate = None
        if nav is not None:
            estimate = pub.navigation_blocks(nav, rows, log[rows], ends)
        sensor_t = {s: np.asarray(data.sensors[f"{s}_t"]) for s in sensors} if sensors else {}
        lo_t, ev = -np.inf, 0
        for edge, end in zip(edges, ends, strict=True):
            next(vehicle)
            if estimate is not None:
                next(estimate)
            for s, st in sensor_t.items():
                a, b = np.searchsorted(st, [lo_t, edge], side="left")
                pub.sensor(s, _slice(data.sensors, s, int(a), int(b)))  # type: ignore[arg-type]
            while ev < len(events) and float(events[ev].get("time", 0.0)) < edge:
                pub.event(events[ev])
                ev += 1
            if end:
                last = int(rows[end - 1])
                pub.flown_path(
                    np.vstack([path_pts[: last + 1 : spacing], path_pts[last]]), float(t[last])
                )
            lo_t = edge
        pub.verdict(data.metrics, float(t[-1]))
    finally:
        if pub is not None:
            pub.close()
        writer.close()
    return buf.getvalue()


def _slice(rec: dict[str, np.ndarray], name: str, a: int, b: int) -> dict[str, np.ndarray]:
    """The records of one sensor, samples a..b."""
    return {k: v[a:b] for k, v in rec.items() if k.startswith(f"{name}_") or k == name}


def _metadata(data: RunData, stride: int) -> dict[str, str]:
    return {
        "scenario": str(data.scenario.name),
        "seed": str(data.metrics.get("seed", data.scenario.seed)),
        "control_dt_s": repr(data.dt),
        "vehicle_rate_hz": repr(1.0 / (stride * data.dt)),
        "world_frame": "world: ENU (x east, y north, z up), origin at the NED origin; "
        "hull: FLU (x forward, y left, z up); JSON topics keep NED/FRD",
        "time": "simulation time (ns from t = 0)",
    }


def write_run_mcap(
    out: Path, run: MissionResult | RunData, rate_hz: float | None = DEFAULT_RATE_HZ
) -> Path:
    """Write ``out/run.mcap`` atomically. Raises ImportError without foxglove-sdk, OSError
    when the file cannot be written."""
    data = run if isinstance(run, RunData) else RunData.from_result(run)
    path = out / MCAP_NAME
    write_atomic(path, mcap_bytes(data, rate_hz))
    return path
