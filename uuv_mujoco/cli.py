"""`uuv-sim`: the command line, a thin layer over the Python API.

Exit codes: 0 success; 1 the mission failed (contact, waypoint missed, time limit, no
plan); 2 bad input (a one-line message, no traceback, nothing written).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import NoReturn

from .errors import UserInputError, one_line

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _load(path: str | None, seed: int | None = None, controller: str | None = None):
    from .paths import default_scenario
    from .scenario import load_scenario

    sc = load_scenario(Path(path) if path else default_scenario())
    return sc.with_overrides(seed=seed, controller=controller)


def _out(args: argparse.Namespace, default: str) -> Path:
    from .outputs import prepare_out_dir

    out = Path(args.out or default)
    fresh = not out.exists()
    prepare_out_dir(out, args.force)
    if fresh:
        args.created_out = out  # removed again if the command then fails on bad input
    _mujoco_log(out)
    return out


def _mujoco_log(out: Path | None) -> None:
    """MuJoCo's own log file goes into the output directory, or nowhere."""
    import mujoco

    config = mujoco.MjLogConfig.get()
    config.logto_file = out is not None
    if out is not None:
        config.logfile = str(out.resolve() / "MUJOCO_LOG.TXT")
    mujoco.MjLogConfig.set(config)


def _warnings(quiet: bool) -> None:
    """Warnings are one line each, and none at all under --quiet."""
    import warnings

    import numpy as np

    if quiet:
        import mujoco

        warnings.simplefilter("ignore")
        np.seterr(all="ignore")
        config = mujoco.MjLogConfig.get()
        config.logto_console = False  # MuJoCo's own warnings still reach its log in --out
        mujoco.MjLogConfig.set(config)
        from .scenario import convex

        convex.set_progress(None)  # no decomposition progress lines either
        return

    def format_warning(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        line: str | None = None,
    ) -> str:
        return f"uuv-sim: warning: {one_line(message)}\n"

    warnings.formatwarning = format_warning  # type: ignore[assignment]


def _progress(quiet: bool):
    """A rich progress bar on a terminal; nothing otherwise."""
    if quiet or not sys.stderr.isatty():
        return None, None
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    bar = Progress(
        TextColumn("[bold]flying"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s"),
        TimeRemainingColumn(),
        transient=True,
    )
    task = bar.add_task("mission", total=1.0)

    def update(t: float, limit: float) -> None:
        bar.update(task, completed=t, total=limit)

    return bar, update


def cmd_run(args: argparse.Namespace) -> int:
    from .mission import run_mission
    from .mission.run_dir import write_run

    sc = _load(args.scenario, args.seed, args.controller)
    out = _out(args, f"runs/{sc.name}")
    bar, update = _progress(args.quiet)
    if bar is not None:
        bar.start()
    try:
        result = run_mission(sc, progress=update)
    finally:
        if bar is not None:
            bar.stop()
    write_run(out, result, plots=not args.no_plots)
    mcap_error = None
    if not args.no_mcap:
        from .export.cli import write_mcap_after_run

        try:
            write_mcap_after_run(out, result, args.mcap_rate, args.quiet)
        except UserInputError as exc:
            mcap_error = exc  # reported (exit 2) once the rest of the run is written
    if args.html:
        from .viewer import write_html_recording

        write_html_recording(result, sc, Path(args.html))
    if not args.quiet:
        _summary(result, out)
    if mcap_error is not None:
        raise mcap_error
    return EXIT_OK if result.success else EXIT_FAILED


def _summary(result, out: Path) -> None:
    from rich.console import Console
    from rich.table import Table

    m = result.metrics

    def num(key: str, fmt: str, unit: str = "") -> str:
        v = m.get(key)
        return "n/a" if v is None else f"{v:{fmt}}{unit}"

    table = Table(title=f"{result.scenario.name} (seed {result.seed})", show_header=False)
    plan = result.plan
    rows = [
        ("result", "SUCCESS" if result.success else f"FAILED: {m.get('failure')}"),
        (
            "plan",
            f"{plan.status.name}, {max(len(plan.waypoints) - 2, 0)} intermediate waypoints"
            + (f", {plan.cost:.1f} m" if len(plan.waypoints) else ""),
        ),
    ]
    if m.get("control_steps"):
        viol = m["clearance_violations"]
        rows += [
            ("waypoints reached", f"{len(m['waypoints_reached'])}/{m['waypoints_total']}"),
            ("goal closest approach", num("goal_miss_distance", ".2f", " m")),
            ("mission time", num("mission_time", ".1f", " s")),
            ("path flown", num("path_length_flown", ".1f", " m")),
            ("cross-track rms / max", f"{num('cross_track_rms', '.2f')} / "
             f"{num('cross_track_max', '.2f', ' m')}"),
            ("min clearance", num("min_clearance", ".2f", " m")
             + (f" ({viol['count']} steps inside an obstacle)" if viol["count"] else "")),
            ("contacts", str(m["contacts"])),
            ("torque saturation", f"{100 * m['torque_saturation_fraction']:.1f} % of steps"),
        ]  # fmt: skip
    rows += [("wall time", f"{m['wall_time_s']:.2f} s"), ("output", str(out))]
    for k, v in rows:
        table.add_row(k, v)
    Console().print(table)


def cmd_plan(args: argparse.Namespace) -> int:
    from .mission import plan_route
    from .mission.run_dir import write_plan

    sc = _load(args.scenario, args.seed)
    out = _out(args, f"runs/{sc.name}-plan")
    plan = plan_route(sc)
    write_plan(out, plan)
    if not args.quiet:
        print(
            f"{plan.status.name}: {len(plan.waypoints)} waypoints, cost {plan.cost:.2f} m "
            f"-> {out / 'plan.json'}"
        )
    return EXIT_OK if plan.status.name == "EXACT_SOLUTION" else EXIT_FAILED


def cmd_export(args: argparse.Namespace) -> int:
    from .scenario.scene import export_scene

    sc = _load(args.scenario)
    out = _out(args, f"runs/{sc.name}-scene")
    path = export_scene(sc, out)
    if not args.quiet:
        print(f"wrote {path}")
    return EXIT_OK


def cmd_open_loop(args: argparse.Namespace) -> int:
    from .outputs import write_csv
    from .vehicle import openloop, remus100

    if args.vehicle not in ("uuv", "remus100"):
        raise UserInputError(f"--vehicle must be uuv or remus100, not {args.vehicle!r}")
    if args.vehicle == "remus100":  # inputs t,rudder_deg,stern_deg,rpm; 6-DOF only
        times, inputs = remus100.read_inputs(Path(args.inputs))
        columns = remus100.TRAJECTORY_COLUMNS
    else:
        times, inputs = openloop.read_inputs(Path(args.inputs))
        columns = openloop.TRAJECTORY_COLUMNS
        if args.model == "reference" and args.dof != 5:
            raise UserInputError("--model reference is the paper's 5-DOF model: use --dof 5")
    out = _out(args, "runs/open-loop")
    if args.vehicle == "remus100":
        rows = remus100.run_inputs(times, inputs, model=args.model)
    else:
        rows = openloop.run_open_loop(times, inputs, model=args.model, dof=args.dof)
    write_csv(out / "trajectory.csv", columns, rows)
    if not args.quiet:
        print(f"{len(rows)} rows -> {out / 'trajectory.csv'}")
    return EXIT_OK


def cmd_step_response(args: argparse.Namespace) -> int:
    from .outputs import write_atomic, write_csv, write_json
    from .studies import controller_study as cs
    from .studies import step_response as sr
    from .studies.plots import plot_step_responses

    out = _out(args, "runs/step-response")
    if args.vehicle == "remus100":  # on fins, from its cruise speed
        from .studies.remus_study import write_study

        return write_study(out, args.surge_speed, args.quiet, not args.no_missions) and EXIT_OK
    result = cs.study(
        dof=args.dof, surge_speed=args.surge_speed, with_missions=not args.no_missions
    )
    rows = result.pop("rows")
    write_json(out / "metrics.json", result)
    write_atomic(out / "table.md", cs.table_markdown(result, args.dof, args.surge_speed))
    for name, r in rows.items():
        write_csv(out / f"trajectory_{name}.csv", sr.COLUMNS, r)
    plot_step_responses(out, rows, sr.COLUMNS)
    if not args.quiet:
        print((out / "table.md").read_text())
    return EXIT_OK


def cmd_tune_flc(args: argparse.Namespace) -> int:
    from .studies.tuning import tune_flc

    out = Path(args.out)
    if out.exists() and not args.force:
        raise UserInputError(f"{out}: exists (use --force to overwrite)")
    tune_flc(
        out,
        maxiter=args.maxiter,
        popsize=args.popsize,
        seed=args.seed,
        quiet=args.quiet,
        dof=args.dof,
    )
    return EXIT_OK


def cmd_bench(args: argparse.Namespace) -> int:
    from .studies.bench import full_bench

    devices = list(dict.fromkeys(args.device or ()))
    if devices:  # the gpu extra, checked before minutes of benchmarking
        from .vehicle.warp_batch import require_warp

        require_warp(quiet=True)
    figures = full_bench(quick=args.quick)
    if devices:
        from .studies.bench_warp import warp_bench

        figures["warp"] = warp_bench(devices, rounds=1 if args.quick else 3,
                                     min_round_s=0.5 if args.quick else 2.0)  # fmt: skip
    text = json.dumps(figures, indent=2)
    print(text)
    if args.json:
        from .outputs import write_atomic

        write_atomic(Path(args.json), text + "\n")
    return EXIT_OK


def cmd_view(args: argparse.Namespace) -> int:
    from .paths import default_scenario
    from .viewer import serve

    target = Path(args.target) if args.target else default_scenario()
    if not target.exists():
        raise UserInputError(f"{target}: no such scenario file or run directory")
    if args.foxglove or args.foxglove_only:
        from .export.cli import view_with_foxglove

        view_with_foxglove(target, args.host, args.port, args.foxglove_port,
                           viser=not args.foxglove_only)  # fmt: skip
        return EXIT_OK
    serve(target, host=args.host, port=args.port)
    return EXIT_OK


class _Parser(argparse.ArgumentParser):
    """argparse whose errors are one line (argparse prints its usage block otherwise)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {' '.join(message.split())}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="uuv-sim", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp: argparse.ArgumentParser, out: bool = True) -> None:
        if out:
            sp.add_argument("--out", help="output directory")
            sp.add_argument("--force", action="store_true", help="write into a non-empty --out")
        sp.add_argument("--quiet", action="store_true", help="print nothing on success")

    r = sub.add_parser("run", help="plan and fly a mission (default: the paper's)")
    r.add_argument("scenario", nargs="?", help="scenario TOML (default: bundled paper_mission)")
    r.add_argument("--seed", type=int, help="planner seed (overrides the scenario's)")
    r.add_argument("--controller", choices=("flc", "pd"))
    r.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    r.add_argument("--html", help="also write a self-contained HTML recording")
    from .export.cli import DEFAULT_MCAP_RATE, rate_type

    r.add_argument("--no-mcap", action="store_true", help="skip run.mcap (for Foxglove)")
    r.add_argument("--mcap-rate", type=rate_type, default=DEFAULT_MCAP_RATE,
                   help=f"Hz of run.mcap's per-step topics ({DEFAULT_MCAP_RATE:g})")  # fmt: skip
    common(r)
    r.set_defaults(fn=cmd_run)

    pl = sub.add_parser("plan", help="plan only: writes plan.json")
    pl.add_argument("scenario")
    pl.add_argument("--seed", type=int)
    common(pl)
    pl.set_defaults(fn=cmd_plan)

    ex = sub.add_parser("export", help="write a standalone MJCF of a scenario")
    ex.add_argument("scenario")
    common(ex)
    ex.set_defaults(fn=cmd_export)

    ol = sub.add_parser("open-loop", help="run recorded inputs open loop (see --vehicle)")
    ol.add_argument("inputs")
    # Checked in cmd_open_loop, not by choices=, so a bad name is a one-line error.
    ol.add_argument("--vehicle", default="uuv", help="uuv (t,tau1,tau5,tau6; the default) or "
                    "remus100 (t,rudder_deg,stern_deg,rpm; 6-DOF)")  # fmt: skip
    ol.add_argument("--model", choices=("mujoco", "reference"), default="mujoco")
    ol.add_argument("--dof", type=int, choices=(5, 6), default=5)
    common(ol)
    ol.set_defaults(fn=cmd_open_loop)

    st = sub.add_parser("step-response", help="the paper's FLC vs PD step response (Table 2)")
    st.add_argument("--dof", type=int, choices=(5, 6), default=5)
    st.add_argument("--surge-speed", type=float, default=0.0, help="m/s; 0 = off (remus: 2)")
    st.add_argument("--vehicle", choices=("uuv", "remus100"), default="uuv",
                    help="remus100: FLC, paper PD, tuned PD on fins")  # fmt: skip
    st.add_argument("--no-missions", action="store_true", help="skip the bundled missions")
    common(st)
    st.set_defaults(fn=cmd_step_response)

    tf = sub.add_parser("tune-flc", help="search the FLC input scaling on the MuJoCo vehicle")
    tf.add_argument("--out", default="flc_tuned.json", help="parameter file to write")
    tf.add_argument("--force", action="store_true")
    tf.add_argument("--maxiter", type=int, default=20)
    tf.add_argument("--popsize", type=int, default=8)
    tf.add_argument("--seed", type=int, default=0)
    tf.add_argument("--dof", type=int, choices=(5, 6), default=5)
    tf.add_argument("--quiet", action="store_true")
    tf.set_defaults(fn=cmd_tune_flc)

    b = sub.add_parser("bench", help="throughput figures, side by side in one run")
    b.add_argument("--json", help="also write the figures to this file")
    b.add_argument("--quick", action="store_true", help="shorter runs (less precise)")
    b.add_argument("--device", action="append", choices=("cpu", "cuda"),
                   help="also MJWarp on this device (repeatable; needs the gpu extra)")  # fmt: skip
    b.set_defaults(fn=cmd_bench)

    v = sub.add_parser("view", help="the browser viewer (viser)")
    v.add_argument("target", nargs="?", help="scenario TOML or run directory")
    v.add_argument("--host", default="127.0.0.1")
    v.add_argument("--port", type=int, default=8080)
    v.add_argument("--foxglove", action="store_true",
                   help="also serve the mission over Foxglove's WebSocket protocol")  # fmt: skip
    v.add_argument("--foxglove-port", type=int, default=8765)
    v.add_argument("--foxglove-only", action="store_true",
                   help="Foxglove's WebSocket server instead of the viser page")  # fmt: skip
    v.set_defaults(fn=cmd_view)
    for area in ("campaigns.cli", "envs.cli", "studies.nav_cli", "export.cli"):
        _add_area_commands(sub, area)
    return p


def _add_area_commands(sub: argparse._SubParsersAction, area: str) -> None:
    """Subcommands an area defines itself (``add_commands(sub)``): sweep, tune, env-eval.

    Their heavy dependencies (ray, gymnasium) are imported only when a command runs.
    """
    import importlib

    try:
        module = importlib.import_module(f".{area}", __package__)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.startswith(__package__ or "uuv_mujoco"):
            return  # the area is not there
        raise
    module.add_commands(sub)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    _warnings(getattr(args, "quiet", False))
    from .scenario import ScenarioError

    try:
        _mujoco_log(None)
        return args.fn(args)
    except (UserInputError, ScenarioError) as exc:
        _remove_if_fresh(getattr(args, "created_out", None))
        print(f"uuv-sim: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("uuv-sim: interrupted", file=sys.stderr)
        return 130


def _remove_if_fresh(out: Path | None) -> None:
    """Nothing written on bad input: drop an output directory this command created."""
    import shutil

    from .outputs import RUN_MARKER

    if out is not None and out.is_dir():
        left = {p.name for p in out.iterdir()} - {RUN_MARKER, "MUJOCO_LOG.TXT"}
        if not left:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
