"""`uuv-sim tune-flc`: search the FLC input scaling factors on the MuJoCo vehicle.

The paper names SA, GA and PSO for tuning its FLC; this uses scipy's differential
evolution (seeded, so a run is reproducible) on the step-response experiment. The
objective per axis is ``control.step_metrics.itae_objective``: ITAE/|step| plus
30 x overshoot plus 100 x |steady-state error|/|step| (weights documented there).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from control import FuzzyController

from ..outputs import write_atomic
from ..vehicle.model import VehicleConfig
from ..vehicle.simulator import Simulator
from . import step_response as sr

BOUNDS = [(0.5, 30.0), (0.1, 30.0)]  # gain_e, gain_de


def tune_flc(
    out: Path,
    maxiter: int = 20,
    popsize: int = 8,
    seed: int = 0,
    quiet: bool = False,
    dof: int = 5,
) -> dict:
    sim = Simulator(VehicleConfig(dof=dof), control_dt=0.01)  # type: ignore[arg-type]
    best: dict[str, list[float]] = {}
    try:
        for axis in ("theta", "psi"):
            make = (
                FuzzyController.calibrated_pitch
                if axis == "theta"
                else (FuzzyController.calibrated_yaw)
            )

            def cost(x: np.ndarray, axis: str = axis, make=make) -> float:
                ctrl = make(gain_e=float(x[0]), gain_de=float(x[1]))
                pitch = ctrl if axis == "theta" else FuzzyController.calibrated_pitch()
                yaw = ctrl if axis == "psi" else FuzzyController.calibrated_yaw()
                return sr.objective(sr.simulate_step(pitch, yaw, sim=sim), axis)

            gen = [0]

            def report(xk: np.ndarray, convergence: float = 0.0, axis: str = axis, gen=gen) -> None:
                gen[0] += 1
                if not quiet:
                    print(
                        f"{axis}: generation {gen[0]}/{maxiter}  gains {np.round(xk, 3)}  "
                        f"objective {cost(xk):.4f}",
                        file=sys.stderr,
                        flush=True,
                    )

            res = differential_evolution(
                cost,
                BOUNDS,
                maxiter=maxiter,
                popsize=popsize,
                seed=seed,
                tol=1e-6,
                polish=False,
                callback=report,
                updating="immediate",
            )
            best[axis] = [float(v) for v in res.x]
    finally:
        sim.close()
    params = {
        "objective": "ITAE/|step| + 30 overshoot + 100 |e_ss|/|step| (control.step_metrics)",
        "pitch": FuzzyController.calibrated_pitch(
            gain_e=best["theta"][0], gain_de=best["theta"][1]
        ).to_params(),
        "yaw": FuzzyController.calibrated_yaw(
            gain_e=best["psi"][0], gain_de=best["psi"][1]
        ).to_params(),
    }
    write_atomic(out, json.dumps(params, indent=2) + "\n")
    if not quiet:
        print(f"wrote {out}: pitch gains {best['theta']}, yaw gains {best['psi']}")
    return params
