"""One run's data for the exporters, from a fresh ``MissionResult`` or from a run directory.

The MCAP writer and the bag writer read only this, so a run exports the same whether it was
just flown or was saved by an older version (a run directory without ``run.mcap``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import UserInputError
from ..mission.log import COLUMNS, INDEX

if TYPE_CHECKING:
    from ..mission.result import MissionResult
    from ..scenario import Scenario


@dataclass
class RunData:
    scenario: Scenario
    log: np.ndarray  # (N, len(COLUMNS)), mission.log.COLUMNS order; NED, SI, radians
    waypoints: np.ndarray  # (M, 3) NED, the start first
    tree_nodes: np.ndarray  # (K, 3) NED
    tree_parents: np.ndarray  # (K,) int, -1 for a root
    events: list[dict[str, Any]] = field(default_factory=list)  # events.json's records
    metrics: dict[str, Any] = field(default_factory=dict)
    navigation: dict[str, np.ndarray] | None = None  # navigation.npz, row for row with log
    sensors: dict[str, np.ndarray] | None = None  # sensors.npz

    @property
    def dt(self) -> float:
        return float(self.scenario.timing.control_dt)

    def column(self, name: str) -> np.ndarray:
        return self.log[:, INDEX[name]]

    @classmethod
    def from_result(cls, result: MissionResult) -> RunData:
        if result.log is None:
            raise UserInputError("the mission has no log (no plan): nothing to export")
        plan = result.plan
        events = [{"time": e.time, "kind": e.kind, **e.detail} for e in result.events]
        metrics = {"scenario": result.scenario.name, "seed": result.seed, **result.metrics}
        return cls(
            result.scenario,
            np.asarray(result.log.data),
            np.asarray(plan.waypoints, float),
            np.asarray(plan.tree_nodes, float).reshape(-1, 3),
            np.asarray(plan.tree_parents, np.int64).reshape(-1),
            events,
            metrics,
            result.navigation,
            result.sensors,
        )

    @classmethod
    def from_run_dir(cls, run_dir: Path) -> RunData:
        """Read a run directory written by ``uuv-sim run``; bad input is a UserInputError."""
        if not run_dir.is_dir():
            raise UserInputError(f"{run_dir}: no such run directory")
        log, extra = _read_log(run_dir)
        plan = _json(run_dir / "plan.json", {})
        wps = plan.get("waypoints_ned") if isinstance(plan, dict) else None
        waypoints = np.asarray(wps if wps is not None else extra.get("waypoints", []), float)
        return cls(
            _read_scenario(run_dir),
            log,
            waypoints.reshape(-1, 3),
            np.asarray(extra.get("tree_nodes", np.zeros((0, 3))), float).reshape(-1, 3),
            np.asarray(extra.get("tree_parents", np.zeros(0)), np.int64).reshape(-1),
            list(_json(run_dir / "events.json", [])),
            dict(_json(run_dir / "metrics.json", {})),
            _npz(run_dir / "navigation.npz"),
            _npz(run_dir / "sensors.npz"),
        )


def _read_log(run_dir: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The log from trajectory.npz (every column), else trajectory.csv (its columns)."""
    cols = _npz(run_dir / "trajectory.npz")
    if cols is None:
        csv = run_dir / "trajectory.csv"
        if not csv.is_file():
            raise UserInputError(f"{run_dir}: no trajectory.npz or trajectory.csv (not a run?)")
        try:
            header = csv.open().readline().strip().split(",")
            table = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
        except (OSError, ValueError) as exc:
            raise UserInputError(f"{csv}: cannot read: {exc}") from None
        if table.shape[1] != len(header):
            raise UserInputError(f"{csv}: {table.shape[1]} values a row, {len(header)} names")
        cols = {name: table[:, i] for i, name in enumerate(header)}
    missing = [c for c in ("t", "x", "y", "z", "theta", "psi") if c not in cols]
    if missing:
        raise UserInputError(f"{run_dir}: the trajectory lacks column(s) {', '.join(missing)}")
    n = len(cols["t"])
    if n == 0:
        raise UserInputError(f"{run_dir}: the trajectory has no rows")
    log = np.zeros((n, len(COLUMNS)))
    for name, i in INDEX.items():
        if name in cols:
            log[:, i] = cols[name]
    extra = {k: cols[k] for k in ("tree_nodes", "tree_parents", "waypoints") if k in cols}
    return log, extra


def _read_scenario(run_dir: Path) -> Scenario:
    from ..scenario import ScenarioError, load_scenario

    path = run_dir / "scenario.toml"
    if not path.is_file():
        raise UserInputError(f"{run_dir}: no scenario.toml (the obstacles and the timing)")
    try:
        return load_scenario(path)
    except ScenarioError as exc:
        raise UserInputError(f"{path}: cannot load: {exc}") from None


def _json(path: Path, default: Any) -> Any:
    if not path.is_file():
        return default
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{path}: cannot read: {exc}") from None


def _npz(path: Path) -> dict[str, np.ndarray] | None:
    if not path.is_file():
        return None
    try:
        with np.load(path) as z:
            return {k: np.asarray(z[k]) for k in z.files}
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{path}: cannot read: {exc}") from None
