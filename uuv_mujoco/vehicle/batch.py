"""Many vehicles stepped together on a thread pool, each bit-identical to stepping it alone.

``BatchSimulator`` takes existing ``Simulator``s (each its own MjModel/MjData, the plugin
backend, one common control period) and runs ``Simulator.step``'s loop for all of them in the
C extension ``_batch_step``: the controls are written, every vehicle runs its substeps of
``mj_step`` on a persistent pthread pool with the GIL released, and the contacts of each
substep are copied into a per-vehicle buffer. A vehicle's doubles depend only on its own
model and data, so which thread steps it changes nothing.

The divergence checks are ``Simulator.step``'s. The C side flags each vehicle that could
have diverged (a superset: non-finite sums, a speed bound, changed warning counters); only
the flagged ones are checked here, with the simulator's own arithmetic.

The python backend serialises every simulator on one global callback, so it is refused.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence

import mujoco  # noqa: F401  (loads libmujoco before the extension that links it)
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _batch_step
from .simulator import _WATCHED_WARNINGS, MAX_SPEED, SimulationDivergedError, Simulator

FloatArray = NDArray[np.float64]
STATE_FIELDS = ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
_QPOS, _QVEL = 1, 8  # columns of the raw rows: time, qpos[0:7], qvel[0:6]
_NRAW = 14


class BatchSimulator:
    """Vehicles stepped as one: ``step(ctrl)`` with ``ctrl`` (N, 3) of (tau1, tau5, tau6).

    The simulators stay usable on their own (``reset``, ``set_current``, ``state``); just
    do not step one from another thread while the batch steps. ``nthread`` counts the
    calling thread (default: one per CPU, at most one per vehicle).
    """

    def __init__(self, sims: Sequence[Simulator], nthread: int | None = None) -> None:
        sims = list(sims)
        if not sims:
            raise ValueError("sims: at least one Simulator is needed, got an empty sequence")
        for i, sim in enumerate(sims):
            if not isinstance(sim, Simulator):
                raise ValueError(f"sims[{i}]: expected a Simulator, got {type(sim).__name__}")
            if sim.config.hydro_backend != "plugin":
                raise ValueError(
                    f"sims[{i}]: uses the {sim.config.hydro_backend!r} hydrodynamics backend; "
                    "only 'plugin' simulators can be stepped in parallel"
                )
            if sim.control_dt != sims[0].control_dt:
                raise ValueError(
                    f"sims[{i}]: control_dt {sim.control_dt} differs from sims[0]'s "
                    f"{sims[0].control_dt}; all vehicles must share one control period"
                )
        if nthread is None:
            nthread = os.cpu_count() or 1
        if isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1:
            raise ValueError(f"nthread must be a positive int, got {nthread!r}")
        self.sims = sims
        self.control_dt = sims[0].control_dt
        self._batch = _batch_step.Batch(
            [s.model._address for s in sims],
            [s.data._address for s in sims],
            [s.n_substeps for s in sims],
            [tuple(s.actuator_ids) for s in sims],
            nthread,
            tuple(sims),  # the extension keeps the models and datas alive through these
        )
        n = len(sims)
        self._ctrl = np.zeros((n, 3))
        self._out = np.zeros((n, 3))  # per vehicle: may have diverged, warning total, contacts
        # The simulators' warning totals as of the last check: a stale entry (a simulator
        # reset or stepped alone since) only sends that vehicle through the exact check.
        self._totals = np.array([float(s._warning_total) for s in sims])
        self._no_divergence = np.zeros(n, dtype=bool)
        self._raw = np.zeros((n, _NRAW))
        # Each simulator's own list (kept and filled in place, never rebound).
        self._contact_lists = [s.substep_contacts for s in sims]
        self._dof5 = np.array([s.dof == 5 for s in sims])
        self._idx5, self._idx6 = np.flatnonzero(self._dof5), np.flatnonzero(~self._dof5)
        self.divergence: dict[int, str] = {}  # vehicle index -> why, of the last step
        self._look = 0  # vehicles the last step's C side asked to look at

    @property
    def n_vehicles(self) -> int:
        return len(self.sims)

    @property
    def nthread(self) -> int:
        """Threads that step, the caller's included."""
        return int(self._batch.nthread)

    @property
    def substep_contacts(self) -> list[list[tuple[float, int, int]]]:
        """Each vehicle's ``Simulator.substep_contacts`` of the last step (its own list)."""
        return [s.substep_contacts for s in self.sims]

    @property
    def touched(self) -> bool:
        """Whether any vehicle recorded a contact in the last step."""
        return bool(self._look) and bool(self._out[:, 2].any())

    @property
    def contact_counts(self) -> FloatArray:
        """(N,) how many contacts each vehicle recorded in the last step (a view: read it
        before the next step), so a caller visits only the vehicles that touched."""
        return self._out[:, 2]

    # -- lifecycle ---------------------------------------------------------------------
    def close(self) -> None:
        """Join the pool's threads; the simulators stay open (they are the caller's)."""
        self._batch.close()

    def __enter__(self) -> BatchSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- per-vehicle settings ----------------------------------------------------------
    def set_currents(self, currents_ned: ArrayLike) -> None:
        """Water velocity (NED, m/s) per vehicle: an (N, 3) array."""
        for sim, current in zip(self.sims, self._rows(currents_ned, "currents_ned"), strict=True):
            sim.set_current(current)

    def set_external_forces(self, forces_body: ArrayLike) -> None:
        """Constant extra body force [X, Y, Z] (FRD, N) per vehicle: an (N, 3) array."""
        for sim, force in zip(self.sims, self._rows(forces_body, "forces_body"), strict=True):
            sim.set_external_force(force)

    def _rows(self, values: ArrayLike, name: str) -> list[list[float]]:
        a = np.asarray(values, dtype=float)
        if a.shape != (self.n_vehicles, 3):
            raise ValueError(f"{name}: expected shape ({self.n_vehicles}, 3), got {a.shape}")
        return a.tolist()

    # -- stepping ----------------------------------------------------------------------
    def step(self, ctrl: ArrayLike, raise_on_divergence: bool = True) -> NDArray[np.bool_]:
        """Hold each vehicle's (tau1, tau5, tau6) for one control period; all step.

        Returns the per-vehicle diverged mask. With ``raise_on_divergence`` a diverged
        vehicle raises ``SimulationDivergedError`` naming its index, after every vehicle
        has stepped; without it the caller decides (reset the diverged ones, say).
        """
        c = self._ctrl
        shape = np.shape(ctrl)
        if shape != c.shape:  # checked first: assigning would broadcast a (3,) ctrl
            raise ValueError(f"ctrl: expected shape ({self.n_vehicles}, 3), got {shape}")
        try:
            c[...] = ctrl  # a copy, so the caller's array may have any layout or dtype
        except (ValueError, TypeError) as exc:
            raise ValueError(f"ctrl: expected numbers, {exc}") from None
        out = self._out
        look = self._batch.step(c, out, self._totals)  # flagged, touched or new warnings
        self._look = look
        self._copy_contacts(out[:, 2], look > 0)
        self.divergence = {}
        if not look:  # the usual step
            return self._no_divergence.copy()
        flagged = (out[:, 0] != 0.0) | (out[:, 1] != self._totals)
        mask = np.zeros(self.n_vehicles, dtype=bool)
        for i in np.flatnonzero(flagged).tolist():
            sim = self.sims[i]
            why = _divergence(sim)
            self._totals[i] = sim._warning_total
            if why is not None:
                mask[i] = True
                self.divergence[i] = why
        if raise_on_divergence and self.divergence:
            i, why = next(iter(self.divergence.items()))
            sim = self.sims[i]
            raise SimulationDivergedError(
                f"vehicle {i} (of diverged {sorted(self.divergence)}): "
                f"{sim.divergence_message(why)}"
            )
        return mask

    def _copy_contacts(self, counts: FloatArray, maybe: bool = True) -> None:
        # Most steps touch nothing: no contact now (``maybe`` False says so) and none left
        # from the last step.
        if not ((maybe and counts.any()) or any(self._contact_lists)):
            return
        batch = self._batch
        for i, (sim, count) in enumerate(zip(self.sims, counts.tolist(), strict=True)):
            seen = sim.substep_contacts  # a list's count, not numpy scalars: ~5x cheaper
            if count:
                seen[:] = batch.contacts(i)
            elif seen:
                seen.clear()

    # -- state -------------------------------------------------------------------------
    def raw_states(self, out: FloatArray) -> FloatArray:
        """Fill ``out`` (N, 14) with each vehicle's time, qpos[0:7] and qvel[0:6] (zero
        padded) and return it."""
        self._batch.raw_states(out)
        return out

    def states(self, out: FloatArray | None = None) -> FloatArray:
        """(N, 13) [t, x, y, z, phi, theta, psi, u, v, w, p, q, r], equal bit for bit to
        ``[sim.state() for sim in sims]``: the same operations in the same order, on arrays
        (numpy's float64 sin/cos/atan2/asin are libm's here; the tests compare the bits).
        ``out``: a C-contiguous (N, 13) float64 array to fill instead of a new one."""
        if out is None:
            out = np.empty((self.n_vehicles, 13))
        if not self._idx6.size:  # all 5-DOF (the common case): in C, _states_5dof's order
            self._batch.states5(out)
            return out
        raw = self._raw
        self._batch.raw_states(raw)
        if self._idx5.size:
            out[self._idx5] = _states_5dof(raw[self._idx5])
        if self._idx6.size:
            out[self._idx6] = _states_6dof(raw[self._idx6])
        return out


def _divergence(sim: Simulator) -> str | None:
    """``Simulator.step``'s checks after its substeps, with its arithmetic: why it diverged,
    or None (then an unwatched warning's count is taken in, as the simulator does)."""
    qpos, qvel = sim._qpos, sim._qvel
    if not math.isfinite(qpos[0] + qpos[1] + qpos[2] + sum(qvel)):
        return "non-finite state"
    if not (min(qvel) > -MAX_SPEED and max(qvel) < MAX_SPEED):
        return f"a velocity beyond {MAX_SPEED:g}"
    numbers = sim._warning_numbers
    if sum(numbers) != sim._warning_total:
        counts = [int(numbers[int(w)]) for w in _WATCHED_WARNINGS]
        for w, now, before in zip(_WATCHED_WARNINGS, counts, sim._warning_counts, strict=True):
            if now != before:
                return f"MuJoCo warning {w.name}"
        sim._warning_total = sum(numbers)
    return None


def _states_5dof(raw: FloatArray) -> FloatArray:
    """``Simulator.state`` of 5-DOF rows: ``frames.body_velocity_5dof`` on arrays."""
    x, y, z, psi, theta = raw[:, _QPOS : _QPOS + 5].T
    xd, yd, zd, psid, thd = raw[:, _QVEL : _QVEL + 5].T
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    u = cp * ct * xd + sp * ct * yd - st * zd
    v = -sp * xd + cp * yd
    w = cp * st * xd + sp * st * yd + ct * zd
    zero = np.zeros_like(x)
    return np.stack([raw[:, 0], x, y, z, zero, theta, psi, u, v, w, -st * psid, thd, ct * psid], 1)


_T = np.diag([1.0, -1.0, -1.0])


def _states_6dof(raw: FloatArray) -> FloatArray:
    """``Simulator.state`` of 6-DOF rows: ``frames.rotation_ned_from_quat_mj`` (T M T, every
    product kept, so signed zeros and NaNs come out as from the matrix products),
    ``euler_from_rotation_ned`` and ``R.T @ v`` summed in the order numpy's product sums."""
    w, x, y, z = raw[:, _QPOS + 3 : _QPOS + 7].T
    s = 2.0 / (w * w + x * x + y * y + z * z)
    m = np.empty((raw.shape[0], 3, 3))
    m[:, 0] = np.stack([1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)], 1)
    m[:, 1] = np.stack([s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)], 1)
    m[:, 2] = np.stack([s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)], 1)
    tm = _product(_T, m)
    r = _product(tm, _T)
    sin_theta = -r[:, 2, 0]
    sin_theta = np.where(sin_theta < 1.0, sin_theta, 1.0)  # min(1.0, st), NaN included
    sin_theta = np.where(sin_theta > -1.0, sin_theta, -1.0)  # max(-1.0, st)
    phi = np.arctan2(r[:, 2, 1], r[:, 2, 2])
    theta, psi = np.arcsin(sin_theta), np.arctan2(r[:, 1, 0], r[:, 0, 0])
    pos = raw[:, _QPOS : _QPOS + 3] * (1.0, -1.0, -1.0)
    v = raw[:, _QVEL : _QVEL + 3] * (1.0, -1.0, -1.0)
    nu1 = (r[:, 0, :] * v[:, 0:1] + r[:, 1, :] * v[:, 1:2]) + r[:, 2, :] * v[:, 2:3]
    w_b = raw[:, _QVEL + 3 : _QVEL + 6] * (1.0, -1.0, -1.0)
    return np.concatenate([raw[:, :1], pos, np.stack([phi, theta, psi], 1), nu1, w_b], 1)


def _product(a: FloatArray, b: FloatArray) -> FloatArray:
    """a @ b for 3x3 matrices (stacked or not) with each sum over k taken left to right."""
    a3 = np.broadcast_to(a, np.broadcast_shapes(np.shape(a), np.shape(b)))
    b3 = np.broadcast_to(b, a3.shape)
    terms = [a3[..., :, k : k + 1] * b3[..., k : k + 1, :] for k in range(3)]
    return (terms[0] + terms[1]) + terms[2]


__all__ = ["STATE_FIELDS", "BatchSimulator"]
