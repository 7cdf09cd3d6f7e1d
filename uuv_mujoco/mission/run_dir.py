"""Writing a mission's run directory, and reading one back for replay."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..outputs import csv_text, write_atomic, write_json, write_npz
from .log import FIN_COLUMNS, MissionLog
from .result import MissionResult
from .routing import RoutePlan

if TYPE_CHECKING:
    from ..scenario import Scenario

TRAJECTORY_CSV_COLUMNS = tuple(
    "t,x,y,z,theta,psi,u,v,w,q,r,tau1,tau5,tau6,psi_d,theta_d,waypoint,phi,p,cross_track".split(",")
)


def trajectory_csv(log: MissionLog) -> str:
    """The text of ``trajectory.csv``: floats in repr precision, so runs compare byte for byte;
    on fins the log's ``FIN_COLUMNS`` follow (the commanded and the actual fins and rpm)."""
    names = TRAJECTORY_CSV_COLUMNS + tuple(c for c in FIN_COLUMNS if c in log.index)
    return csv_text(names, log.data[:, [log.index[c] for c in names]])


def write_plan(out: Path, plan: RoutePlan) -> None:
    write_json(out / "plan.json", plan.to_json())


def write_scenario_files(out: Path, scenario: Scenario) -> list[Path]:
    """``scenario.toml``, the resolved scenario (loading it flies this run again), and
    ``input.toml``, the file as given."""
    from ..scenario.document import toml_text

    written = []
    doc = scenario.resolved_document()
    if doc is not None:
        header = (
            f"The resolved scenario of this run ({scenario.label}, seed {scenario.seed}, "
            f"controller {scenario.controller.type});\nuuv-sim run on this file flies it again. "
            "The input as given is input.toml."
        )
        write_atomic(out / "scenario.toml", toml_text(doc, header))
        written.append(out / "scenario.toml")
    if scenario.source is not None:
        write_atomic(out / "input.toml", Path(scenario.source).read_bytes())
        written.append(out / "input.toml")
    return written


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
            **{name: data[:, i] for i, name in enumerate(result.log.columns)},
            tree_nodes=result.plan.tree_nodes,
            tree_parents=result.plan.tree_parents,
            waypoints=result.plan.waypoints,
        )
        written += [out / "trajectory.csv", out / "trajectory.npz"]
    if result.sensors is not None:
        write_npz(out / "sensors.npz", **result.sensors)
        written.append(out / "sensors.npz")
    if result.navigation is not None:
        write_npz(out / "navigation.npz", **result.navigation)
        written.append(out / "navigation.npz")
    if result.perception_map is not None:
        write_npz(out / "map.npz", **result.perception_map)
        written.append(out / "map.npz")
    events = [{"time": e.time, "kind": e.kind, **e.detail} for e in result.events]
    write_json(out / "events.json", events)
    write_json(
        out / "metrics.json",
        {"scenario": result.scenario.name, "seed": result.seed, **result.metrics},
    )
    written += [out / "events.json", out / "metrics.json"]
    written += write_scenario_files(out, result.scenario)
    written.append(export_scene(result.scenario, out))
    if plots and result.log is not None:
        from .plots import plot_mission

        written += plot_mission(
            out / "plots", result.scenario, result.plan.waypoints, result.log.data
        )
    return written
