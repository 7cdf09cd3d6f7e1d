"""One control period of N vehicles' autopilot in one compiled call: guidance, attitude, surge.

    from control.autopilot_compiled import BatchAutopilot
    autopilot = BatchAutopilot(guidance, pitch, yaw, surge)  # LOS, 2 Attitude, Surge batches
    ctrl = autopilot.step(states, dt)  # (N, 13) BatchSimulator.states() -> (N, 3) tau1 tau5 tau6

is, bit for bit, the numpy batch (:mod:`control.batched`) as :func:`step_numpy` calls it::

    cmd = guidance.update(states[:, 1:4])
    ctrl[:, 2] = yaw(cmd.psi_d - psi, -r / np.cos(theta))
    ctrl[:, 1] = pitch(cmd.theta_d - theta, -q)
    ctrl[:, 0] = surge.update(u, dt)

The compiled kernel (``control/_autopilot.c``, ``KERNEL == "c"``) repeats the batch's
arithmetic per vehicle in the same order, with the libm functions numpy calls here; without it
(``KERNEL == "python"``) :meth:`BatchAutopilot.step` runs :func:`step_numpy` on the batches.
The batches are read once, at construction (parameters and current states), and not advanced:
the autopilot keeps its own states (``index``, ``done``, ``h``, ``v``, ``integral``) and the
last command's fields (``command``). ``u_d`` is a writable (N,) view, as ``SurgeBatch.u_d``.
"""

from __future__ import annotations

import math

import numpy as np

from control.fuzzy_batch import FuzzyBatch
from control.los_batch import L2_SAFE, LOSBatch, LOSBatchCommand
from control.pd_batch import AttitudeBatch
from control.surge_batch import SurgeBatch

try:
    from control._autopilot import step as _step_c
    from control._autopilot import surge as _surge_c

    KERNEL = "c"
except ImportError:  # not built: the numpy batch itself
    _step_c = _surge_c = None
    KERNEL = "python"

__all__ = ["KERNEL", "BatchAutopilot", "step_numpy", "surge_update"]


def surge_update(surge: SurgeBatch, u: np.ndarray, dt: float) -> np.ndarray:
    """``surge.update(u, dt)`` (N,) bit for bit, in one compiled call when built: the
    integrators advance in place (``surge``'s arrays must be float64, C-contiguous)."""
    if _surge_c is None:
        return surge.update(u, dt)
    out = np.empty(surge.n)
    s = surge
    _surge_c(s.u_d, s.kp, s.ki, s.tau_min, s.tau_max, s.xu, s.xuu, s.integral,
             np.ascontiguousarray(u, dtype=np.float64), out, float(dt))  # fmt: skip
    return out


# Row layouts shared with control/_autopilot.c (its enums).
_PARAMS = ("r2", "dh", "dv", "law_dh", "law_dv", "gh", "gv", "hmax", "vmax", "sinb", "sina",
           "ud", "kp", "ki", "tmin", "tmax", "xu", "xuu")  # fmt: skip
_FLAGS = ("last", "kind", "point", "sop", "gop", "onsw")
_ON_SWITCH = {"project": 0, "keep": 1, "reset": 2}
_OUT = ("psi_d", "theta_d", "cte", "ye", "ze", "beta", "alpha")
_N_ATT = 6 + 5 + 5 + 4 + 4 + 25 + 4  # kind ge gde wrap lim min ec dc einv dinv k gke gkd kp kd


def step_numpy(
    guidance: LOSBatch,
    pitch: AttitudeBatch,
    yaw: AttitudeBatch,
    surge: SurgeBatch,
    states: np.ndarray,
    dt: float,
    ctrl: np.ndarray,
) -> LOSBatchCommand:
    """The oracle: the numpy batch's control period (``bench_batch``'s loop body)."""
    s = states
    cmd = guidance.update(s[:, 1:4])
    ctrl[:, 2] = yaw(cmd.psi_d - s[:, 6], -s[:, 12] / np.cos(s[:, 5]))
    ctrl[:, 1] = pitch(cmd.theta_d - s[:, 5], -s[:, 11])
    ctrl[:, 0] = surge.update(s[:, 7], dt)
    return cmd


def _attitude_table(batch: AttitudeBatch) -> np.ndarray:
    """(N_ATT, N): each vehicle's controller as the kernel reads it (the batches' constants)."""
    n = batch.n
    t = np.zeros((_N_ATT, n))
    if batch.flc is not None:
        f: FuzzyBatch = batch.flc
        cols = batch.flc_index
        m = len(cols)
        t[0, cols] = 0.0
        t[1, cols], t[2, cols], t[3, cols] = f._gain_e, f._gain_de, f._wrap
        t[4, cols], t[5, cols] = f._limit, f._use_min
        centres = f._centres_flat.reshape(2 * m, 5)
        inverses = f._inverses_flat.reshape(2 * m, 4)
        t[6:11, cols], t[11:16, cols] = centres[:m].T, centres[m:].T
        t[16:20, cols], t[20:24, cols] = inverses[:m].T, inverses[m:].T
        t[24:49, cols] = f._singletons_padded[5 * m :].reshape(m, 30)[:, :25].T
        if f._gauss is not None:
            g = cols[f._gauss]
            t[0, g] = 1.0
            t[49, g], t[50, g] = f._g_e_k, f._g_de_k
    if batch.pd is not None:
        p, cols = batch.pd, batch.pd_index
        t[0, cols] = 2.0
        t[3, cols], t[4, cols] = p._wrap, p.limit
        t[51, cols], t[52, cols] = p.kp, p.kd
    return t


class BatchAutopilot:
    """N vehicles' guidance, pitch and yaw controllers and surge loop; see the module doc."""

    def __init__(
        self, guidance: LOSBatch, pitch: AttitudeBatch, yaw: AttitudeBatch, surge: SurgeBatch
    ) -> None:
        n = guidance.n
        for name, b in (("pitch", pitch), ("yaw", yaw), ("surge", surge)):
            if b.n != n:
                raise ValueError(f"{name}: needs {n} vehicles (the guidance's), got {b.n}")
        self.n = n
        self._batches = (guidance, pitch, yaw, surge)
        self._guidance = guidance
        g, sb = guidance, surge
        laws = g._laws
        par = {
            "r2": g._r2, "dh": g._delta_h, "dv": g._delta_v, "gh": g._gain_h, "gv": g._gain_v,
            "hmax": g._h_max, "vmax": g._v_max,
            "law_dh": [1.0 if w is None else w.delta_h for w in laws],
            "law_dv": [1.0 if w is None else w.delta_v for w in laws],
            "sinb": [0.0 if w is None else math.sin(w.beta_max) for w in laws],
            "sina": [0.0 if w is None else math.sin(w.alpha_max) for w in laws],
            "ud": sb.u_d, "kp": sb.kp, "ki": sb.ki, "tmin": sb.tau_min, "tmax": sb.tau_max,
            "xu": sb.xu, "xuu": sb.xuu,
        }  # fmt: skip
        self._params = np.array([np.asarray(par[k], dtype=np.float64) for k in _PARAMS])
        kind = np.where(g._ilos, 1, np.where(g._alos, 2, 0))
        flags = {
            "last": g._last, "kind": kind, "point": g._point_mode, "sop": g._switch_on_pass,
            "gop": g._goal_on_pass,
            "onsw": [0 if w is None else _ON_SWITCH[w.on_switch] for w in laws],
        }  # fmt: skip
        self._flags = np.array([np.asarray(flags[k], dtype=np.int64) for k in _FLAGS])
        self._pitch = _attitude_table(pitch)
        self._yaw = _attitude_table(yaw)
        self._fstate = np.array([g.h, g.v, sb.integral], dtype=np.float64)
        self._istate = np.array([g.index, g.done], dtype=np.int64)
        self._out = np.zeros((len(_OUT), n))
        self._ctrl = np.zeros((n, 3))
        self._table = np.ascontiguousarray(g._table)
        self._built = bool(g._built.all())
        self.u_d = self._params[_PARAMS.index("ud")]  # a view: the caller may set it

    @property
    def index(self) -> np.ndarray:
        return self._istate[0].astype(np.intp)

    @property
    def done(self) -> np.ndarray:
        return self._istate[1] != 0

    @property
    def h(self) -> np.ndarray:
        return self._fstate[0].copy()

    @property
    def v(self) -> np.ndarray:
        return self._fstate[1].copy()

    @property
    def integral(self) -> np.ndarray:
        return self._fstate[2].copy()

    @property
    def command(self) -> dict[str, np.ndarray]:
        """The last step's psi_d, theta_d, cte, ye, ze, beta, alpha (copies)."""
        return {k: self._out[i].copy() for i, k in enumerate(_OUT)}

    def step(
        self, states: np.ndarray, dt: float, los_dt: float | np.ndarray | None = None
    ) -> np.ndarray:
        """(N, 3) controls for the (N, 13) ``states``; ``dt`` the surge loop's step (s),
        ``los_dt`` overrides the guidances' own. The returned array is reused next call."""
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt!r}")
        s = np.ascontiguousarray(states, dtype=np.float64)
        if s.shape != (self.n, 13):
            raise ValueError(f"states must have shape ({self.n}, 13), got {s.shape}")
        g = self._guidance
        if not self._built:  # vehicles without a start: segment 0 from the first position
            for k in np.flatnonzero(~g._built):
                g._build(k, (float(s[k, 1]), float(s[k, 2]), float(s[k, 3])))
            self._table = np.ascontiguousarray(g._table)
            self._built = True
        step_dt = g.dt if los_dt is None else np.broadcast_to(np.asarray(los_dt, float), self.n)
        step_dt = np.ascontiguousarray(step_dt, dtype=np.float64)
        if _step_c is None:
            return self._step_numpy(s, float(dt), step_dt)
        arrays = (self._table, self._params, self._flags, self._pitch, self._yaw)
        _step_c(g._stride, *arrays, self._fstate, self._istate, self._out, step_dt, s,
                self._ctrl, float(dt))  # fmt: skip
        return self._ctrl

    def _step_numpy(self, s: np.ndarray, dt: float, los_dt: np.ndarray) -> np.ndarray:
        """The fallback: the numpy batches advanced in this autopilot's states."""
        g, pitch, yaw, sb = self._batches
        g.index[:], g.done[:] = self._istate[0], self._istate[1] != 0
        g.h, g.v = self._fstate[0].copy(), self._fstate[1].copy()
        sb.integral, sb.u_d = self._fstate[2].copy(), self.u_d
        pt = s[:, 1:4].T
        seg, to_end = g._switch(pt)
        cmd = g._command(seg, pt, to_end, los_dt)
        self._ctrl[:, 2] = yaw(cmd.psi_d - s[:, 6], -s[:, 12] / np.cos(s[:, 5]))
        self._ctrl[:, 1] = pitch(cmd.theta_d - s[:, 5], -s[:, 11])
        self._ctrl[:, 0] = sb.update(s[:, 7], dt)
        self._istate[0], self._istate[1] = g.index, g.done
        self._fstate[:] = (g.h, g.v, sb.integral)
        fields = (cmd.psi_d, cmd.theta_d, cmd.cross_track_error, cmd.cross_track_horizontal,
                  cmd.cross_track_vertical, cmd.beta_hat, cmd.alpha_hat)  # fmt: skip
        self._out[:] = fields
        return self._ctrl


assert L2_SAFE == 16  # the table's row count the kernel assumes (17 rows)
