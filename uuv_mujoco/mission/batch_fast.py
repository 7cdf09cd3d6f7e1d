"""The batched flights' fast path: the autopilot compiled, the log written as arrays.

``fly_fast(flights)`` flies fresh flights (built, not yet stepped) as ``Flight.fly`` would,
but with no ``Flight.step`` in the loop: per control period one ``BatchSimulator`` read of
all the states, one ``control.autopilot_compiled`` call for every vehicle's LOS guidance,
pitch and yaw controllers and surge loop (bit-identical to the scalar objects the flight
built), and the log rows of all vehicles written with one numpy assignment. The workspace
test, the closest approach to the active waypoint, the waypoint switches, the endings (done,
time limit, left workspace, divergence) and the contacts are ``Flight.step``'s, on arrays;
the rare per-vehicle events (a waypoint passed, an ending, a contact) call the flight's own
methods, so the log, events and metrics equal ``run_mission``'s bit for bit.

It takes what ``Flight.step`` does without a per-step Python object (:func:`takes`): the
truth as the navigation (no ``[sensors]``), no perception, a constant current (set once, at
``Flight.reset``), no fins (the uuv), the plugin backend and the compiled kernel.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from control.autopilot_compiled import KERNEL, BatchAutopilot, _step_c
from control.batched import AttitudeBatch, LOSBatch, SurgeBatch

from ..vehicle.batch import BatchSimulator, _states_5dof
from .flight import Flight
from .log import COLUMNS
from .result import MissionEvent

ProgressFn = Callable[[float, float], None]

# BatchSimulator.states()'s columns.
_T, _X, _Y, _Z, _PHI, _THETA, _PSI, _U, _V, _W, _P, _Q, _R = range(13)
assert COLUMNS[11:14] == ("tau1", "tau5", "tau6") and COLUMNS[16:25] == (
    "psi_d", "theta_d", "waypoint", "cross_track", "cross_track_h", "cross_track_v",
    "current_n", "current_e", "current_d")  # fmt: skip


def takes(f: Flight) -> bool:
    """Whether ``fly_fast`` can fly this (fresh) flight exactly as ``Flight.step`` would."""
    return (
        KERNEL == "c"
        and f.nav is None
        and f.perception is None
        and f._steady
        and f._surge_limits is None
        and f.sim.config.hydro_backend == "plugin"
        and f.log.n == 0
        and not f.finished
        and type(f.sim).__name__ == "Simulator"
        and f.sim.dof == 5
    )


class _State:
    """What ``Flight._passed`` reads of a state."""

    __slots__ = ("t", "x", "y", "z")

    def __init__(self, row: Sequence[float]) -> None:
        self.t, self.x, self.y, self.z = row[0], row[1], row[2], row[3]


class _Fleet:
    """The live vehicles' arrays (columns or rows per vehicle), cut down as flights end."""

    def __init__(self, flights: Sequence[Flight]) -> None:
        ap = BatchAutopilot(
            LOSBatch.from_guidances([f.guidance for f in flights]),
            AttitudeBatch.from_controllers([f.pitch_ctrl for f in flights]),
            AttitudeBatch.from_controllers([f.yaw_ctrl for f in flights]),
            SurgeBatch.from_controllers([f.surge for f in flights]),
        )
        if not ap._built:
            raise ValueError("a guidance without a start")  # Flight.reset always gives one
        g = ap._guidance
        self.stride = g._stride
        n = len(flights)
        self.table = ap._table.reshape(ap._table.shape[0], n, self.stride)
        self.params, self.flags, self.pitch, self.yaw = ap._params, ap._flags, ap._pitch, ap._yaw
        self.fstate, self.istate = ap._fstate, ap._istate
        self.los_dt = np.ascontiguousarray(g.dt, dtype=np.float64)
        self.ids = np.arange(n)  # each live vehicle's index in the flights
        nw = np.array([len(f._wps) for f in flights])
        wps = np.zeros((n, int(nw.max()), 3))
        for i, f in enumerate(flights):
            wps[i, : nw[i]] = f._wps
        self.nw, self.wps = nw, wps
        self.reached = np.zeros(n, dtype=np.int64)
        self.miss2 = np.full(n, np.inf)  # as of the step after the last switch (leg)
        self.leg = np.zeros(n, dtype=np.int64)  # the first step of the leg now flown
        self.lo = np.array([f._box_lo for f in flights])
        self.hi = np.array([f._box_hi for f in flights])
        self.water = np.array([f._water for f in flights])
        self.n_max = np.array([f.n_max for f in flights])
        self.n0 = n
        self._tail()

    def _tail(self) -> None:
        n = len(self.ids)
        self.flat_table = np.ascontiguousarray(self.table.reshape(self.table.shape[0], -1))
        self.out = np.zeros((7, n))
        self.ctrl = np.zeros((n, 3))
        self.raw = np.zeros((n, 14))
        self.full = n == self.n0
        self.kmin = int(self.n_max.min()) if n else 0

    def keep(self, mask: np.ndarray) -> None:
        """Only the vehicles with ``mask`` stay."""
        for name in ("params", "flags", "pitch", "yaw", "fstate", "istate"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[:, mask]))
        self.table = self.table[:, mask]
        for name in ("los_dt", "ids", "nw", "wps", "reached", "miss2", "leg", "lo", "hi",
                     "water", "n_max"):  # fmt: skip
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[mask]))
        self._tail()


def fly_fast(
    flights: Sequence[Flight], nthread: int | None = None, progress: ProgressFn | None = None
) -> None:
    """Fly ``flights`` (each ``takes``; one control_dt) together to their ends."""
    if not flights:
        return
    flights = list(flights)
    dt = flights[0].dt
    if nthread is None:
        nthread = os.cpu_count() or 1
    limit = max(f.scenario.timing.time_limit for f in flights)
    every = max(1, int(1.0 / dt))
    fl = _Fleet(flights)
    cap = max(f.log.capacity for f in flights)
    n = len(flights)
    log = _Log(cap, n)
    batch: BatchSimulator | None = None
    nrows = [0] * n  # each flight's log rows once it has ended
    states = np.zeros((n, 13))  # what the autopilot reads
    k = 0
    try:
        while True:
            if batch is None:
                batch = _batch(flights, fl, nthread)
            full = fl.full
            raw = log.raw[k] if full else fl.raw
            batch.raw_states(raw)
            s = batch.states(states[: len(fl.ids)])  # in C: every vehicle is 5-DOF
            out = log.out[k] if full else fl.out
            ctrl = log.ctrl[k] if full else fl.ctrl
            _step_c(fl.stride, fl.flat_table, fl.params, fl.flags, fl.pitch, fl.yaw,
                    fl.fstate, fl.istate, out, fl.los_dt, s, ctrl, dt)  # fmt: skip
            wi, done = fl.istate[0], fl.istate[1]
            if full:
                log.wi[k] = wi
            else:
                ids = fl.ids
                log.raw[k, ids], log.out[k][:, ids], log.ctrl[k, ids] = raw, out, ctrl
                log.wi[k, ids] = wi
            p = raw[:, 1:4]
            box = (fl.lo <= p) & (p <= fl.hi)
            if k >= fl.kmin or not box.all() or (wi > fl.reached).any() or done.any():
                inside = box.all(axis=1)
                passing = inside & ((wi > fl.reached) | (done != 0))
                ending = (done != 0) | (fl.n_max <= k)
                ending |= ~inside
                _events(flights, fl, log, raw, inside, passing, ending, k, nrows)
                if ending.any():  # those are done; the others step with their controls
                    ctrl = ctrl[~ending]
                    fl.keep(~ending)
                    batch.close()
                    if not len(fl.ids):
                        batch = None
                        k += 1
                        break
                    batch = _batch(flights, fl, nthread)
            k += 1
            if _step(batch, ctrl):
                gone = _after_step(flights, fl, batch, k, nrows)
                if gone is not None:
                    fl.keep(~gone)
                    batch.close()
                    batch = None
                    if not len(fl.ids):
                        break
            if progress is not None and k % every == 0:
                progress(max(flights[i].sim.time for i in fl.ids.tolist()), limit)
    finally:
        if batch is not None:
            batch.close()
        for i, f in enumerate(flights):  # the rows into each flight's own log
            rows = nrows[i] if f.finished else k
            log.write(f, i, rows)
    if progress is not None:
        progress(max(f.sim.time for f in flights), limit)


class _Log:
    """Every step's raw states, commands and controls of all the flights (step first)."""

    def __init__(self, cap: int, n: int) -> None:
        self.raw = np.zeros((cap, n, 14))  # BatchSimulator's raw rows: t, qpos, qvel
        self.out = np.zeros((cap, 7, n))  # the autopilot's psi_d theta_d cte ye ze ...
        self.ctrl = np.zeros((cap, n, 3))
        self.wi = np.zeros((cap, n), dtype=np.int64)

    def write(self, f: Flight, i: int, rows: int) -> None:
        """Flight ``i``'s first ``rows`` rows into its own log, as Flight.step writes them."""
        s = _states_5dof(self.raw[:rows, i])
        b = f.log._buf
        b[:rows, :16] = s[:, _LOG_STATES]
        b[:rows, 11:14] = self.ctrl[:rows, i]
        b[:rows, 16:18] = self.out[:rows, :2, i]
        b[:rows, 18] = self.wi[:rows, i]
        b[:rows, 19:22] = self.out[:rows, 2:5, i]
        b[:rows, 22:25] = f._water
        f.log.n = rows


# Log columns 0-15 from a state row (11-13, the controls, are written over).
_LOG_STATES = [_T, _X, _Y, _Z, _THETA, _PSI, _U, _V, _W, _Q, _R, 0, 0, 0, _PHI, _P]


def _step(batch: BatchSimulator, ctrl: np.ndarray) -> bool:
    """``batch.step(ctrl, raise_on_divergence=False)``; True when there are divergences or
    contacts to hand to the flights."""
    batch.step(ctrl, raise_on_divergence=False)
    return bool(batch.divergence) or batch.touched


def _batch(flights: list[Flight], fl: _Fleet, nthread: int) -> BatchSimulator:
    sims = [flights[i].sim for i in fl.ids.tolist()]
    return BatchSimulator(sims, nthread=max(1, min(nthread, len(sims))))


def _events(
    flights: list[Flight],
    fl: _Fleet,
    log: _Log,
    raw: np.ndarray,
    inside: np.ndarray,
    passing: np.ndarray,
    ending: np.ndarray,
    k: int,
    nrows: list[int],
) -> None:
    """``Flight.step``'s waypoint switches and endings, in its order, per vehicle."""
    for j in np.flatnonzero(passing | ending).tolist():
        i = int(fl.ids[j])
        f = flights[i]
        row = raw[j].tolist()
        f.reached, f._miss2 = int(fl.reached[j]), _miss2(fl, log, j, i, k)
        if passing[j]:
            done = bool(fl.istate[1, j])
            f._passed(_State(row), len(f.waypoints) if done else int(fl.istate[0, j]))  # type: ignore[arg-type]
            fl.reached[j], fl.miss2[j], fl.leg[j] = f.reached, f._miss2, k + 1
        if not ending[j]:
            continue
        nrows[i] = k + 1
        if not inside[j]:
            f._left_workspace(row[_T], (row[_X], row[_Y], row[_Z]))
        elif fl.istate[1, j]:
            f._finish(row[_T], "done")
        else:
            f._finish(row[_T], "time_limit")


def _miss2(fl: _Fleet, log: _Log, j: int, i: int, k: int) -> float:
    """``Flight._miss2`` after step ``k``'s update: the leg's start value, lowered by every
    step of the leg so far (all inside the workspace, or the flight would have ended), each
    ``(x - wx) * (x - wx) + (y - wy) * (y - wy) + (z - wz) * (z - wz)`` in that order."""
    m = float(fl.miss2[j])
    r = int(fl.reached[j])
    if r >= fl.nw[j]:
        return m
    d = log.raw[int(fl.leg[j]) : k + 1, i, 1:4] - fl.wps[j, r]
    d *= d
    d2 = d[:, 0] + d[:, 1]
    d2 += d[:, 2]
    low = float(d2.min()) if len(d2) else m
    return low if low < m else m


def _after_step(
    flights: list[Flight], fl: _Fleet, batch: BatchSimulator, k: int, nrows: list[int]
) -> np.ndarray | None:
    """``Flight.step``'s except branch and its contacts; the mask of the flights ended."""
    gone = np.zeros(len(fl.ids), dtype=bool)
    for j, why in batch.divergence.items():
        f, sim = flights[int(fl.ids[j])], batch.sims[j]
        f.events.append(
            MissionEvent(sim.time, "diverged", {"message": sim.divergence_message(why)})
        )
        f._finish(sim.time, "diverged")
        nrows[int(fl.ids[j])] = k
        f.reached = int(fl.reached[j])
        gone[j] = True
    for j in np.flatnonzero(batch.contact_counts).tolist():
        if j not in batch.divergence:
            flights[int(fl.ids[j])]._record_contacts(batch.sims[j].substep_contacts)
    return gone if gone.any() else None


__all__ = ["fly_fast", "takes"]
