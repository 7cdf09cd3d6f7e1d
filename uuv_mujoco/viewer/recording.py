"""A self-contained HTML recording of a mission (viser's scene serializer, no Python needed).

viser 1.1.1's ``StateSerializer.as_html()`` injects the zstd-compressed, base64 recording
into its single-file client build (``viser/client/build/index.html``, ~0.8 MB), which
plays the recording with its own timeline controls.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import viser

from ..mission.log import INDEX, MissionLog
from ..mission.routing import RoutePlan
from ..scenario import Scenario
from . import geometry
from .scene_nodes import MissionScene


def write_html_recording(
    result_or_log: object,
    scenario: Scenario,
    path: str | Path,
    plan: RoutePlan | None = None,
    speed: float = 10.0,
    fps: float = 20.0,
) -> Path:
    """Write ``path`` (HTML) that replays the flown log at ``speed`` × real time.

    ``result_or_log``: a ``MissionResult``, a ``MissionLog`` or a (N, len(COLUMNS)) array.
    The plan (waypoints, tree) comes from the result unless given.
    """
    log = getattr(result_or_log, "log", result_or_log)
    plan = plan if plan is not None else getattr(result_or_log, "plan", None)
    data = log.data if isinstance(log, MissionLog) else np.asarray(log, dtype=float)
    if data.ndim != 2 or len(data) == 0:
        raise ValueError("write_html_recording: the mission log is empty")
    out = Path(path)
    # The serializer needs a server; bind an ephemeral local port and drop it right after.
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        nodes = MissionScene(server.scene, scenario, geometry.vehicle_hull(scenario))
        nodes.set_plan(scenario, plan)
        centre, ext = geometry.workspace_box(scenario)
        span = float(max(ext[0], ext[1]))
        server.initial_camera.position = centre + np.array([-0.35, -0.55, 0.45]) * span
        server.initial_camera.look_at = centre
        ser = server.get_scene_serializer()
        t = data[:, INDEX["t"]]
        frame_dt = 1.0 / fps
        wps = plan.waypoints[1:] if plan is not None and len(plan.waypoints) else np.zeros((0, 3))
        # Frame k shows the state at sim time t0 + k * speed / fps.
        times = np.arange(t[0], t[-1] + 1e-9, speed * frame_dt)
        if times[-1] < t[-1]:
            times = np.append(times, t[-1])
        for tk in times:
            k = max(1, int(np.searchsorted(t, tk, side="right")))
            row = data[k - 1]
            pose = tuple(float(row[INDEX[c]]) for c in ("x", "y", "z", "phi", "theta", "psi"))
            pos = nodes.set_hull(pose)  # type: ignore[arg-type]
            nodes.update_trail(data[:k, INDEX["x"] : INDEX["z"] + 1])
            wi = int(row[INDEX["waypoint"]])
            nodes.set_los(pos, wps[min(wi, len(wps) - 1)] if len(wps) and k < len(data) else None)
            ser.insert_sleep(frame_dt)
        html = ser.as_html()
    finally:
        server.stop()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(html, encoding="utf-8")
    tmp.replace(out)
    return out
