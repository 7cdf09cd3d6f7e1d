"""The live Foxglove server: the run's channels over Foxglove's WebSocket protocol, while the
mission flies (``uuv-sim view --foxglove``).

A thread polls the flight's latest ``Snapshot`` (the viewer's runner or replay; anything with
a ``snapshot`` attribute) and publishes the log rows added since the last poll through the
same ``Publisher`` as ``run.mcap``. It never touches the physics. No viewer import here: the
command line hands in the source.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from ..errors import UserInputError
from ..mission.log import INDEX
from ..scenario import Scenario
from .mcap_writer import DEFAULT_RATE_HZ, PATH_EVERY_S, PATH_SPACING_S, stride_for
from .topics import ns

POLL_HZ = 20.0
STATIC_EVERY_S = 2.0  # the scene and the plan again, so a client that joins late sees them
# The SDK's WebSocket subprotocol (the protocol formerly named foxglove.websocket.v1).
FOXGLOVE_SUBPROTOCOL = "foxglove.sdk.v1"
_ENDINGS = {
    "done": "mission done: the goal reached",
    "time_limit": "time limit reached",
    "diverged": "the simulation diverged",
    "left_workspace": "left the workspace",
}


class _Snapshots(Protocol):
    snapshot: Any  # viewer.runner.Snapshot


def check_port(host: str, port: int) -> None:
    """A UserInputError if ``host:port`` cannot be bound (the SDK would fail less clearly)."""
    if port == 0:
        return
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise UserInputError(f"cannot resolve host {host!r}: {exc.strerror}") from None
    fam, _, _, _, addr = infos[0]
    with socket.socket(fam, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            raise UserInputError(
                f"Foxglove port {port} on {host} is busy ({exc.strerror}); "
                "choose another with --foxglove-port"
            ) from None


class FoxgloveLive:
    """Serves ``source``'s flight on ``host:port`` until ``stop()``.

    ``scenario`` is the scenario flown (a callable for one that a replan may change).
    """

    def __init__(
        self,
        source: _Snapshots,
        scenario: Scenario | Callable[[], Scenario],
        host: str = "127.0.0.1",
        port: int = 8765,
        rate_hz: float | None = DEFAULT_RATE_HZ,
    ):
        import foxglove
        from foxglove.websocket import Capability

        from .topics import Publisher

        check_port(host, port)
        self._scenario = scenario if callable(scenario) else (lambda: scenario)
        sc = self._scenario()
        self.source = source
        self.stride = stride_for(rate_hz, float(sc.timing.control_dt))
        self.context = foxglove.Context()
        nav = sc.sensors is not None and sc.navigation.source != "truth"
        self.pub = Publisher(self.context, navigation=nav)
        try:
            self.server = foxglove.start_server(
                name="uuv-sim",
                host=host,
                port=port,
                context=self.context,
                capabilities=[Capability.Time],
            )
        except RuntimeError as exc:
            raise UserInputError(f"cannot start the Foxglove server: {exc}") from None
        self.host, self.port = host, int(self.server.port)
        self.published = 0  # per-step messages published (all rows of all polls)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="uuv-foxglove", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.pub.close()
        self.server.stop()

    def __enter__(self) -> FoxgloveLive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ---- the polling thread -----------------------------------------------------------------
    def _run(self) -> None:
        gen, done, last_static, next_path = -1, 0, -math.inf, 0.0
        status, contacts = "", 0
        while not self._stop.is_set():
            snap = self.source.snapshot
            try:
                if snap.generation != gen:  # a new flight (reset, replan): start over
                    gen, done, last_static, next_path = snap.generation, 0, -math.inf, 0.0
                    status, contacts = "", 0
                now = time.perf_counter()
                if snap.plan is not None and now - last_static >= STATIC_EVERY_S:
                    plan = snap.plan
                    self.pub.static(
                        self._scenario(), plan.waypoints, plan.tree_nodes, plan.tree_parents, snap.t
                    )
                    last_static = now
                if snap.rows < done:  # a replay sought backwards: go on from there
                    done = max(snap.rows - 1, 0)
                log = snap.log
                if log is not None and snap.rows > done:
                    self._rows(log, done, snap.rows, snap)
                    if snap.t >= next_path:
                        spacing = max(1, round(PATH_SPACING_S / self._dt()))
                        pts = log[: snap.rows, INDEX["x"] : INDEX["z"] + 1]
                        self.pub.flown_path(np.vstack([pts[::spacing], pts[-1]]), snap.t)
                        next_path = snap.t + PATH_EVERY_S
                    done = snap.rows
                for geom in snap.contacts[contacts:]:
                    self.pub.event({"time": snap.t, "kind": "contact", "geom": geom})
                contacts = len(snap.contacts)
                if snap.status != status and snap.status in _ENDINGS:
                    self.pub.verdict(
                        {
                            "success": snap.status == "done" and not contacts,
                            "failure": _ENDINGS[snap.status],
                            "contacts": contacts,
                        },
                        snap.t,
                    )
                status = snap.status
                self.server.broadcast_time(ns(snap.t))
            except Exception:  # a bad poll must not end the stream
                import traceback

                traceback.print_exc()
            self._stop.wait(1.0 / POLL_HZ)

    def _dt(self) -> float:
        return float(self._scenario().timing.control_dt)

    def _rows(self, log: np.ndarray, lo: int, hi: int, snap: Any) -> None:
        """Rows lo..hi-1 of the log: every stride-th, the newest always, waypoint switches."""
        idx = np.arange(lo, hi)
        keep = idx[(idx % self.stride == 0) | (idx == hi - 1)]
        plan = snap.plan
        wps = plan.waypoints if plan is not None else np.zeros((1, 3))
        self.pub.vehicle(log[keep], wps)
        self.published += len(keep)
        wp = log[max(lo - 1, 0) : hi, INDEX["waypoint"]]
        for k in np.nonzero(np.diff(wp) > 0)[0]:
            row = log[max(lo - 1, 0) + k + 1]
            for i in range(int(wp[k]), int(wp[k + 1])):
                self.pub.event(
                    {
                        "time": float(row[INDEX["t"]]),
                        "kind": "waypoint",
                        "index": i,
                        "miss_distance": math.nan,
                    }
                )
        nav = snap.nav
        if nav is not None and self.pub.estimate is not None:
            n = min(nav.n, hi)
            rows = keep[keep < n]
            if len(rows):
                self.pub.navigation(nav.log, rows, log[rows])
