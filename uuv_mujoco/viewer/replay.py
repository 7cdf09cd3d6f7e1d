"""Replay of a saved run directory: the same ``Snapshot`` stream as a live run, from the log.

A run directory (``uuv-sim run --out DIR``) holds trajectory.npz (or trajectory.csv),
plan.json, metrics.json, events.json and a copy of the scenario (scenario.toml).
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import paths
from ..errors import UserInputError
from ..mission.log import COLUMNS, INDEX
from ..mission.routing import RoutePlan
from ..scenario import Scenario, ScenarioError, load_scenario
from .errors import ViewerError
from .nav_track import NavTrack, load_navigation
from .perception_track import ReplayPerception, load_perception
from .runner import SPEED_MAX, SPEED_MIN, RunnerStats, Snapshot


@dataclass
class SavedRun:
    scenario: Scenario
    log: np.ndarray  # (N, len(COLUMNS)) in log.COLUMNS order
    plan: RoutePlan
    metrics: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    navigation: NavTrack | None = None  # navigation.npz (+ sensors.npz's DVL), if written
    perception: ReplayPerception | None = None  # map.npz and the replans, if written


def _err(msg: str) -> UserInputError:
    return ViewerError(msg)


def _read_log(run_dir: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    npz_path, csv_path = run_dir / "trajectory.npz", run_dir / "trajectory.csv"
    extra: dict[str, np.ndarray] = {}
    if npz_path.is_file():
        with np.load(npz_path) as z:
            cols = {k: np.asarray(z[k], dtype=float) for k in z.files}
        extra = {k: cols[k] for k in ("tree_nodes", "tree_parents", "waypoints") if k in cols}
    elif csv_path.is_file():
        with csv_path.open() as f:
            header = f.readline().strip().split(",")
        arr = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
        cols = {name: arr[:, i] for i, name in enumerate(header)}
    else:
        raise _err(f"{run_dir}: no trajectory.npz or trajectory.csv (is this a run directory?)")
    needed = ("t", "x", "y", "z", "theta", "psi")
    missing = [c for c in needed if c not in cols]
    if missing:
        raise _err(f"{run_dir}: trajectory lacks column(s) {', '.join(missing)}")
    n = len(cols["t"])
    log = np.zeros((n, len(COLUMNS)))
    for name, i in INDEX.items():
        if name in cols:
            log[:, i] = cols[name]
    return log, extra


def _read_scenario(run_dir: Path, metrics: dict) -> Scenario:
    candidates = [run_dir / "scenario.toml"]
    if metrics.get("scenario"):
        candidates.append(paths.scenarios_dir() / f"{metrics['scenario']}.toml")
    errors = []
    for c in candidates:
        if c.is_file():
            try:
                return load_scenario(c)
            except ScenarioError as exc:  # e.g. mesh paths relative to the original file
                errors.append(str(exc))
    why = f": {errors[0]}" if errors else ""
    raise _err(f"{run_dir}: cannot load the run's scenario{why}")


def load_run(run_dir: Path) -> SavedRun:
    if not run_dir.is_dir():
        raise _err(f"{run_dir}: not a directory")
    metrics = _json(run_dir / "metrics.json", {})
    log, extra = _read_log(run_dir)
    plan_json = _json(run_dir / "plan.json", {})
    from planning import PlanStatus

    wps = np.asarray(plan_json.get("waypoints_ned", extra.get("waypoints", np.zeros((0, 3)))))
    wps = wps.reshape(-1, 3).astype(float)
    status = PlanStatus[plan_json.get("status", "EXACT_SOLUTION")]
    nodes = extra.get("tree_nodes", np.zeros((0, 3))).reshape(-1, 3)
    parents = extra.get("tree_parents", np.zeros(0)).astype(np.int64)
    plan = RoutePlan(
        status, wps, wps, float(plan_json.get("cost", 0.0) or 0.0), 0.0, nodes, parents,
        int(plan_json.get("iterations", 0)), 0, None, 0.0,
        str(plan_json.get("algorithm", "?")), int(plan_json.get("seed", 0)),
    )  # fmt: skip
    events = _json(run_dir / "events.json", [])
    scenario = _read_scenario(run_dir, metrics)
    nav = load_navigation(run_dir, scenario)
    perception = load_perception(run_dir, scenario, events)  # type: ignore[arg-type]
    return SavedRun(scenario, log, plan, metrics, events, nav, perception)


def _json(path: Path, default: object) -> object:
    if not path.is_file():
        return default
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise _err(f"{path}: cannot read: {exc}") from None


class ReplaySource:
    """Plays a saved log at the requested speed; ``seek`` jumps to a time (the slider)."""

    def __init__(self, run: SavedRun, speed: float = 10.0, playing: bool = False):
        self.run = run
        self.stats = RunnerStats()
        self.speed = float(np.clip(speed, SPEED_MIN, SPEED_MAX))
        self._playing = playing
        self._t = float(run.log[0, INDEX["t"]]) if len(run.log) else 0.0
        self._t0 = self._t
        self.duration = float(run.log[-1, INDEX["t"]]) if len(run.log) else 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._gen = 0
        self.snapshot = self._make_snapshot()

    @property
    def playing(self) -> bool:
        return self._playing

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="uuv-replay", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def toggle_playing(self) -> bool:
        with self._lock:
            if not self._playing and self._t >= self.duration:
                self._t = self._t0  # play from the start again
            self._playing = not self._playing
            return self._playing

    def set_playing(self, playing: bool) -> None:
        self._playing = playing

    def set_speed(self, speed: float) -> None:
        self.speed = float(np.clip(speed, SPEED_MIN, SPEED_MAX))

    def request_step(self, n: int = 1) -> None:
        with self._lock:
            self._playing = False
            self._t = min(self.duration, self._t + n * self._dt())

    def request_reset(self) -> None:
        with self._lock:
            self._t = self._t0

    def seek(self, t: float) -> None:
        with self._lock:
            self._t = float(np.clip(t, self._t0, self.duration))

    def _dt(self) -> float:
        t = self.run.log[:, INDEX["t"]]
        return float(t[1] - t[0]) if len(t) > 1 else 0.01

    def _run(self) -> None:
        last = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            with self._lock:
                if self._playing:
                    self._t = min(self.duration, self._t + (now - last) * self.speed)
                    if self._t >= self.duration:
                        self._playing = False
            last = now
            self.snapshot = self._make_snapshot()
            time.sleep(0.01)

    def _make_snapshot(self) -> Snapshot:
        log = self.run.log
        t = self._t
        k = int(np.searchsorted(log[:, INDEX["t"]], t, side="right")) if len(log) else 0
        k = max(1, k) if len(log) else 0
        row = log[k - 1] if k else np.zeros(len(COLUMNS))
        at_end = k >= len(log)
        status = self._final_status() if at_end else ("running" if self._playing else "paused")
        contacts = tuple(
            str(e.get("geom", "?"))
            for e in self.run.events
            if isinstance(e, dict) and e.get("kind") == "contact" and e.get("time", 0) <= t
        )
        pose = tuple(float(row[INDEX[c]]) for c in ("x", "y", "z", "phi", "theta", "psi"))
        return Snapshot(
            self._gen, float(row[INDEX["t"]]), pose, float(row[INDEX["u"]]),  # type: ignore[arg-type]
            int(row[INDEX["waypoint"]]), float(row[INDEX["cross_track"]]), k, log,
            self.run.plan, status, contacts, "replay", self.run.navigation,
            None if self.run.perception is None else self.run.perception.view(t),
        )  # fmt: skip

    def _final_status(self) -> str:
        kinds = [e.get("kind") for e in self.run.events if isinstance(e, dict)]
        for k in ("done", "time_limit", "diverged"):
            if k in kinds:
                return k
        m = self.run.metrics
        if m.get("success"):
            return "done"
        return "paused"
