"""Preliminary calibration of the FLC input scaling on the paper's decoupled 1-DOF models.

Models (paper Eq. 13 at zero surge speed, restoring moment 0 as in the literal parameters):

    pitch:  m55 qdot = -Mq q - Mqq |q| q + tau5,   thetadot = q
    yaw:    m66 rdot = -Nr r - Nrr |r| r + tau6,   psidot = r / cos(theta), theta = 0

with m55 = m66 = 80, Mq = Nr = 50, Mqq = Nrr = 100. The controller runs every 0.01 s (zero-order
hold; the plant is integrated with RK4 at 0.0025 s), for 10 s, on the steps theta_d = 0.52 rad
and psi_d = 0.57 rad from rest at 0. The error rate given to the controllers is the measured one,
``de/dt = 0 - rate`` (see ``control.pd``).

``python -m control.calibrate_1dof`` runs a seeded ``scipy.optimize.differential_evolution``
over (gain_e, gain_de) per axis, minimising :func:`control.step_metrics.itae_objective`, and
prints the metrics of the PD, the literal FLC and the calibrated FLC. The values it finds are the
``CALIBRATED_*_SCALING`` constants in ``control.fuzzy``.

``--controller pd`` tunes the PD's (Kp, Kd) on equal terms: the same optimiser, seed, budget
(popsize 12, maxiter 60, polish), objective and training steps, over a box as wide relative to
the paper's gains as the FLC's. The values it finds are the ``TUNED_PD_*`` constants in
``control.pd``. scipy is imported lazily, only here.
"""

from __future__ import annotations

import argparse
import functools
import math
from collections.abc import Callable

import numpy as np

from control.fuzzy import FuzzyController
from control.pd import PDController
from control.step_metrics import itae_objective, step_metrics

__all__ = [
    "AXES",
    "SET_POINTS",
    "calibrate",
    "evaluate",
    "main",
    "metrics_table",
    "simulate_1dof",
]

INERTIA = 80.0
LINEAR_DAMPING = 50.0
QUADRATIC_DAMPING = 100.0
DT_CONTROL = 0.01
SUBSTEPS = 4
DURATION = 10.0
SET_POINTS = {"theta": 0.52, "psi": 0.57}
AXES = ("theta", "psi")
#: Search box for the FLC's (gain_e, gain_de).
BOUNDS = ((0.2, 30.0), (0.05, 30.0))
#: Search box for the PD's (Kp, Kd): wide enough that no tuned gain sits on its edge.
PD_BOUNDS = ((100.0, 30000.0), (1.0, 3000.0))


def simulate_1dof(
    ctrl: Callable[[float, float], float],
    set_point: float,
    duration: float = DURATION,
    dt: float = DT_CONTROL,
    substeps: int = SUBSTEPS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-loop step from rest: returns (t, angle, torque) sampled at the control period."""
    n = round(duration / dt)
    h = dt / substeps
    m, d1, d2 = INERTIA, LINEAR_DAMPING, QUADRATIC_DAMPING
    ang = 0.0
    rate = 0.0
    angles = [0.0] * (n + 1)
    torques = [0.0] * (n + 1)

    def acc(w: float, tau: float) -> float:
        return (tau - d1 * w - d2 * abs(w) * w) / m

    for k in range(n + 1):
        angles[k] = ang
        tau = ctrl(set_point - ang, -rate)
        torques[k] = tau
        if k == n:
            break
        for _ in range(substeps):
            k1w = acc(rate, tau)
            k2w = acc(rate + 0.5 * h * k1w, tau)
            k3w = acc(rate + 0.5 * h * k2w, tau)
            k4w = acc(rate + h * k3w, tau)
            ang += (
                h
                * (
                    rate
                    + 2.0 * (rate + 0.5 * h * k1w)
                    + 2.0 * (rate + 0.5 * h * k2w)
                    + (rate + h * k3w)
                )
                / 6.0
            )
            rate += h * (k1w + 2.0 * k2w + 2.0 * k3w + k4w) / 6.0
    t = np.arange(n + 1) * dt
    return t, np.asarray(angles), np.asarray(torques)


def evaluate(ctrl: Callable[[float, float], float], axis: str) -> dict:
    """Table 2 metrics of ``ctrl`` on the 1-DOF model of ``axis`` ("theta" or "psi")."""
    sp = SET_POINTS[axis]
    t, y, _ = simulate_1dof(ctrl, sp)
    return step_metrics(t, sp - y, sp)


def _flc(axis: str, gains: tuple[float, float], **kw) -> FuzzyController:
    make = FuzzyController.paper_pitch if axis == "theta" else FuzzyController.paper_yaw
    return make(gain_e=float(gains[0]), gain_de=float(gains[1]), **kw)


#: The paper's Table 2 FLC (overshoot D, response time T_r), for ``objective="paper"``.
PAPER_FLC = {"psi": (0.1271, 3.88), "theta": (0.0048, 1.52)}


def _pd(axis: str, gains: tuple[float, float]) -> PDController:
    base = PDController.paper_pitch() if axis == "theta" else PDController.paper_yaw()
    return PDController(float(gains[0]), float(gains[1]), base.limit, base.wrap_error)


def objective(
    gains: np.ndarray, axis: str, kind: str = "itae", controller: str = "flc", **kw
) -> float:
    """``kind="itae"``: :func:`itae_objective` (the calibration). ``kind="paper"``: squared
    relative distance of (D, T_r) to the paper's FLC (an identification, for comparison)."""
    sp = SET_POINTS[axis]
    g = (gains[0], gains[1])
    ctrl = _pd(axis, g) if controller == "pd" else _flc(axis, g, **kw)
    t, y, _ = simulate_1dof(ctrl, sp)
    if kind == "itae":
        return itae_objective(t, sp - y, sp)
    m = step_metrics(t, sp - y, sp)
    if not math.isfinite(m["response_time"]):
        return 1e3
    d, tr = PAPER_FLC[axis]
    return ((m["overshoot"] - d) / max(d, 0.02)) ** 2 + ((m["response_time"] - tr) / tr) ** 2


def calibrate(
    axis: str,
    seed: int = 0,
    maxiter: int = 60,
    popsize: int = 12,
    kind: str = "itae",
    controller: str = "flc",
    **kw,
) -> tuple:
    """Seeded differential evolution over the FLC's (gain_e, gain_de) or the PD's (Kp, Kd);
    returns (gains, objective). Both get the same optimiser, seed and budget."""
    from scipy.optimize import differential_evolution

    res = differential_evolution(
        functools.partial(objective, axis=axis, kind=kind, controller=controller, **kw),
        PD_BOUNDS if controller == "pd" else BOUNDS,
        seed=seed,
        maxiter=maxiter,
        popsize=popsize,
        tol=1e-8,
        polish=True,
        updating="immediate",
        workers=1,
    )
    return (float(res.x[0]), float(res.x[1])), float(res.fun)


def metrics_table(rows: dict[str, dict[str, dict]]) -> str:
    """Markdown table like the paper's Table 2 from {controller: {axis: metrics}}."""
    head = (
        "| controller | MSE psi | e_ss psi | D psi | T_r psi (s) | MSE theta | e_ss theta "
        "| D theta | T_r theta (s) |\n|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for name, r in rows.items():
        cells = []
        for axis in ("psi", "theta"):
            m = r[axis]
            cells += [
                f"{m['mse']:.4e}",
                f"{m['steady_state_error']:.4e}",
                f"{m['overshoot']:.4f}",
                f"{m['response_time']:.2f}" if math.isfinite(m["response_time"]) else "never",
            ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--maxiter", type=int, default=60)
    ap.add_argument("--objective", choices=("itae", "paper"), default="itae")
    ap.add_argument("--controller", choices=("flc", "pd"), default="flc", help="what to tune")
    ap.add_argument("--no-search", action="store_true", help="only report the current constants")
    args = ap.parse_args(argv)
    rows: dict[str, dict[str, dict]] = {
        "pd": {}, "pd_tuned": {}, "flc_literal": {}, "flc_calibrated": {}
    }  # fmt: skip
    pds = {"theta": PDController.paper_pitch(), "psi": PDController.paper_yaw()}
    tuned = {"theta": PDController.tuned_pitch(), "psi": PDController.tuned_yaw()}
    lits = {"theta": FuzzyController.paper_pitch(), "psi": FuzzyController.paper_yaw()}
    cals = {"theta": FuzzyController.calibrated_pitch(), "psi": FuzzyController.calibrated_yaw()}
    for axis in AXES:
        rows["pd"][axis] = evaluate(pds[axis], axis)
        rows["pd_tuned"][axis] = evaluate(tuned[axis], axis)
        rows["flc_literal"][axis] = evaluate(lits[axis], axis)
        rows["flc_calibrated"][axis] = evaluate(cals[axis], axis)
        if not args.no_search:
            gains, fun = calibrate(
                axis, seed=args.seed, maxiter=args.maxiter, kind=args.objective,
                controller=args.controller,
            )  # fmt: skip
            names = ("kp", "kd") if args.controller == "pd" else ("gain_e", "gain_de")
            print(
                f"{axis}: {names[0]}={gains[0]:.6g} {names[1]}={gains[1]:.6g} objective={fun:.6g}"
            )
            make = _pd if args.controller == "pd" else _flc
            rows[f"{args.controller}_search_{axis}"] = {
                a: evaluate(make(a, gains), a) for a in AXES
            }
    print(metrics_table(rows))


if __name__ == "__main__":
    main()
