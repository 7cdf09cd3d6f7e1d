"""`uuv-sim sweep --batch K`: K runs per Ray task (or per in-process chunk), flown together.

A chunk is K runs, those of one seed kept together (``chunks``). Its scenarios are loaded one
by one, then ``mission.run_missions`` plans each distinct route once and flies them in
lockstep on one BatchSimulator, so each run's metrics are those ``run_one`` gives (the wall
times aside): ``runs.csv`` does not depend on K. A run whose scenario does not load is its
own error record, as in ``run_one``; if the batch itself raises (a scene MuJoCo cannot build,
say), the chunk is run again one run at a time with ``run_one``, so every run gets exactly
the record it would get alone.

Records reach the journal when their chunk ends: a SIGKILL loses at most the chunks in
flight (K runs per worker), never a record already written.
"""

from __future__ import annotations

import math
import os
import socket
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..errors import UserInputError
from ..mission import run_missions
from ..scenario import scenario_from_dict
from ..scenario.errors import one_line
from .execute import (
    Record,
    RunFn,
    RunOptions,
    _mujoco_log,
    _write_run_dir,
    error_record,
    ray_dispatch,
    ray_session,
    run_one,
)
from .spec import RunSpec

MAX_DEFAULT_BATCH = 16
# Below this a batch costs more than it saves: BatchSimulator.step's own Python (~25 us a
# step) against a vehicle's ~25 us of physics; measured with bench_batch.py (docs/campaigns.md).
MIN_DEFAULT_BATCH = 8


def default_batch(runs: int, workers: int) -> int:
    """ceil(runs / (4 x workers)), at most 16, so each worker still gets about four chunks
    (``workers`` 0, in-process, counts 1); 1 when that is below 8, where batching loses."""
    k = min(MAX_DEFAULT_BATCH, math.ceil(runs / (4 * max(1, workers))))
    return k if k >= MIN_DEFAULT_BATCH else 1


def check_batch(batch: object) -> int | None:
    """``--batch`` / ``batch=``: None (the default) or an int >= 1; else a ValueError."""
    if batch is None:
        return None
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch: must be a whole number >= 1, got {batch!r}")
    return batch


def batch_for(specs: Sequence[RunSpec], batch: int | None) -> int | None:
    """``batch`` for these runs: the batched flights fly the uuv only (BatchSimulator), so a
    campaign with another vehicle runs one run per task by default, and refuses K > 1."""
    others = sorted({m for s in specs if (m := vehicle_model(s)) != "uuv"})
    if not others:
        return batch
    if batch is not None and batch > 1:
        raise UserInputError(
            f"--batch {batch}: the batched flights fly the uuv only, and this campaign flies "
            f"{', '.join(others)} (leave --batch out, or --batch 1: one run per task)"
        )
    return 1


def vehicle_model(spec: RunSpec) -> str:
    vehicle = spec.data.get("vehicle")
    return str(vehicle.get("model", "uuv")) if isinstance(vehicle, dict) else "uuv"


def _base_record(spec: RunSpec) -> Record:
    return {
        "key": spec.key,
        "scenario": spec.scenario,
        "axes": spec.axes,
        "replicate": spec.replicate,
        "seed": spec.seed,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _error(rec: Record, exc: Exception) -> Record:
    return rec | {
        "status": "error",
        "error": f"{type(exc).__name__}: {one_line(str(exc))}",
        "metrics": None,
    }


def run_chunk(
    specs: Sequence[RunSpec], opts: RunOptions, fn: RunFn = run_one, nthread: int | None = None
) -> list[Record]:
    """The records of ``specs``, in order: flown as one batch when ``fn`` is ``run_one``
    (another ``fn``, a test's, runs each spec alone)."""
    if fn is not run_one:
        return [fn(spec, opts) for spec in specs]
    recs = [_base_record(spec) for spec in specs]
    load_s = [0.0] * len(specs)
    loaded: dict[int, Any] = {}
    _mujoco_log(opts.mujoco_log)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the campaign check showed them once already
        for i, spec in enumerate(specs):
            t = time.perf_counter()
            try:
                loaded[i] = scenario_from_dict(spec.data, spec.base_dir, spec.scenario)
            except Exception as exc:
                recs[i] = _error(recs[i], exc)
                recs[i]["run_wall_time_s"] = time.perf_counter() - t
            load_s[i] = time.perf_counter() - t
        order = sorted(loaded)
        try:
            results = run_missions([loaded[i] for i in order], nthread=nthread)
        except Exception:  # one run spoils the batch: alone, each gets run_one's own record
            return [recs[i] if i not in loaded else run_one(specs[i], opts) for i in
                    range(len(specs))]  # fmt: skip
        for i, result in zip(order, results, strict=True):
            t = time.perf_counter()
            try:
                if opts.runs_dir is not None:
                    _write_run_dir(Path(opts.runs_dir), specs[i], result, opts.plots)
                recs[i] |= {
                    "status": "ok" if result.success else "failed",
                    "error": None,
                    "metrics": dict(result.metrics),
                }
            except Exception as exc:
                recs[i] = _error(recs[i], exc)
            own = load_s[i] + float(result.metrics.get("wall_time_s") or 0.0)
            recs[i]["run_wall_time_s"] = own + (time.perf_counter() - t)
    return recs


def chunks(specs: Sequence[RunSpec], k: int) -> list[list[RunSpec]]:
    """Chunks of ``k`` runs, the runs of one seed next to each other (in campaign order
    within a seed, seeds in order of first appearance): with common seeds they share a
    plan, which ``run_missions`` plans once per chunk. Only the grouping changes."""
    by_seed: dict[int, list[RunSpec]] = {}
    for spec in specs:
        by_seed.setdefault(spec.seed, []).append(spec)
    grouped = [spec for group in by_seed.values() for spec in group]
    return [grouped[i : i + k] for i in range(0, len(grouped), k)]


def execute_batched(
    specs: Sequence[RunSpec],
    opts: RunOptions,
    on_record: Callable[[Record], None],
    batch: int | None,
    workers: int = 0,
    address: str | None = None,
    fn: RunFn = run_one,
    tick: Callable[[], None] | None = None,
    started: Callable[[], None] | None = None,
) -> None:
    """``execute`` with K runs per task (``batch`` None: ``default_batch`` of the capacity)."""
    if workers == 0 and address is None:
        if started is not None:
            started()
        for chunk in chunks(specs, batch or default_batch(len(specs), 0)):
            for rec in run_chunk(chunk, opts, fn):
                on_record(rec)
        return
    with ray_session(workers or None, address) as capacity:
        if started is not None:
            started()
        k = batch or default_batch(len(specs), capacity)
        _ray_chunks(chunks(specs, k), opts, on_record, capacity, fn, tick)


def _ray_chunks(
    todo_chunks: list[list[RunSpec]],
    opts: RunOptions,
    on_record: Callable[[Record], None],
    capacity: int,
    fn: RunFn,
    tick: Callable[[], None] | None,
) -> None:
    """``execute._ray_loop`` over chunks: at most ``capacity`` chunks in flight; a chunk
    Ray could not run (the worker died twice) loses every run of it to an error record."""

    def records(recs: list[Record]) -> None:
        for rec in recs:
            on_record(rec)

    def lost(chunk: list[RunSpec], msg: str) -> None:
        records([error_record(spec, msg) for spec in chunk])

    # One CPU per task, so one thread per batch: the workers already fill the CPUs.
    ray_dispatch(todo_chunks, run_chunk, (opts, fn, 1), capacity, records, lost, tick)
