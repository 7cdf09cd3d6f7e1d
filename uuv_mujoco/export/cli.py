"""The export commands: ``uuv-sim export-bag``, run.mcap after ``uuv-sim run``, and
``uuv-sim view --foxglove``. The Foxglove SDK and rosbags are imported only when used."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import UserInputError, one_line

if TYPE_CHECKING:
    from ..mission.result import MissionResult

INSTALL_HINT = "pip install 'uuv-mujoco[export]'"
DEFAULT_MCAP_RATE = 10.0  # mcap_writer.DEFAULT_RATE_HZ, without importing the SDK here


def rate_type(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0 Hz, got {text!r}")
    return value


def add_commands(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("export-bag", help="a run directory as a ROS 2 bag (MCAP storage)")
    b.add_argument("run_dir", help="a run directory written by uuv-sim run")
    b.add_argument("--out", required=True, help="the bag directory to write")
    b.add_argument("--force", action="store_true", help="replace a bag already at --out")
    b.add_argument("--rate", type=rate_type, help="Hz of the per-step topics (default: every step)")
    b.add_argument("--quiet", action="store_true", help="print nothing on success")
    b.set_defaults(fn=cmd_export_bag)


def cmd_export_bag(args: argparse.Namespace) -> int:
    from .run_data import RunData

    try:
        from .bag import write_bag
    except ImportError as exc:  # rosbags is in the export extra
        raise UserInputError(
            f"export-bag needs rosbags ({exc.name} is missing): {INSTALL_HINT}"
        ) from None
    data = RunData.from_run_dir(Path(args.run_dir))
    out = Path(args.out)
    try:
        counts = write_bag(data, out, rate_hz=args.rate, force=args.force)
    except OSError as exc:
        raise UserInputError(f"{out}: cannot write the bag: {exc.strerror or exc}") from None
    if not args.quiet:
        total = sum(counts.values())
        print(f"{total} messages on {len(counts)} topics -> {out}")
    return 0


def write_mcap_after_run(
    out: Path, result: MissionResult, rate_hz: float | None, quiet: bool
) -> None:
    """run.mcap for ``uuv-sim run``: a missing SDK is a note; a failed write a UserInputError
    (the rest of the run directory is already written)."""
    from .mcap_writer import MCAP_NAME

    try:
        import foxglove  # noqa: F401
    except ImportError:
        if not quiet:
            print(
                f"uuv-sim: note: {MCAP_NAME} skipped: foxglove-sdk is not installed "
                f"({INSTALL_HINT})",
                file=sys.stderr,
            )
        return
    if result.log is None:
        return  # no plan, no flight: nothing to show
    from .mcap_writer import write_run_mcap

    try:
        write_run_mcap(out, result, rate_hz=rate_hz)
    except OSError as exc:
        why = one_line(exc.strerror or exc)
        raise UserInputError(
            f"{out / MCAP_NAME}: cannot write: {why} (the rest of the run directory is written)"
        ) from None


def view_with_foxglove(
    target: Path, host: str, port: int, foxglove_port: int, viser: bool = True
) -> None:
    """The live mission (or replay) on a Foxglove WebSocket server, next to the viser page
    (``viser=False``: instead of it). The flight plays at once. Blocks until Ctrl-C."""
    try:
        import foxglove  # noqa: F401
    except ImportError:
        raise UserInputError(f"--foxglove needs foxglove-sdk: {INSTALL_HINT}") from None
    from .live import FoxgloveLive, check_port

    check_port(host, foxglove_port)  # before viser starts, so a busy port leaves nothing
    app: Any = None
    if viser:
        from ..viewer import serve

        app = serve(target, host=host, port=port, block=False)
        source = app.source
        scenario = (lambda: app.runner.scenario) if app.replay is None else app.scenario
    else:
        source, scenario = _headless_source(target)
    stop = app.stop if app is not None else source.stop
    try:
        source.set_playing(True)
        live = FoxgloveLive(source, scenario, host=host, port=foxglove_port)
    except BaseException:
        stop()
        raise
    print(f"uuv-sim Foxglove: {live.url}  (Foxglove: Open connection, Foxglove WebSocket)",
          flush=True)  # fmt: skip
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        live.stop()
        stop()


def _headless_source(target: Path) -> tuple[Any, Any]:
    """The viewer's runner (or replay) without its page: a thread that flies the mission."""
    from ..scenario import load_scenario
    from ..viewer.runner import SimRunner

    if target.is_dir():
        from ..viewer.replay import ReplaySource, load_run

        run = load_run(target)
        src = ReplaySource(run, speed=1.0)
        src.start()
        return src, run.scenario
    runner = SimRunner(load_scenario(target), speed=1.0)
    runner.start()
    return runner, (lambda: runner.scenario)
