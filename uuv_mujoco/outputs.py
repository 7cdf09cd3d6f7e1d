"""Run directories and atomic file writes: a crash never leaves a half-written file."""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import UserInputError

# What uuv-sim writes into an output directory (files, and folders it owns whole).
RUN_MARKER = ".uuv-sim-run"
RUN_FILES = frozenset({
    RUN_MARKER, "trajectory.csv", "trajectory.npz", "plan.json", "metrics.json", "events.json",
    "scene.xml", "scenario.toml", "table.md", "MUJOCO_LOG.TXT", "runs.csv", "runs.parquet",
    "summary.md", "trials.csv", "best_params.json", "best_params.toml", "campaign.toml",
    "input.toml", "sensors.npz", "navigation.npz", "run.mcap",
})  # fmt: skip
RUN_DIRS = frozenset({"plots", "assets", "runs", "results"})
RUN_PATTERNS = ("trajectory_*.csv", "*.png", ".*.tmp")


def _is_run_entry(p: Path) -> bool:
    if p.is_dir() and not p.is_symlink():
        return p.name in RUN_DIRS
    return p.name in RUN_FILES or any(p.match(pat) for pat in RUN_PATTERNS)


def prepare_out_dir(out: Path, force: bool) -> Path:
    """Create ``out``; refuse a non-empty directory unless ``force``.

    With ``force`` the previous run's files are removed first, so old and new outputs never
    mix; a directory holding anything uuv-sim did not write is refused, never deleted.
    """
    if out.exists() and not out.is_dir():
        raise UserInputError(f"{out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            raise UserInputError(f"{out}: directory is not empty (use --force to overwrite)")
        entries = sorted(out.iterdir())
        foreign = [p.name for p in entries if not _is_run_entry(p)]
        if foreign:
            shown = ", ".join(foreign[:3]) + (" ..." if len(foreign) > 3 else "")
            raise UserInputError(
                f"{out}: does not look like a uuv-sim output directory (it holds {shown}); "
                "--force only replaces a previous run's files: choose another --out"
            )
        for p in entries:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p)
            else:
                p.unlink()
    out.mkdir(parents=True, exist_ok=True)
    (out / RUN_MARKER).write_text("written by uuv-sim; --force may replace this directory\n")
    return out


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()


def write_atomic(path: Path, data: bytes | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, obj: Any) -> None:
    """Strict JSON (RFC 8259, which has no Infinity or NaN): a non-finite number is null."""
    text = json.dumps(_strict(obj), indent=2, sort_keys=False, allow_nan=False)
    write_atomic(path, text + "\n")


def _strict(o: Any) -> Any:
    if isinstance(o, dict):
        return {k: _strict(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_strict(v) for v in o]
    if isinstance(o, np.ndarray):
        return _strict(o.tolist())
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if o is None or isinstance(o, str | int | float):
        return o
    raise TypeError(f"not JSON serialisable: {type(o)}")


def csv_text(columns: Sequence[str], data: np.ndarray) -> str:
    """CSV with a header; floats in repr precision so runs compare byte for byte."""
    lines = [",".join(columns)]
    # tolist() gives Python floats at once: repr of each is the shortest exact text.
    lines.extend(",".join(map(repr, row)) for row in np.asarray(data, dtype=float).tolist())
    return "\n".join(lines) + "\n"


def write_csv(path: Path, columns: Sequence[str], data: np.ndarray) -> None:
    write_atomic(path, csv_text(columns, data))


def write_npz(path: Path, **arrays: np.ndarray) -> None:
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(path, buf.getvalue())
