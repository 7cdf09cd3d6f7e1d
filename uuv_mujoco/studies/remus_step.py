"""The step-response experiment on the REMUS 100 with fins (``uuv-sim step-response
--vehicle remus100``).

The paper's experiment (``step_response``) steps psi_d and theta_d at t = 0 from rest. A
finned vehicle has no moment at rest, so here the REMUS starts at its cruise speed (held by
the surge loop through the propeller allocation) and the same controllers' moments go
through ``control.allocation`` onto the rudder and stern planes. Besides the paper's metrics
the table gives the rise time (10 % -> 90 %), the peak actual fin angle and the time the fin
spends at its limit: the quantities that change once the moment has to come from a fin.
"""

from __future__ import annotations

import math

import numpy as np

from control import SurgeController
from control.step_metrics import step_metrics

from ..vehicle.remus_simulator import RemusSimulator, load_remus_spec
from .step_response import PSI_STEP, THETA_STEP, Controller, controllers

COLUMNS = ("t", "theta", "psi", "q", "r", "u", "tau1", "tau5", "tau6", "theta_d", "psi_d",
           "rudder_cmd", "stern_cmd", "rudder", "stern", "rpm")  # fmt: skip
DURATION = 40.0  # s: the REMUS turns at ~0.1 rad/s at full rudder
SURGE_SPEED = 2.0  # m/s: at 1.5 m/s the stern planes hold at most ~22 deg of pitch
STUDY_CONTROLLERS = ("flc", "pd", "pd_tuned")
LIMIT_TOL = math.radians(0.01)


def simulate(
    pitch: Controller,
    yaw: Controller,
    surge_speed: float = SURGE_SPEED,
    duration: float = DURATION,
    psi_step: float = PSI_STEP,
    theta_step: float = THETA_STEP,
    control_dt: float = 0.01,
) -> np.ndarray:
    """Rows of ``COLUMNS``: the steps applied at t = 0, the hull at ``surge_speed``, in open
    water (the scene without its seabed: the climb is free)."""
    spec = load_remus_spec()
    spec.delete(spec.geom("seabed"))
    with RemusSimulator(control_dt=control_dt, spec=spec) as sim:
        sim.reset((0.0, 0.0, 50.0), body_velocity=(surge_speed, 0, 0, 0, 0, 0))
        surge = SurgeController(u_d=surge_speed, **sim.surge_plant())
        n = round(duration / control_dt)
        out = np.empty((n + 1, len(COLUMNS)))
        cmd = (0.0, 0.0)
        for k in range(n + 1):
            s = sim.state()
            tau6 = yaw(psi_step - s.psi, -s.r / math.cos(s.theta))
            tau5 = pitch(theta_step - s.theta, -s.q)
            surge.tau_min, surge.tau_max = sim.surge_limits(s.u)
            tau1 = surge.update(s.u, control_dt)
            rudder, stern, rpm = sim.actuators()
            out[k] = (s.t, s.theta, s.psi, s.q, s.r, s.u, tau1, tau5, tau6, theta_step,
                      psi_step, *cmd, rudder, stern, rpm)  # fmt: skip
            if k < n:
                sim.step(tau1, tau5, tau6)
                cmd = sim.last_allocation.fins  # type: ignore[union-attr]
        limit = sim.allocator.fins[0].limit
    return out, limit  # type: ignore[return-value]


def rise_time(t: np.ndarray, y: np.ndarray, step: float) -> float:
    """10 % -> 90 % of the step (s); inf if 90 % is never reached."""
    frac = y / step
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    if not len(i90):
        return math.inf
    return float(t[i90[0]] - t[i10[0]])


def metrics_of(rows: np.ndarray, limit: float) -> dict[str, dict[str, float]]:
    t = rows[:, 0]
    out = {}
    for angle, col, sp_col, fin_col in (("psi", 2, 10, 13), ("theta", 1, 9, 14)):
        sp = float(rows[0, sp_col])
        m = step_metrics(t, sp - rows[:, col], sp)
        fin = np.abs(rows[:, fin_col])
        dt = float(t[1] - t[0])
        m |= {
            "rise_time": rise_time(t, rows[:, col], sp),
            "peak_fin_deg": math.degrees(float(fin.max())),
            "time_at_fin_limit_s": float(np.sum(fin >= limit - LIMIT_TOL)) * dt,
        }
        out[angle] = m
    return out


def study(
    surge_speed: float = SURGE_SPEED,
    duration: float = DURATION,
    psi_step: float = PSI_STEP,
    theta_step: float = THETA_STEP,
) -> dict[str, object]:
    """FLC, the paper's PD and the tuned PD on the REMUS: metrics and rows per controller."""
    every = controllers()
    metrics, rows = {}, {}
    for name in STUDY_CONTROLLERS:
        r, limit = simulate(*every[name], surge_speed, duration, psi_step, theta_step)
        metrics[name], rows[name] = metrics_of(r, limit), r
    return {
        "vehicle": "remus100",
        "actuation": "fins",
        "surge_speed": surge_speed,
        "duration": duration,
        "steps": {"psi": psi_step, "theta": theta_step},
        "metrics": metrics,
        "rows": rows,
    }


def table_markdown(result: dict) -> str:
    """The step-response table (one row per controller and angle)."""
    s = result["steps"]
    lines = [
        f"REMUS 100 on fins at {result['surge_speed']:g} m/s: psi_d = {s['psi']:g} rad, "
        f"theta_d = {s['theta']:g} rad at t = 0, {result['duration']:g} s",
        "",
        "| controller | angle | rise time (s) | overshoot | settling, 5 % (s) | "
        "steady-state error (rad) | peak fin angle (deg) | time at the fin limit (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, per in result["metrics"].items():
        for angle in ("psi", "theta"):
            m = per[angle]
            lines.append(
                f"| {name} | {angle} | {m['rise_time']:.2f} | {100 * m['overshoot']:.1f} % | "
                f"{m['response_time']:.2f} | {m['steady_state_error']:.4f} | "
                f"{m['peak_fin_deg']:.1f} | {m['time_at_fin_limit_s']:.2f} |"
            )
    return "\n".join(lines) + "\n"
