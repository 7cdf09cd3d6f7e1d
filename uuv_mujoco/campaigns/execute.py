"""Running a campaign's runs: one run, in-process or as Ray tasks, with a progress display.

``run_one`` never raises for a run: a mission that fails is status "failed", a run that
raises is status "error" with its message. Under Ray each run is a task (``max_retries=1``:
a worker that dies is retried once). At most ``workers`` tasks are in flight, so a sweep on
a shared cluster takes no more than it was given. Ray is imported only here, lazily.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import socket
import sys
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..mission import run_mission
from ..scenario import scenario_from_dict
from ..scenario.errors import one_line
from .spec import RunSpec

Record = dict[str, Any]
RunFn = Callable[[RunSpec, "RunOptions"], Record]


@dataclass(frozen=True)
class RunOptions:
    runs_dir: str | None = None  # keep = "runs": each run's directory goes under here
    plots: bool = False
    mujoco_log: str | None = None  # MuJoCo's own log file (on the node that has the path)


def _mujoco_log(path: str | None) -> None:
    import mujoco

    config = mujoco.MjLogConfig.get()
    config.logto_file = path is not None and Path(path).parent.is_dir()
    if config.logto_file:
        config.logfile = path
    mujoco.MjLogConfig.set(config)


def run_one(spec: RunSpec, opts: RunOptions) -> Record:
    """Load, fly and (keep = "runs") write one run; the record for the log."""
    t0 = time.perf_counter()
    rec: Record = {
        "key": spec.key,
        "scenario": spec.scenario,
        "axes": spec.axes,
        "replicate": spec.replicate,
        "seed": spec.seed,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    try:
        _mujoco_log(opts.mujoco_log)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the campaign check showed them once already
            sc = scenario_from_dict(spec.data, spec.base_dir, spec.scenario)
            result = run_mission(sc)
            if opts.runs_dir is not None:
                _write_run_dir(Path(opts.runs_dir), spec, result, opts.plots)
        rec |= {
            "status": "ok" if result.success else "failed",
            "error": None,
            "metrics": dict(result.metrics),
        }
    except Exception as exc:
        rec |= {
            "status": "error",
            "error": f"{type(exc).__name__}: {one_line(str(exc))}",
            "metrics": None,
        }
    rec["run_wall_time_s"] = time.perf_counter() - t0
    return rec


def _write_run_dir(runs_dir: Path, spec: RunSpec, result: Any, plots: bool) -> None:
    """The full run directory, made under a temporary name and renamed whole."""
    from ..mission.run_dir import write_run

    final = runs_dir / spec.key
    tmp = runs_dir / f".{spec.key}.{os.getpid()}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    write_run(tmp, result, plots=plots)  # its scenario.toml is the run's resolved scenario
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)


def error_record(spec: RunSpec, message: str) -> Record:
    return {
        "key": spec.key,
        "scenario": spec.scenario,
        "axes": spec.axes,
        "replicate": spec.replicate,
        "seed": spec.seed,
        "status": "error",
        "error": message,
        "metrics": None,
        "run_wall_time_s": None,
    }


def execute(
    specs: Sequence[RunSpec],
    opts: RunOptions,
    on_record: Callable[[Record], None],
    workers: int = 0,
    address: str | None = None,
    fn: RunFn = run_one,
    tick: Callable[[], None] | None = None,
    started: Callable[[], None] | None = None,
) -> None:
    """Run ``specs``; ``on_record`` gets each record as it finishes (in any order).

    ``started`` is called once the engine is up (after Ray's start-up), ``tick`` about
    twice a second while Ray tasks run.
    """
    if workers == 0 and address is None:
        if started is not None:
            started()
        for spec in specs:
            on_record(fn(spec, opts))
        return
    with ray_session(workers or None, address) as capacity:
        if started is not None:
            started()
        _ray_loop(specs, opts, on_record, capacity, fn, tick)


def _quiet_ray_env() -> None:
    # Ray reads these at start-up: no usage-stats notice, no log-deduplication banner.
    for k, v in (
        ("RAY_USAGE_STATS_ENABLED", "0"),
        ("RAY_DEDUP_LOGS", "0"),
    ):
        os.environ.setdefault(k, v)
    warnings.filterwarnings("ignore", module=r"ray(\.|$)")


@contextmanager
def ray_session(workers: int | None = None, address: str | None = None) -> Iterator[int]:
    """A Ray connection for the block; yields how many tasks may run at once.

    Without ``address`` this starts a local Ray with ``workers`` CPUs and stops it on exit
    (also on Ctrl-C). With ``address`` it joins a running cluster and only disconnects. An
    already initialised Ray (a caller's) is used as it is and left running.
    """
    import ray

    if ray.is_initialized():
        yield workers or int(ray.cluster_resources().get("CPU", 1))
        return
    _quiet_ray_env()
    kw: dict[str, Any] = {
        "include_dashboard": False,
        "log_to_driver": False,
        "logging_level": logging.ERROR,
        "configure_logging": True,
    }
    if address is None:
        # "local": always a new instance, never a cluster that `ray start` left on this machine.
        ray.init(address="local", num_cpus=workers or os.cpu_count() or 1, **kw)
    else:
        ray.init(address=address, **kw)
    try:
        yield workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    finally:
        ray.shutdown()


def _ray_loop(
    specs: Sequence[RunSpec],
    opts: RunOptions,
    on_record: Callable[[Record], None],
    capacity: int,
    fn: RunFn,
    tick: Callable[[], None] | None,
) -> None:
    ray_dispatch(
        specs, fn, (opts,), capacity, on_record,
        lambda spec, msg: on_record(error_record(spec, msg)), tick,
    )  # fmt: skip


def ray_dispatch(
    items: Sequence[Any],
    fn: Callable[..., Any],
    args: tuple[Any, ...],
    capacity: int,
    on_result: Callable[[Any], None],
    on_error: Callable[[Any, str], None],
    tick: Callable[[], None] | None,
) -> None:
    """``fn(item, *args)`` as Ray tasks, at most ``capacity`` in flight; each result goes to
    ``on_result`` as it comes, and a task Ray could not run (the worker died twice) to
    ``on_error(item, message)``."""
    import ray
    from ray.exceptions import RayError

    task = ray.remote(num_cpus=1, max_retries=1, retry_exceptions=False)(fn)
    todo = iter(items)
    pending: dict[Any, Any] = {}
    while True:
        while len(pending) < capacity:
            item = next(todo, None)
            if item is None:
                break
            pending[task.remote(item, *args)] = item
        if not pending:
            return
        refs = list(pending)
        done, _ = ray.wait(refs, num_returns=1, timeout=0.5)
        if done:  # take every finished one at once: one wait per record is slow at scale
            done, _ = ray.wait(refs, num_returns=len(refs), timeout=0)
        for ref in done:
            item = pending.pop(ref)
            try:
                result = ray.get(ref)
            except RayError as exc:
                on_error(item, f"{type(exc).__name__}: {_short(str(exc))}")
                continue
            on_result(result)
        if tick is not None:
            tick()


def _short(text: str) -> str:
    """Ray's messages are long and coloured: plain, one line, head and tail."""
    text = one_line(re.sub(r"\x1b\[[0-9;]*m", "", text))
    return text if len(text) <= 600 else f"{text[:200]} ... {text[-400:]}"


class Progress:
    """Runs done, failed and per second: a rich bar on a terminal, plain lines otherwise."""

    def __init__(self, total: int, done: int = 0, quiet: bool = False) -> None:
        self.total, self.done, self.failed, self.errors = total, done, 0, 0
        self.quiet = quiet
        self._t0 = time.perf_counter()
        self._start_done = done
        self._last_line = 0.0
        self._bar: Any = None
        if not quiet and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("[bold]sweep"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[info]}"),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._task = self._bar.add_task("sweep", total=total, completed=done, info="")
            self._bar.start()

    def start(self) -> None:
        """Count the rate from now (not from before Ray's start-up)."""
        self._t0 = time.perf_counter()
        self._start_done = self.done

    def rate(self) -> float:
        dt = time.perf_counter() - self._t0
        return (self.done - self._start_done) / dt if dt > 0 else 0.0

    def info(self) -> str:
        return f"{self.failed} failed, {self.errors} errors, {self.rate():.2f} runs/s"

    def update(self, status: str | None = None) -> None:
        if status is not None:
            self.done += 1
            self.failed += status == "failed"
            self.errors += status == "error"
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done, info=self.info())
            return
        now = time.perf_counter()
        if status is not None and (now - self._last_line >= 10.0 or self.done == self.total):
            self._last_line = now
            print(
                f"uuv-sim sweep: {self.done}/{self.total} runs, {self.info()}",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
