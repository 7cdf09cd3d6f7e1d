"""Open-loop runs of the Fossen-form vehicle: an inputs table in, a trajectory out.

Inputs are a CSV with header ``t,rudder_deg,stern_deg,rpm``: commanded values, held from
their row's t to the next row's (zero before the first). The trajectory has one row per
input time, columns ``TRAJECTORY_COLUMNS`` (NED, FRD, SI, radians), integrated with RK4.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .fossen import FossenParams, FossenVehicle
from .openloop import read_input_table

INPUT_COLUMNS = ("t", "rudder_deg", "stern_deg", "rpm")
STATE_COLUMNS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
ACTUATOR_COLUMNS = ("rudder_deg", "stern_deg", "rpm")  # the actual (lagged) values
TRAJECTORY_COLUMNS = (*STATE_COLUMNS, *ACTUATOR_COLUMNS)
# The input columns are the REMUS's surfaces, by fin name, then the shaft.
_FIN_COLUMNS = {"rudder": "rudder_deg", "stern": "stern_deg"}


def read_inputs(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(times, commands) from an inputs CSV; commands are [rudder rad, stern rad, rpm]."""
    t, data = read_input_table(path, INPUT_COLUMNS)
    return t, np.column_stack([np.radians(data[:, 0]), np.radians(data[:, 1]), data[:, 2]])


def _command_vector(params: FossenParams, row: np.ndarray) -> np.ndarray:
    """[rudder, stern, rpm] to the vehicle's actuator order (its fins, then the shaft)."""
    out = np.zeros(len(params.fins) + 1)
    for k, fin in enumerate(params.fins):
        if fin.name not in _FIN_COLUMNS:
            raise ValueError(f"fin {fin.name!r} has no input column (only rudder, stern)")
        out[k] = row[0] if fin.name == "rudder" else row[1]
    out[-1] = row[2]
    return out


def rk4_step(vehicle: FossenVehicle, x: np.ndarray, command: np.ndarray, h: float) -> np.ndarray:
    f = vehicle.derivative
    k1 = f(x, command)
    k2 = f(x + 0.5 * h * k1, command)
    k3 = f(x + 0.5 * h * k2, command)
    k4 = f(x + h * k3, command)
    return vehicle.clamp_actuators(x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))


def run_open_loop(
    params: FossenParams,
    times: np.ndarray,
    commands: np.ndarray,
    max_step: float = 0.005,
    initial_state: np.ndarray | None = None,
) -> np.ndarray:
    """Trajectory rows at ``times`` (``TRAJECTORY_COLUMNS``), from rest at the origin at t = 0.

    Each span between input times is cut into equal RK4 steps of at most ``max_step``, so the
    held commands switch exactly on step boundaries.
    """
    if not (max_step > 0.0):
        raise ValueError(f"max_step must be > 0, got {max_step!r}")
    times = np.asarray(times, dtype=float)
    commands = np.asarray(commands, dtype=float)
    if times.ndim != 1 or commands.shape != (times.size, 3) or times.size == 0:
        raise ValueError("commands must be one [rudder, stern, rpm] row per time")
    vehicle = FossenVehicle(params)
    n_state = 12 + vehicle.n_actuators
    x = np.zeros(n_state) if initial_state is None else np.array(initial_state, dtype=float)
    if x.shape != (n_state,):
        raise ValueError(f"initial_state must have {n_state} values, got {x.shape}")
    # Knots: t = 0 (zero command until the first row, if it is later), then the rows.
    knots = np.concatenate([[0.0], times]) if times[0] > 0.0 else times
    held = np.vstack([np.zeros(3), commands]) if times[0] > 0.0 else commands
    rows = []
    t = 0.0
    for k, t_next in enumerate(knots):
        if t_next > t:
            n_sub = math.ceil((t_next - t) / max_step - 1e-9)
            h = (t_next - t) / n_sub
            command = _command_vector(params, held[k - 1])
            for _ in range(n_sub):
                x = rk4_step(vehicle, x, command, h)
            t = float(t_next)
        if k > 0 or times[0] == 0.0:
            rows.append(_trajectory_row(params, t, x))
    return np.array(rows)


def _trajectory_row(params: FossenParams, t: float, x: np.ndarray) -> list[float]:
    acts = x[12:]
    by_name = {fin.name: math.degrees(acts[k]) for k, fin in enumerate(params.fins)}
    return [t, *x[:12], by_name.get("rudder", 0.0), by_name.get("stern", 0.0), acts[-1]]


def write_trajectory(path: Path, rows: np.ndarray) -> None:
    np.savetxt(path, rows, delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments="")
