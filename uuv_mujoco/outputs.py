"""Run directories and atomic file writes: a crash never leaves a half-written file."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import UserInputError


def prepare_out_dir(out: Path, force: bool) -> Path:
    """Create ``out``; refuse a non-empty directory unless ``force``."""
    if out.exists() and not out.is_dir():
        raise UserInputError(f"{out}: exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise UserInputError(f"{out}: directory is not empty (use --force to overwrite)")
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_atomic(path: Path, data: bytes | str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, obj: Any) -> None:
    write_atomic(path, json.dumps(obj, indent=2, sort_keys=False, default=_jsonable) + "\n")


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def csv_text(columns: Sequence[str], data: np.ndarray) -> str:
    """CSV with a header; floats in repr precision so runs compare byte for byte."""
    lines = [",".join(columns)]
    lines.extend(",".join(repr(float(v)) for v in row) for row in data)
    return "\n".join(lines) + "\n"


def write_csv(path: Path, columns: Sequence[str], data: np.ndarray) -> None:
    write_atomic(path, csv_text(columns, data))


def write_npz(path: Path, **arrays: np.ndarray) -> None:
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(path, buf.getvalue())
