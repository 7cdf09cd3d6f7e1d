"""Controllers and guidance for N vehicles at once: one numpy call per control step.

    from control.batched import AttitudeBatch, LOSBatch, SurgeBatch
    guidance = LOSBatch.from_guidances([sc.guidance.build(w, s, dt) for ...])
    yaw = AttitudeBatch.from_controllers([yaw_ctrl_0, yaw_ctrl_1, ...])   # FLC and PD mixed
    cmd = guidance.update(positions)                      # (N, 3) -> (N,) arrays
    tau6 = yaw(cmd.psi_d - psi, -r / np.cos(theta))       # Flight.step's inputs, batched
    tau5 = pitch(cmd.theta_d - theta, -q)
    tau1 = surge.update(u, dt)

Each batch is built from a list of the scalar objects (:mod:`control.fuzzy`,
:mod:`control.pd`, :mod:`control.surge`, :mod:`control.los`) and returns, for vehicle k,
exactly the float the scalar object k returns for the same inputs (bit for bit; see
:mod:`control.batch_math` for how, and for the one platform caveat, numpy's AVX-512 kernels
for arctan/arctan2/exp). The scalar objects are read, never modified.
"""

from __future__ import annotations

import math
import timeit

import numpy as np

from control.fuzzy import FuzzyController
from control.fuzzy_batch import FuzzyBatch
from control.los import LOSGuidance
from control.los_batch import LOSBatch, LOSBatchCommand
from control.pd_batch import AttitudeBatch, FilteredDifferenceBatch, PDBatch
from control.surge import SurgeController
from control.surge_batch import SurgeBatch

__all__ = [
    "AttitudeBatch",
    "FilteredDifferenceBatch",
    "FuzzyBatch",
    "LOSBatch",
    "LOSBatchCommand",
    "PDBatch",
    "SurgeBatch",
    "benchmark_batch_us",
]


def _bench_fleet(n: int, seed: int) -> tuple[list[LOSGuidance], np.ndarray]:
    """N ALOS guidances on 10-leg, 50 m-spaced random paths; positions cycling on leg 1."""
    rng = np.random.default_rng(seed)
    guidances = []
    starts = rng.uniform(-100.0, 100.0, (n, 3))
    starts[:, 2] = rng.uniform(5.0, 30.0, n)
    headings = rng.uniform(-math.pi, math.pi, n)
    for k in range(n):
        turns = headings[k] + np.cumsum(rng.uniform(-0.6, 0.6, 10))
        legs = np.stack([50.0 * np.cos(turns), 50.0 * np.sin(turns), rng.uniform(-3, 3, 10)], 1)
        guidances.append(
            LOSGuidance(
                starts[k] + np.cumsum(legs, 0), mode="lookahead", start=starts[k], law="alos"
            )
        )
    # 50 samples 10-30 m along the first leg, a few metres off it: no waypoint is reached.
    along = rng.uniform(10.0, 30.0, (50, n))
    first = np.array([g.waypoints[0] for g in guidances]) - starts
    direction = first / np.linalg.norm(first, axis=1, keepdims=True)
    off = rng.normal(0.0, 2.0, (50, n, 3))
    positions = starts + along[..., None] * direction + off
    return guidances, positions


def benchmark_batch_us(n_vehicles: int = 64, calls: int = 200, seed: int = 0) -> dict[str, float]:
    """Microseconds per control step for ``n_vehicles``: one batched call vs N scalar calls.

    Each vehicle has the calibrated pitch and yaw FLCs, a surge loop and an ALOS lookahead
    guidance on a 10-leg path; positions cycle over 50 samples on the first leg (the common
    no-switch step). Best of 5 runs of ``calls`` steps. Keys: ``flc_*`` (one axis),
    ``los_*``, ``step_*`` (LOS + pitch FLC + yaw FLC + surge), each ``*_batch`` and ``*_scalar``
    (the N scalar calls in a Python loop, as ``Flight.step`` would make them).
    """
    if n_vehicles < 1:
        raise ValueError(f"n_vehicles must be >= 1, got {n_vehicles}")
    n = n_vehicles
    guidances, positions = _bench_fleet(n, seed)
    batch_guidance = LOSBatch.from_guidances(guidances)
    pitch = [FuzzyController.calibrated_pitch() for _ in range(n)]
    yaw = [FuzzyController.calibrated_yaw() for _ in range(n)]
    surge = [SurgeController() for _ in range(n)]
    batch_pitch = FuzzyBatch.from_controllers(pitch)
    batch_yaw = FuzzyBatch.from_controllers(yaw)
    batch_surge = SurgeBatch.from_controllers(surge)
    rng = np.random.default_rng(seed + 1)
    errors = rng.normal(0.0, 0.5, (4, n))  # yaw error, yaw rate, pitch error, pitch rate
    speeds = rng.uniform(0.5, 1.0, n)
    rows = [[tuple(map(float, p)) for p in step] for step in positions]
    lists = [row.tolist() for row in errors]
    speed_list = speeds.tolist()
    m = len(positions)

    def best(run) -> float:
        return min(timeit.repeat(run, number=1, repeat=5)) / calls * 1e6

    def flc_batch() -> None:
        for _ in range(calls):
            batch_yaw(errors[0], errors[1])

    def flc_scalar() -> None:
        e, de = lists[0], lists[1]
        for _ in range(calls):
            for k in range(n):
                yaw[k](e[k], de[k])

    def los_batch() -> None:
        for t in range(calls):
            batch_guidance.update(positions[t % m])

    def los_scalar() -> None:
        for t in range(calls):
            row = rows[t % m]
            for k in range(n):
                guidances[k].update(row[k])

    def step_batch() -> None:
        for t in range(calls):
            cmd = batch_guidance.update(positions[t % m])
            batch_yaw(cmd.psi_d - errors[0], errors[1])
            batch_pitch(cmd.theta_d - errors[2], errors[3])
            batch_surge.update(speeds, 0.01)

    def step_scalar() -> None:
        ye, yr, pe, pr = lists
        for t in range(calls):
            row = rows[t % m]
            for k in range(n):
                cmd = guidances[k].update(row[k])
                yaw[k](cmd.psi_d - ye[k], yr[k])
                pitch[k](cmd.theta_d - pe[k], pr[k])
                surge[k].update(speed_list[k], 0.01)

    runs = {
        "flc": (flc_batch, flc_scalar),
        "los": (los_batch, los_scalar),
        "step": (step_batch, step_scalar),
    }
    out: dict[str, float] = {"n_vehicles": float(n)}
    for name, (batched, scalar) in runs.items():
        out[f"{name}_batch_us"] = best(batched)
        out[f"{name}_scalar_us"] = best(scalar)
    return out
