"""Independent integration of the paper's model, Eq. 7 + Eq. 13: the test oracle.

It is written from the paper's scalar equations (not from ``hydrodynamics.py`` or the
MuJoCo kernels) and integrated with scipy's DOP853 at tight tolerances, restarting at
every input change so the piecewise-constant input never sits inside a step.
State: [x, y, z, theta, psi, u, v, w, q, r] (NED, radians, FRD body velocities).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from .hydrodynamics import HydroParams


def paper_rhs(state: np.ndarray, tau: tuple[float, float, float], p: HydroParams) -> np.ndarray:
    _, _, _, theta, psi, u, v, w, q, r = state
    m11, m22, m33, _, m55, m66 = p.mass_total
    Xu, Yv, Zw, _, Mq, Nr = p.damping_linear
    Xuu, Yvv, Zww, _, Mqq, Nrr = p.damping_quadratic
    zG_W_zB_B = p.z_gravity * p.weight - p.z_buoyancy * p.buoyancy
    tau1, tau5, tau6 = tau
    cps, sps, cth, sth = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    return np.array(
        [
            # Eq. 7 (roll neglected)
            u * cps * cth - v * sps + w * cps * sth,
            u * sps * cth + v * cps + w * sps * sth,
            -u * sth + w * cth,
            q,
            r / cth,
            # Eq. 13
            (m22 * v * r - m33 * w * q - Xu * u - Xuu * abs(u) * u + tau1) / m11,
            (-m11 * u * r - Yv * v - Yvv * abs(v) * v) / m22,
            (m11 * u * q - Zw * w - Zww * abs(w) * w) / m33,
            ((m33 - m11) * u * w - Mq * q - Mqq * abs(q) * q - zG_W_zB_B * sth + tau5) / m55,
            ((m11 - m22) * u * v - Nr * r - Nrr * abs(r) * r + tau6) / m66,
        ]
    )


def simulate_reference(
    params: HydroParams,
    input_times: np.ndarray,
    inputs: np.ndarray,
    sample_dt: float,
    duration: float,
    initial_state: np.ndarray | None = None,
    rtol: float = 1e-11,
    atol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate from ``initial_state`` (rest at the origin by default).

    ``inputs[i]`` = (tau1, tau5, tau6) holds from ``input_times[i]`` to the next knot (the
    last one to the end). Returns (t, states) sampled every ``sample_dt`` including t = 0.
    """
    knots = np.asarray(input_times, dtype=float)
    taus = np.asarray(inputs, dtype=float)
    n = round(duration / sample_dt)
    t_out = np.arange(n + 1) * sample_dt
    out = np.empty((n + 1, 10))
    y = np.zeros(10) if initial_state is None else np.asarray(initial_state, dtype=float)
    edges = np.concatenate([np.clip(knots, 0.0, duration), [duration]])
    out[0] = y
    t0 = 0.0
    for i in range(len(knots)):
        t1 = edges[i + 1]
        if t1 <= t0:
            continue
        tau = tuple(taus[i])
        mask = (t_out > t0 + 1e-12) & (t_out <= t1 + 1e-12)
        t_eval = np.union1d(t_out[mask], [t1])
        sol = solve_ivp(
            lambda _t, s, tau=tau: paper_rhs(s, tau, params),
            (t0, t1),
            y,
            method="DOP853",
            t_eval=t_eval,
            rtol=rtol,
            atol=atol,
        )
        if not sol.success:
            raise RuntimeError(f"reference integration failed at t = {t0}: {sol.message}")
        out[mask] = sol.y.T[np.searchsorted(t_eval, t_out[mask])]
        y = sol.y[:, -1]
        t0 = t1
    return t_out, out
