"""Perception as the viewer sees it, without viser (so it is unit-testable).

A ``PerceptionView`` is one immutable copy of what a flight's ``PerceptionLoop`` knows: the
latest sonar returns, the occupied obstacle cells of its map and every replanned path, all
in the viewer's z-up world. Live, ``LivePerception.view`` is called by the simulation thread
(in ``SimRunner._make_snapshot``), so nothing is read while a ping updates the map; the
cells are copied at most every ``CELLS_PERIOD_S`` of wall time (``argwhere`` over a 1.2 M
cell grid costs a millisecond or two, and the browser needs no more). In replay,
``ReplayPerception`` serves map.npz's cells (the map at the end of the run: it keeps no
history) and the paths of events.json's replan events up to the shown time; the sonar's
returns are not saved, so a replay has none. The fan's outline is geometry at a pose
(``fan_outline``); every NED -> viewer conversion goes through ``uuv_mujoco.frames``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import frames, paths
from .errors import ViewerError

if TYPE_CHECKING:
    import mujoco

    from ..mission.flight import Flight
    from ..perception.config import SonarConfig
    from ..perception.replanning import PerceptionLoop
    from ..scenario import Scenario

CELLS_PERIOD_S = 0.5  # wall time between two copies of the map's cells (live)
ARC_POINTS = 17  # points along each curved edge of the fan's outline
_EMPTY = np.zeros((0, 3), np.float32)


@dataclass(frozen=True)
class SonarFan:
    """The fan's geometry on the hull: site (body FRD), site -> body rotation, fields of
    view and the maximum range."""

    r_site: np.ndarray
    R_site: np.ndarray
    fov_h_deg: float
    fov_v_deg: float
    max_range: float


@dataclass(frozen=True)
class PerceptionView:
    """One consistent copy of the perception state (viewer world, float32)."""

    scans: int  # pings so far (-1 in replay): the returns' version
    returns: np.ndarray  # (n, 3) the latest ping's returns (no-return beams dropped)
    cells: np.ndarray  # (m, 3) centres of the occupied obstacle cells
    cells_version: int  # bumps whenever ``cells`` is a new copy
    resolution: float  # m, the cells' edge
    paths: tuple[np.ndarray, ...]  # (k, 3) polyline of each replan found so far, oldest first
    fan: SonarFan | None


def sonar_fan(model: mujoco.MjModel, config: SonarConfig) -> SonarFan | None:
    """The fan of ``config`` on the model's ``sonar`` site; None without the site."""
    import mujoco

    from ..sensors.dvl import site_frame_body

    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "sonar")
    if site < 0:
        return None
    r, R = site_frame_body(model, site)
    return SonarFan(np.array(r), np.array(R), config.fov_h_deg, config.fov_v_deg, config.range[1])


def _direction(az: np.ndarray, el: np.ndarray) -> np.ndarray:
    """Beam directions in the site frame (FRD), the convention of ``perception.sonar``."""
    return np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)])


def fan_outline(pose: tuple[float, ...], fan: SonarFan, n_arc: int = ARC_POINTS) -> np.ndarray:
    """The fan's outline at hull pose (x, y, z NED, phi, theta, psi) as viewer segments
    (4 + 4 (n_arc - 1), 2, 3): the four edge beams from the site to the maximum range, and the
    far boundary (top, bottom, port and starboard arcs) at the maximum range."""
    x, y, z, phi, theta, psi = (float(v) for v in pose[:6])
    R = frames.rotation_ned_from_euler(phi, theta, psi)
    site = np.array([x, y, z]) + R @ fan.r_site
    ha, he = math.radians(fan.fov_h_deg) / 2, math.radians(fan.fov_v_deg) / 2
    s = np.linspace(-1.0, 1.0, n_arc)
    corners = _direction(np.array([-ha, ha, ha, -ha]), np.array([he, he, -he, -he]))
    arcs = [
        _direction(ha * s, np.full(n_arc, he)),  # top
        _direction(ha * s, np.full(n_arc, -he)),  # bottom
        _direction(np.full(n_arc, -ha), he * s),  # port
        _direction(np.full(n_arc, ha), he * s),  # starboard
    ]
    to_ned = (R @ fan.R_site).T  # row vectors: site frame -> NED
    far = [site + fan.max_range * (a @ to_ned) for a in arcs]
    seg = [np.stack([np.broadcast_to(site, (4, 3)), site + fan.max_range * (corners @ to_ned)], 1)]
    seg += [np.stack([f[:-1], f[1:]], axis=1) for f in far]
    return frames.ned_positions_to_viewer(np.concatenate(seg)).astype(np.float32)


def to_viewer(points_ned: np.ndarray) -> np.ndarray:
    """NED points (n, 3), rows with a NaN dropped, as viewer float32."""
    p = np.asarray(points_ned, dtype=float).reshape(-1, 3)
    p = p[~np.isnan(p).any(axis=1)]
    return frames.ned_positions_to_viewer(p).astype(np.float32)


def _event_paths(events: list[Any], t_max: float = math.inf) -> list[np.ndarray]:
    """The NED paths of the replan events (MissionEvent or events.json dicts) up to t_max."""
    out = []
    for e in events:
        kind, t, detail = (
            (e.get("kind"), e.get("time", 0.0), e) if isinstance(e, dict)
            else (e.kind, e.time, e.detail)
        )  # fmt: skip
        path = detail.get("path") if isinstance(detail, dict) else None
        if kind == "replan" and path is not None and float(t) <= t_max + 1e-9:
            out.append(np.asarray(path, dtype=float).reshape(-1, 3))
    return out


class LivePerception:
    """Copies a live flight's perception; call ``view`` on the simulation thread only."""

    def __init__(self, loop: PerceptionLoop, cells_period_s: float = CELLS_PERIOD_S):
        self.loop = loop
        self.cells_period_s = cells_period_s
        self.fan = sonar_fan(loop.sonar.model, loop.config.sonar)
        self._scans = -1
        self._returns = _EMPTY
        self._cells, self._cells_version, self._cells_scans = _EMPTY, 0, -1
        self._cells_wall = -math.inf
        self._paths: tuple[np.ndarray, ...] = ()
        self._n_events = 0
        self._view: PerceptionView | None = None

    def view(self, flight: Flight) -> PerceptionView:
        loop, changed = self.loop, False
        if loop.n_scans != self._scans and loop.last_scan is not None:
            self._scans = loop.n_scans
            self._returns = to_viewer(loop.last_scan[1])
            changed = True
        now = time.perf_counter()
        stale = self._cells_scans != loop.n_scans
        if stale and (flight.finished or now - self._cells_wall >= self.cells_period_s):
            self._cells = to_viewer(loop.grid.occupied_centres())
            self._cells_version += 1
            self._cells_scans, self._cells_wall, changed = loop.n_scans, now, True
        if len(flight.events) != self._n_events:  # only the new events are read
            new = _event_paths(flight.events[self._n_events :])
            self._n_events = len(flight.events)
            if new:
                self._paths += tuple(to_viewer(p) for p in new)
                changed = True
        if changed or self._view is None:
            self._view = PerceptionView(
                self._scans, self._returns, self._cells, self._cells_version,
                loop.grid.resolution, self._paths, self.fan,
            )  # fmt: skip
        return self._view


class ReplayPerception:
    """A saved run's perception: map.npz's cells and events.json's replanned paths."""

    def __init__(self, fan: SonarFan | None, cells_ned: np.ndarray, resolution: float,
                 events: list[Any]):  # fmt: skip
        self.fan = fan
        self.cells = to_viewer(cells_ned)
        self.resolution = float(resolution)
        self._times = [
            float(e.get("time", 0.0)) for e in events
            if isinstance(e, dict) and e.get("kind") == "replan" and e.get("path") is not None
        ]  # fmt: skip
        self._paths = tuple(to_viewer(p) for p in _event_paths(events))
        self._views: dict[int, PerceptionView] = {}

    def view(self, t: float) -> PerceptionView:
        k = int(np.searchsorted(np.asarray(self._times), t + 1e-9, side="right"))
        if k not in self._views:  # one object per count, so the nodes see what changed
            self._views[k] = PerceptionView(
                -1, _EMPTY, self.cells, 1, self.resolution, self._paths[:k], self.fan
            )
        return self._views[k]


def load_perception(
    run_dir: Path, scenario: Scenario, events: list[Any]
) -> ReplayPerception | None:
    """The perception of a run directory: None unless it has map.npz (a [perception] run)."""
    path = run_dir / "map.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            cells, res = np.asarray(z["occupied_centres"]), float(z["resolution"])
    except (OSError, ValueError, KeyError) as exc:
        raise ViewerError(f"{path}: cannot read: {exc}") from None
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(paths.uuv_xml()))
    return ReplayPerception(sonar_fan(model, scenario.perception.sonar), cells, res, events)


def live_perception(flight: Flight | None) -> LivePerception | None:
    loop = None if flight is None else flight.perception
    return None if loop is None else LivePerception(loop)
