"""Writing a mission's run directory, and reading one back for replay."""

from __future__ import annotations

from pathlib import Path

from ..outputs import csv_text, write_atomic, write_json, write_npz
from .log import COLUMNS, MissionLog
from .result import MissionResult
from .routing import RoutePlan

TRAJECTORY_CSV_COLUMNS = tuple(
    "t,x,y,z,theta,psi,u,v,w,q,r,tau1,tau5,tau6,psi_d,theta_d,waypoint,phi,p,cross_track".split(",")
)


def trajectory_csv(log: MissionLog) -> str:
    """The text of ``trajectory.csv``: floats in repr precision, so runs compare byte for byte."""
    cols = [COLUMNS.index(c) for c in TRAJECTORY_CSV_COLUMNS]
    return csv_text(TRAJECTORY_CSV_COLUMNS, log.data[:, cols])


def write_plan(out: Path, plan: RoutePlan) -> None:
    write_json(out / "plan.json", plan.to_json())


def write_run(out: Path, result: MissionResult, plots: bool = True) -> list[Path]:
    """Everything a run leaves behind; each file is written atomically."""
    from ..scenario.scene import export_scene

    written = []
    write_plan(out, result.plan)
    written.append(out / "plan.json")
    if result.log is not None:
        data = result.log.data
        write_atomic(out / "trajectory.csv", trajectory_csv(result.log))
        write_npz(
            out / "trajectory.npz",
            **{name: data[:, i] for i, name in enumerate(COLUMNS)},
            tree_nodes=result.plan.tree_nodes,
            tree_parents=result.plan.tree_parents,
            waypoints=result.plan.waypoints,
        )
        written += [out / "trajectory.csv", out / "trajectory.npz"]
    events = [{"time": e.time, "kind": e.kind, **e.detail} for e in result.events]
    write_json(out / "events.json", events)
    write_json(
        out / "metrics.json",
        {"scenario": result.scenario.name, "seed": result.seed, **result.metrics},
    )
    written += [out / "events.json", out / "metrics.json"]
    if result.scenario.source is not None:
        write_atomic(out / "scenario.toml", Path(result.scenario.source).read_bytes())
    written.append(export_scene(result.scenario, out))
    if plots and result.log is not None:
        from .plots import plot_mission

        written += plot_mission(
            out / "plots", result.scenario, result.plan.waypoints, result.log.data
        )
    return written
