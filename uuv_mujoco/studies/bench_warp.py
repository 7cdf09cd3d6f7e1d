"""`uuv-sim bench --device cpu|cuda`: MJWarp's vehicle-steps per second beside the C plugin's.

For each nworld, the same 6-DOF vehicle (RK4, dt 0.01, contacts on, sensors off on both
sides) flies the same open-loop inputs in two ways, alternating round by round: ``WarpBatch``
on the device, and ``mujoco.rollout`` of the C plugin model on 2 threads. Both rates are
vehicle-steps per wall second (nworld x steps / s), medians over the rounds. Each round
runs at least ``min_round_s`` (the step count grows to fit); the first step, which compiles
or loads Warp's kernels (and captures the CUDA graph), is timed apart.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Sequence

import mujoco
import numpy as np

from ..vehicle.model import VehicleConfig

NWORLDS = (1, 64, 1024, 8192)
NO_CUDA = (
    "no CUDA device visible to Warp on this machine: run `uuv-sim bench --device cuda` "
    "where one is (docs/gpu.md)"
)


def _controls(nworld: int, steps: int, dt: float) -> np.ndarray:
    """(nworld, steps, 3): surge, pitch, yaw inputs, a phase of their own per world."""
    t = np.arange(steps) * dt
    i = np.arange(nworld)[:, None]
    shape = (nworld, steps)
    pitch, yaw = (np.broadcast_to(a, shape) for a in (20 * np.sin(0.5 * t), 20 * np.cos(0.2 * t)))
    return np.stack([300 * np.sin(0.3 * t + i), pitch, yaw], 2)


def _row(device: str, nworld: int, rounds: int, min_round_s: float, contacts: bool) -> dict:
    from mujoco import rollout

    from ..vehicle.warp_batch import WarpBatch

    batch = WarpBatch(VehicleConfig(dof=6), nworld=nworld, device=device, contacts=contacts)
    speed = 0.1 * (np.arange(nworld) % 10)
    batch.reset((0.0, 0.0, 5.0), body_velocity=np.column_stack([speed, np.zeros((nworld, 5))]))
    qpos0, qvel0 = batch.qpos, batch.qvel
    dt = batch.model.opt.timestep
    t0 = time.perf_counter()
    batch.step((0.0, 0.0, 0.0))
    batch.synchronize()
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch.step((0.0, 0.0, 0.0))
    batch.synchronize()
    per_step = time.perf_counter() - t0
    steps = max(2, min(1000, math.ceil(min_round_s / max(per_step, 1e-9))))
    ctrl = _controls(nworld, steps, dt)

    model = batch.plugin_model  # the C twin, with the same disable flags
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    init = np.zeros((nworld, mujoco.mj_stateSize(model, spec)))
    for k in range(nworld):
        data.qpos[:], data.qvel[:] = qpos0[k], qvel0[k]
        mujoco.mj_getState(model, data, init[k], spec)
    c_ctrl = np.zeros((nworld, steps, model.nu))
    c_ctrl[:, :, batch.actuator_ids] = ctrl
    pool, datas = rollout.Rollout(nthread=2), [mujoco.MjData(model) for _ in range(2)]

    rates: dict[str, list[float]] = {"warp": [], "rollout": []}
    for _ in range(rounds):
        batch.set_state(qpos0, qvel0)
        t0 = time.perf_counter()
        for s in range(steps):
            batch.step(ctrl[:, s])
        batch.synchronize()
        rates["warp"].append(nworld * steps / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        pool.rollout([model] * nworld, datas, init, c_ctrl)
        rates["rollout"].append(nworld * steps / (time.perf_counter() - t0))
    pool.close()
    warp_rate, c_rate = (statistics.median(rates[k]) for k in ("warp", "rollout"))
    return {
        "nworld": nworld,
        "warp_steps_per_s": warp_rate,
        "rollout_steps_per_s": c_rate,
        "ratio_warp_to_rollout": warp_rate / c_rate,
        "steps_per_round": steps,
        "rounds": rounds,
        "first_step_s": first,
    }


def warp_bench(
    devices: Sequence[str],
    nworlds: Sequence[int] = NWORLDS,
    rounds: int = 3,
    min_round_s: float = 2.0,
    contacts: bool = True,
) -> dict[str, dict]:
    """One entry per device: its rows, or why it was skipped."""
    from ..vehicle.warp_batch import cuda_available, require_warp

    wp, mjw = require_warp(quiet=True)
    out: dict[str, dict] = {}
    for device in devices:
        if device == "cuda" and not cuda_available():
            out[device] = {"skipped": NO_CUDA}
            continue
        rows: list[dict] = []
        for n in nworlds:
            try:
                rows.append(_row(device, n, rounds, min_round_s, contacts))
            except (MemoryError, RuntimeError) as exc:
                # Warp reports a failed allocation as a RuntimeError; anything else is a bug.
                if not isinstance(exc, MemoryError) and "alloc" not in str(exc).lower():
                    raise
                rows.append({"nworld": n, "skipped": f"{type(exc).__name__}: {exc}"})
        out[device] = {
            "device": str(wp.get_device(device)),
            "versions": {"warp": wp.__version__, "mujoco_warp": mjw.__version__},
            "model": f"6-DOF uuv, RK4 dt 0.01, contacts {'on' if contacts else 'off'}, "
            "sensors off; C side: mujoco.rollout, 2 threads",
            "unit": "vehicle-steps per wall second (nworld x steps / s)",
            "rows": rows,
        }
    return out
