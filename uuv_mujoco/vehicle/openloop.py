"""Open-loop runs: recorded inputs in, a trajectory out, on MuJoCo or the reference."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import UserInputError
from .model import VehicleConfig, build_vehicle
from .reference import simulate_reference
from .simulator import Simulator

INPUT_COLUMNS = ("t", "tau1", "tau5", "tau6")
STATE_COLUMNS = ("t", "x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r")
TRAJECTORY_COLUMNS = (*STATE_COLUMNS, "tau1", "tau5", "tau6", "phi", "p")


def read_inputs(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(times, inputs) from a CSV with header ``t,tau1,tau5,tau6``."""
    return read_input_table(path, INPUT_COLUMNS)


def read_input_table(path: Path, columns: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) from a CSV whose header is ``columns`` (the first one ``t``, strictly
    increasing from 0 or later); every error is one line naming the file and the line or
    column."""
    path = Path(path)
    if not path.is_file():
        raise UserInputError(f"{path}: no such file")
    lines = [ln.strip() for ln in path.read_text().splitlines() if ln.strip()]
    if not lines:
        raise UserInputError(f"{path}: empty file")
    header = [h.strip() for h in lines[0].split(",")]
    for k, want in enumerate(columns):
        got = header[k] if k < len(header) else None
        if got != want:
            raise UserInputError(
                f"{path}: column {k + 1} must be {want!r}, got {got!r} "
                f"(the header is {','.join(columns)})"
            )
    if len(header) > len(columns):
        raise UserInputError(f"{path}: unexpected column {header[len(columns)]!r}")
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(columns):
            raise UserInputError(
                f"{path}: line {n}: expected {len(columns)} values, got {len(cells)}"
            )
        try:
            values = [float(c) for c in cells]
        except ValueError:
            raise UserInputError(f"{path}: line {n}: not a number: {line}") from None
        if not all(math.isfinite(v) for v in values):
            raise UserInputError(f"{path}: line {n}: NaN or inf: {line}")
        rows.append(values)
    if not rows:
        raise UserInputError(f"{path}: no input rows")
    data = np.array(rows)
    t = data[:, 0]
    if t[0] < 0:
        raise UserInputError(f"{path}: line 2: t must be >= 0")
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        raise UserInputError(f"{path}: line {bad[0] + 3}: t is not increasing")
    return t, data[:, 1:]


def run_open_loop(
    times: np.ndarray,
    inputs: np.ndarray,
    model: str = "mujoco",
    dof: int = 5,
    control_dt: float = 0.01,
    duration: float | None = None,
    config: VehicleConfig | None = None,
) -> np.ndarray:
    """Trajectory rows (``TRAJECTORY_COLUMNS``), one per control step, from rest at the origin.

    Inputs hold from their t to the next row's t; before the first t they are zero. The run
    lasts until the last row's t unless ``duration`` is given.
    """
    T = float(times[-1]) if duration is None else duration
    n = round(T / control_dt)
    knots = np.concatenate([[0.0], times]) if times[0] > 0 else times
    taus = np.vstack([np.zeros(3), inputs]) if times[0] > 0 else inputs
    grid = np.arange(n + 1) * control_dt
    held = taus[np.clip(np.searchsorted(knots, grid + 1e-9, side="right") - 1, 0, None)]
    out = np.zeros((n + 1, len(TRAJECTORY_COLUMNS)))
    out[:, 11:14] = held
    if model == "reference":
        if dof != 5:
            raise UserInputError("--model reference is the paper's 5-DOF model: use --dof 5")
        _, params = build_vehicle(config or VehicleConfig(dof=5))
        t, ref = simulate_reference(params, knots, taus, control_dt, n * control_dt)
        out[:, 0] = t
        out[:, 1:4] = ref[:, 0:3]
        out[:, 4] = ref[:, 3]
        out[:, 5] = ref[:, 4]
        out[:, 6:11] = ref[:, 5:10]
        return out
    if model != "mujoco":
        raise UserInputError(f"--model must be mujoco or reference, not {model!r}")
    cfg = config or VehicleConfig(dof=dof)  # type: ignore[arg-type]
    with Simulator(cfg, control_dt=control_dt) as sim:
        for k in range(n + 1):
            s = sim.state()
            out[k, :11] = (s.t, s.x, s.y, s.z, s.theta, s.psi, s.u, s.v, s.w, s.q, s.r)
            out[k, 14:] = (s.phi, s.p)
            if k < n:
                sim.step(*held[k])
    return out
