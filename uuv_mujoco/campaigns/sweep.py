"""`uuv-sim sweep`: run a campaign into an output directory, resumably.

Layout of ``--out``: ``campaign.toml`` (a copy), ``results/runs.jsonl`` (the record log,
the source of truth), ``runs.csv`` and ``runs.parquet`` (one row per finished run, in
campaign order), ``summary.md``, ``plots/*.png`` and, with ``keep = "runs"``, ``runs/<key>/``.
The tables are rebuilt from the log every ``TABLE_EVERY_S`` seconds and at the end (also after
Ctrl-C), so they never hold a half-written row; ``--resume`` runs only the keys the log lacks.
"""

from __future__ import annotations

import importlib.util
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserInputError
from ..outputs import prepare_out_dir, write_atomic
from .batched import batch_for, check_batch, execute_batched
from .execute import Progress, Record, RunFn, RunOptions, execute, run_one
from .records import LOG_NAME, RecordLog, read_records, table_rows, write_tables
from .spec import Campaign

TABLE_EVERY_S = 30.0


@dataclass(frozen=True)
class SweepResult:
    total: int
    ran: int  # runs executed by this call (the rest were in the log already)
    ok: int
    failed: int
    errors: int
    out: Path


def require(module: str, what: str) -> None:
    """Fail before any run (exit 2) when an optional dependency is missing."""
    if importlib.util.find_spec(module) is None:
        raise UserInputError(
            f"{what} needs the '{module}' package: pip install 'uuv-mujoco[campaign]'"
        )


def prepare_sweep_dir(out: Path, resume: bool, force: bool, source_text: str = "") -> None:
    log = out / LOG_NAME
    if resume and log.exists():
        kept = out / "campaign.toml"
        if kept.is_file() and kept.read_text(errors="replace") != source_text and not force:
            raise UserInputError(
                f"{out}: --resume: the campaign file differs from {kept.name} there "
                "(--resume --force continues with the new file; its changed runs run anew)"
            )
        return
    if resume and out.is_dir() and any(out.iterdir()):
        raise UserInputError(f"{out}: --resume: no {LOG_NAME} here, so not a sweep to resume")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise UserInputError(
            f"{out}: directory is not empty (--resume continues a sweep, --force starts over)"
        )
    prepare_out_dir(out, force)


def write_outputs(out: Path, campaign: Campaign, records: dict[str, Record], plots: bool) -> None:
    from .summary import summary_markdown

    cols, rows = table_rows(campaign, records)
    write_tables(out, campaign, records)
    write_atomic(out / "summary.md", summary_markdown(campaign, cols, rows))
    if plots:
        from .plots import plot_campaign

        plot_campaign(out / "plots", campaign, cols, rows)


def run_sweep(
    campaign: Campaign,
    out: Path,
    workers: int = 0,
    address: str | None = None,
    resume: bool = False,
    force: bool = False,
    quiet: bool = False,
    retry_errors: bool = False,
    plots: bool = True,
    fn: RunFn = run_one,
    batch: int | None = 1,
) -> SweepResult:
    """``batch``: runs per task, flown together (batched.py); None picks ``default_batch``."""
    batch = batch_for(campaign.runs, check_batch(batch))
    require("pyarrow", "runs.parquet")
    if workers > 0 or address is not None:
        require("ray", "--workers N (N > 0) and --address")
    prepare_sweep_dir(out, resume, force, campaign.source_text)
    write_atomic(out / "campaign.toml", campaign.source_text)
    log_path = out / LOG_NAME
    records = read_records(log_path)
    if retry_errors:
        records = {k: r for k, r in records.items() if r.get("status") != "error"}
    keys = {s.key for s in campaign.runs}
    todo = [s for s in campaign.runs if s.key not in records]
    opts = RunOptions(
        runs_dir=str((out / "runs").resolve()) if campaign.keep == "runs" else None,
        plots=campaign.plots,
        mujoco_log=str((out / "MUJOCO_LOG.TXT").resolve()),
    )
    progress = Progress(len(campaign.runs), done=len(keys & set(records)), quiet=quiet)
    log = RecordLog(log_path)
    last_tables = [time.monotonic()]

    def on_record(rec: Record) -> None:
        log.append(rec)  # on disk before anything else happens
        records[rec["key"]] = rec
        progress.update(rec["status"])
        if time.monotonic() - last_tables[0] >= TABLE_EVERY_S:
            write_tables(out, campaign, records)
            last_tables[0] = time.monotonic()

    def tick() -> None:
        progress.update()

    try:
        if todo and batch == 1:  # nothing missing: Ray is not even started
            execute(
                todo, opts, on_record, workers, address, fn=fn, tick=tick, started=progress.start
            )
        elif todo:
            kw = {"fn": fn, "tick": tick, "started": progress.start}
            execute_batched(todo, opts, on_record, batch, workers, address, **kw)
    finally:
        log.close()
        progress.close()
        records = read_records(log_path)  # the log is the truth (a Ctrl-C may fall mid-update)
        write_outputs(out, campaign, records, plots)
    mine = [records[k]["status"] for k in keys if k in records]
    return SweepResult(
        len(campaign.runs),
        len(todo),
        mine.count("ok"),
        mine.count("failed"),
        mine.count("error"),
        out,
    )
