"""The paper's step-response experiment (Section 5.2, Table 2, Figures 4-6) on MuJoCo.

Both set points are applied at t = 0 to a vehicle at rest: psi_d = 0.57 rad and
theta_d = 0.52 rad, for 10 s. Surge condition: tau1 = 0 by default, so the attitude loops
act alone, as in the paper's decoupled pitch and yaw equations; ``surge_speed`` > 0 holds a
cruise speed with the surge loop instead (the Munk moment then couples pitch and heave).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from control import FuzzyController, PDController, SurgeController
from control.step_metrics import itae_objective, step_metrics

from ..vehicle.model import VehicleConfig
from ..vehicle.simulator import Simulator

PSI_STEP = 0.57
THETA_STEP = 0.52
DURATION = 10.0
COLUMNS = ("t", "theta", "psi", "q", "r", "u", "tau1", "tau5", "tau6", "theta_d", "psi_d")

# Table 2 of the paper (MSE as printed; see table.md for why they cannot be right).
PAPER_TABLE2 = {
    "flc": {
        "psi": {
            "mse": 9.2379e-11,
            "steady_state_error": -3.0409e-04,
            "overshoot": 0.1271,
            "response_time": 3.88,
        },
        "theta": {
            "mse": 1.4955e-08,
            "steady_state_error": -0.0039,
            "overshoot": 0.0048,
            "response_time": 1.52,
        },
    },
    "pd": {
        "psi": {
            "mse": 1.1407e-10,
            "steady_state_error": 3.3792e-04,
            "overshoot": 0.2889,
            "response_time": 2.42,
        },
        "theta": {
            "mse": 2.9002e-08,
            "steady_state_error": -0.0054,
            "overshoot": 0.0397,
            "response_time": 1.12,
        },
    },
}

Controller = Callable[[float, float], float]


def controllers() -> dict[str, tuple[Controller, Controller]]:
    """name -> (pitch, yaw) controllers of the experiment. ``flc`` and ``pd_tuned`` were tuned
    on equal terms (control.calibrate_1dof: same optimiser, objective, budget and steps)."""
    return {
        "flc": (FuzzyController.calibrated_pitch(), FuzzyController.calibrated_yaw()),
        "flc_literal": (FuzzyController.paper_pitch(), FuzzyController.paper_yaw()),
        "pd": (PDController.paper_pitch(), PDController.paper_yaw()),
        "pd_tuned": (PDController.tuned_pitch(), PDController.tuned_yaw()),
    }


def simulate_step(
    pitch: Controller,
    yaw: Controller,
    dof: int = 5,
    surge_speed: float = 0.0,
    duration: float = DURATION,
    control_dt: float = 0.01,
    sim: Simulator | None = None,
    psi_step: float = PSI_STEP,
    theta_step: float = THETA_STEP,
) -> np.ndarray:
    """Rows of ``COLUMNS``, one per control step, from rest at 5 m depth."""
    own = sim is None
    sim = sim or Simulator(VehicleConfig(dof=dof), control_dt=control_dt)  # type: ignore[arg-type]
    try:
        sim.reset((0.0, 0.0, 5.0), body_velocity=(surge_speed, 0, 0, 0, 0, 0))
        lo, hi = sim.ctrl_range[0]
        surge = SurgeController(u_d=surge_speed, tau_min=float(lo), tau_max=float(hi))
        n = round(duration / control_dt)
        out = np.empty((n + 1, len(COLUMNS)))
        for k in range(n + 1):
            s = sim.state()
            tau6 = yaw(psi_step - s.psi, -s.r / math.cos(s.theta))
            tau5 = pitch(theta_step - s.theta, -s.q)
            tau1 = surge.update(s.u, control_dt) if surge_speed > 0 else 0.0
            out[k] = (s.t, s.theta, s.psi, s.q, s.r, s.u, tau1, tau5, tau6, theta_step, psi_step)
            if k < n:
                sim.step(tau1, tau5, tau6)
        return out
    finally:
        if own:
            sim.close()


TORQUE_LIMIT = 200.0  # N m, both attitude axes (the MJCF's ctrlrange)


def metrics_of(rows: np.ndarray) -> dict[str, dict[str, float]]:
    """Table 2 metrics per angle, plus the torque it took: peak |tau| and the fraction of
    steps at the limit."""
    t = rows[:, 0]
    out = {}
    for angle, col, sp_col, tau_col in (("psi", 2, 10, 8), ("theta", 1, 9, 7)):
        sp = float(rows[0, sp_col])
        m = step_metrics(t, sp - rows[:, col], sp)
        tau = np.abs(rows[:, tau_col])
        m["peak_torque"] = float(tau.max())
        m["saturation_fraction"] = float(np.mean(tau >= TORQUE_LIMIT - 1e-6))
        out[angle] = m
    return out


def objective(rows: np.ndarray, axis: str) -> float:
    """The tuning objective on one axis: ITAE plus overshoot and steady-state penalties."""
    t = rows[:, 0]
    if axis == "psi":
        return itae_objective(t, PSI_STEP - rows[:, 2], PSI_STEP)
    return itae_objective(t, THETA_STEP - rows[:, 1], THETA_STEP)


def run_experiment(
    dof: int = 5,
    surge_speed: float = 0.0,
    psi_step: float = PSI_STEP,
    theta_step: float = THETA_STEP,
) -> dict[str, object]:
    """Every controller's trajectory and metrics on one pair of steps (the paper's by default)."""
    results: dict[str, object] = {}
    for name, (pitch, yaw) in controllers().items():
        rows = simulate_step(pitch, yaw, dof=dof, surge_speed=surge_speed, psi_step=psi_step,
                             theta_step=theta_step)  # fmt: skip
        results[name] = {"rows": rows, "metrics": metrics_of(rows)}
    return results


def claims(metrics: dict[str, dict[str, dict[str, float]]]) -> dict[str, bool]:
    """The paper's claims, checked on our metrics (flc = calibrated)."""
    f, p = metrics["flc"], metrics["pd"]
    return {
        "flc_overshoot_below_pd_psi": f["psi"]["overshoot"] < p["psi"]["overshoot"],
        "flc_overshoot_below_pd_theta": f["theta"]["overshoot"] < p["theta"]["overshoot"],
        "pd_faster_psi": p["psi"]["response_time"] < f["psi"]["response_time"],
        "pd_faster_theta": p["theta"]["response_time"] < f["theta"]["response_time"],
        "steady_state_within_0.01": all(
            abs(m[a]["steady_state_error"]) <= 0.01 for m in (f, p) for a in ("psi", "theta")
        ),
    }
