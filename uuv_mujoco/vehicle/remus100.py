"""The REMUS 100 in MuJoCo (``models/remus100``, the ``uuv.fossen`` plugin): load, state, runs.

The model's state converts to the Fossen reference's (``fossen.py``): eta = [x, y, z, phi,
theta, psi] NED, nu = [u, v, w, p, q, r] FRD, then the actual fin deflections (rad) and
shaft speed (rpm), which are the actuators' activations. Open-loop runs take the
reference's inputs (``fossen_openloop.read_inputs``) and give its trajectory columns.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from .. import frames, paths
from . import fossen, fossen_openloop, plugin
from .fossen_openloop import TRAJECTORY_COLUMNS, read_inputs

__all__ = [
    "ACTUATORS",
    "TRAJECTORY_COLUMNS",
    "load_remus100",
    "put_state",
    "read_inputs",
    "read_state",
    "run_inputs",
    "run_open_loop",
]

HULL_BODY = "hull"
ACTUATORS = ("rudder", "stern", "propeller")  # the order of a command [rudder, stern, rpm]
DEFAULT_TIMESTEP = 0.01  # RK4; 0.005 moves the 120 s manoeuvres by < 0.1 micrometre


def remus100_xml(scene: bool = True) -> Path:
    folder = paths.models_dir() / "remus100"
    return folder / ("scene.xml" if scene else "remus100.xml")


def load_remus100(
    scene: bool = True, timestep: float | None = None, xml: Path | None = None
) -> mujoco.MjModel:
    """The compiled REMUS 100 (its scene by default); ``timestep`` replaces the MJCF's."""
    plugin.load()  # the MJCF declares uuv.fossen
    model = mujoco.MjModel.from_xml_path(str(xml or remus100_xml(scene)))
    if timestep is not None:
        if not (timestep > 0.0):
            raise ValueError(f"timestep must be > 0, got {timestep!r}")
        model.opt.timestep = timestep
    return model


def _hull(model: mujoco.MjModel) -> tuple[int, int]:
    """(qpos address, qvel address) of the hull's free joint."""
    joint = model.body_jntadr[model.body(HULL_BODY).id]
    return int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])


def _act_addresses(model: mujoco.MjModel) -> list[int]:
    return [int(model.actuator_actadr[model.actuator(name).id]) for name in ACTUATORS]


def put_state(
    model: mujoco.MjModel, data: mujoco.MjData, eta, nu, actuators=(0.0, 0.0, 0.0)
) -> None:
    """Set the hull to the Fossen state (eta NED, nu FRD) and the actuators' activations."""
    qa, va = _hull(model)
    eta, nu = np.asarray(eta, dtype=float), np.asarray(nu, dtype=float)
    data.qpos[qa : qa + 3] = frames.ned_to_mj(eta[:3])
    data.qpos[qa + 3 : qa + 7] = frames.quat_mj_from_euler(*eta[3:6])
    R = frames.matrix_from_quat(data.qpos[qa + 3 : qa + 7])  # world <- body FLU
    data.qvel[va : va + 3] = R @ frames.ned_to_mj(nu[:3])
    data.qvel[va + 3 : va + 6] = frames.ned_to_mj(nu[3:6])
    for adr, value in zip(_act_addresses(model), actuators, strict=True):
        data.act[adr] = value


def read_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """[eta (6), nu (6), rudder rad, stern rad, rpm] of the hull, NED/FRD."""
    qa, va = _hull(model)
    quat = data.qpos[qa + 3 : qa + 7]
    euler = frames.euler_from_rotation_ned(frames.rotation_ned_from_quat_mj(quat))
    R = frames.matrix_from_quat(quat)
    nu = np.concatenate(
        [
            frames.mj_to_ned(R.T @ data.qvel[va : va + 3]),
            frames.mj_to_ned(data.qvel[va + 3 : va + 6]),
        ]
    )
    acts = [data.act[adr] for adr in _act_addresses(model)]
    return np.concatenate([frames.mj_to_ned(data.qpos[qa : qa + 3]), euler, nu, acts])


def run_open_loop(
    times: np.ndarray,
    commands: np.ndarray,
    timestep: float = DEFAULT_TIMESTEP,
    model: mujoco.MjModel | None = None,
) -> np.ndarray:
    """Trajectory rows at ``times`` (``TRAJECTORY_COLUMNS``), from rest at the origin at t = 0.

    ``commands`` are [rudder rad, stern rad, rpm] rows, held from their time to the next
    (zero before the first). Each span between input times is cut into equal MuJoCo steps
    of at most ``timestep``, so the commands switch on step boundaries. psi is unwrapped.
    """
    times = np.asarray(times, dtype=float)
    commands = np.asarray(commands, dtype=float)
    if times.ndim != 1 or times.size == 0 or commands.shape != (times.size, 3):
        raise ValueError("commands must be one [rudder, stern, rpm] row per time")
    if not (timestep > 0.0):
        raise ValueError(f"timestep must be > 0, got {timestep!r}")
    model = model if model is not None else load_remus100()
    data = mujoco.MjData(model)
    ctrl = [int(model.actuator(name).id) for name in ACTUATORS]
    knots = np.concatenate([[0.0], times]) if times[0] > 0.0 else times
    held = np.vstack([np.zeros(3), commands]) if times[0] > 0.0 else commands
    rows, t, model_step = [], 0.0, model.opt.timestep
    for k, t_next in enumerate(knots):
        if t_next > t:
            n_sub = math.ceil((t_next - t) / timestep - 1e-9)
            model.opt.timestep = (t_next - t) / n_sub
            data.ctrl[ctrl] = held[k - 1]
            mujoco.mj_step(model, data, n_sub)
            t = float(t_next)
        if k > 0 or times[0] == 0.0:
            state = read_state(model, data)
            rows.append(
                [t, *state[:12], math.degrees(state[12]), math.degrees(state[13]), state[14]]
            )
    model.opt.timestep = model_step  # the caller's model as it was
    out = np.array(rows) + 0.0  # no -0.0 in the output
    out[:, 6] = np.unwrap(out[:, 6])  # psi, continuous like the reference's
    return out


def run_inputs(times: np.ndarray, commands: np.ndarray, model: str = "mujoco") -> np.ndarray:
    """``uuv-sim open-loop --vehicle remus100``: MuJoCo, or ``reference`` (fossen.py, RK4)."""
    if model == "reference":
        return fossen_openloop.run_open_loop(fossen.remus100(), times, commands, max_step=0.01)
    if model != "mujoco":
        raise ValueError(f"--model must be mujoco or reference, not {model!r}")
    return run_open_loop(times, commands)
