"""N line-of-sight guidances (:class:`control.los.LOSGuidance`) in one numpy call.

``LOSBatch.from_guidances([g0, g1, ...]).update(positions)`` takes (N, 3) NED positions and
returns a :class:`LOSBatchCommand` of (N,) arrays; vehicle k's fields are bit for bit those of
``g_k.update(positions[k])`` (the guidances themselves are copied, never advanced). Each
vehicle keeps its own waypoint list (lists of different lengths are padded), mode, radius,
lookahead, switching rules, law (LOS, ILOS, ALOS, mixed) and law state.

How it stays bit-identical:

* Segment constants are the scalar ``_Segment`` objects' own (built by the same code, from the
  first position when no ``start`` was given), stored in one (17, N * S) table (S the longest
  list; row 17 is length2 made safe to divide by) and gathered with the active index in one
  ``take``.
* Some expressions are rearranged where IEEE arithmetic makes the result identical: ``b - p``
  for ``p - b`` (subtraction is antisymmetric), ``py ch - px sh`` for ``-px sh + py ch``,
  ``minimum``/``maximum`` for the clamps; each place says why.
* Waypoint switching repeats the scalar ``while`` loop as rounds over the vehicles still
  switching: a round costs one vectorised test; the rounds after the first run only on steps
  where some vehicle switched. At a switch the ILOS/ALOS states are carried over by the scalar
  law object's own ``switch`` (``math.sin``, ``asin``, ``sqrt``), one call per switching
  vehicle; the hot path never loops over vehicles.
* The law steps are the scalar expressions term by term (only + - * / and sqrt), so the
  states are exact on any CPU. The outputs also use ``np.arctan`` and ``np.arctan2`` (libm
  here, equal to ``math``; see :mod:`control.batch_math` for AVX-512 CPUs) and ``math.hypot``
  through :func:`control.batch_math.hypot_like_math` (``np.hypot`` differs by 1 ulp).

Known divergence: an infinite position on a zero-length segment gives a NaN cross-track
error here (inf * 0 in the projection) where the scalar gives inf.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from control.batch_math import PI, TWO_PI, as_vector, check_count, clamp_symmetric, hypot_like_math
from control.los import LOSCommand, LOSGuidance, _Segment
from control.los_laws import ALOSLaw, ILOSLaw

__all__ = ["LOSBatch", "LOSBatchCommand"]

# Rows of the segment table, the _Segment attributes the update reads.
_FIELDS = ("ax", "ay", "az", "bx", "by", "bz", "dx", "dy", "dz", "length2", "pi_h", "pi_v")
_FIELDS += ("ch", "sh", "cv", "sv")
AX, AY, AZ, BX, BY, BZ, DX, DY, DZ, L2, PI_H, PI_V, CH, SH, CV, SV = range(len(_FIELDS))
L2_SAFE = len(_FIELDS)  # length2, or 1 for a zero-length segment (the projection's divisor)
_HALF_PI = 0.5 * PI


@dataclass(frozen=True)
class LOSBatchCommand:
    """The fields of :class:`control.los.LOSCommand`, one (N,) array each."""

    psi_d: np.ndarray
    theta_d: np.ndarray
    waypoint_index: np.ndarray
    done: np.ndarray
    cross_track_error: np.ndarray
    cross_track_horizontal: np.ndarray
    cross_track_vertical: np.ndarray
    beta_hat: np.ndarray
    alpha_hat: np.ndarray

    def vehicle(self, k: int) -> LOSCommand:
        """Vehicle ``k``'s command as the scalar guidance returns it (Python floats)."""
        return LOSCommand(
            float(self.psi_d[k]),
            float(self.theta_d[k]),
            int(self.waypoint_index[k]),
            bool(self.done[k]),
            float(self.cross_track_error[k]),
            float(self.cross_track_horizontal[k]),
            float(self.cross_track_vertical[k]),
            float(self.beta_hat[k]),
            float(self.alpha_hat[k]),
        )


class LOSBatch:
    """N waypoint-following LOS guidances; see the module docstring.

    State: ``index`` (N,) active waypoints, ``done`` (N,), ``law_state`` (N, 2) the raw
    ILOS (y_int, z_int) / ALOS (beta_hat, alpha_hat) states, (0, 0) for plain LOS.
    """

    def __init__(self, guidances: Sequence[LOSGuidance]) -> None:
        n = check_count(guidances, "guidances", LOSGuidance)
        self.n = n
        gs = tuple(guidances)
        self._waypoints = [g.waypoints for g in gs]
        self._starts = [g._start for g in gs]  # private to control.los (same package)
        n_segments = np.array([len(g.waypoints) for g in gs])
        self._stride = int(n_segments.max())
        self._base = np.arange(n) * self._stride
        self._last = n_segments - 1
        self._r2 = np.array([g.acceptance_radius * g.acceptance_radius for g in gs])
        self._point_mode = np.array([g.mode == "point" for g in gs])
        self._switch_on_pass = np.array([g.switch_on_pass for g in gs])
        self._goal_on_pass = np.array([g.goal_on_pass for g in gs])
        self._delta_h = np.array([g.lookahead for g in gs])
        self._delta_v = np.array([g.lookahead_vertical for g in gs])
        self.dt = np.array([g.dt for g in gs])
        # Copies of the law objects: parameter holders and the switch rule, never shared
        # with the scalar guidances (which the caller may keep flying).
        self._laws = [None if g._law is None else copy.copy(g._law) for g in gs]
        self._ilos = np.array([isinstance(w, ILOSLaw) for w in self._laws])
        self._alos = np.array([isinstance(w, ALOSLaw) for w in self._laws])
        self._has_law = self._ilos | self._alos
        self._not_alos = ~self._alos
        self._any_law = bool(self._has_law.any())
        self._any_ilos, self._all_ilos = bool(self._ilos.any()), bool(self._ilos.all())
        self._any_alos, self._all_alos = bool(self._alos.any()), bool(self._alos.all())
        self._gain_h = np.array([1.0 if w is None else w.gain_h for w in self._laws])
        self._gain_v = np.array([1.0 if w is None else w.gain_v for w in self._laws])
        inf = float("inf")
        self._h_max = np.array([inf if w is None else w._h_max for w in self._laws])
        self._v_max = np.array([inf if w is None else w._v_max for w in self._laws])
        self._table = np.zeros((len(_FIELDS) + 1, n * self._stride))
        self._segments: list[list[_Segment] | None] = [None] * n
        self._built = np.zeros(n, dtype=bool)
        for k, g in enumerate(gs):
            if g._segments is not None:
                self._store(k, list(g._segments))
        # The guidances' current state, so a batch may also take over mid-flight.
        self.index = np.array([g.index for g in gs], dtype=np.intp)
        self.done = np.array([g.done for g in gs])
        self.h = np.array([0.0 if w is None else w.h for w in self._laws])
        self.v = np.array([0.0 if w is None else w.v for w in self._laws])

    @classmethod
    def from_guidances(cls, guidances: Sequence[LOSGuidance]) -> LOSBatch:
        """One vehicle per guidance, in order, in its current state (copied)."""
        return cls(guidances)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return (
            f"LOSBatch(n={self.n}, max_waypoints={self._stride}, ilos={int(self._ilos.sum())}, "
            f"alos={int(self._alos.sum())}, done={int(self.done.sum())})"
        )

    @property
    def law_state(self) -> np.ndarray:
        """(N, 2) raw law states, as ``LOSGuidance.law_state`` per vehicle."""
        return np.stack((self.h, self.v), axis=1)

    def reset(self) -> None:
        """Every vehicle back to its first waypoint, law states zeroed (``LOSGuidance.reset``)."""
        self.index[:] = 0
        self.done[:] = False
        self.h = np.zeros(self.n)
        self.v = np.zeros(self.n)
        self._built[:] = False
        self._segments = [None] * self.n
        for k, start in enumerate(self._starts):
            if start is not None:
                self._build(k, start)

    _ROWS = ("_last", "_r2", "_point_mode", "_switch_on_pass", "_goal_on_pass", "_delta_h",
             "_delta_v", "dt", "_ilos", "_alos", "_has_law", "_not_alos", "_gain_h", "_gain_v",
             "_h_max", "_v_max", "_built", "index", "done", "h", "v")  # fmt: skip

    def set_vehicle(self, k: int, guidance: LOSGuidance) -> None:
        """Vehicle ``k`` becomes (a copy of) ``guidance`` in its current state, the others
        unchanged: as if the batch had been built with it in place (a vector env's reset)."""
        if not (isinstance(k, int | np.integer) and 0 <= k < self.n):
            raise ValueError(f"k: needs a vehicle index in [0, {self.n}), got {k!r}")
        one = LOSBatch([guidance])  # the constructor's own reading of a guidance
        width = len(one._waypoints[0])
        if width > self._stride:  # a longer list: re-lay the table on the wider stride
            old = self._table.reshape(len(_FIELDS) + 1, self.n, self._stride)
            table = np.zeros((len(_FIELDS) + 1, self.n, width))
            table[:, :, : self._stride] = old
            self._stride, self._table = width, table.reshape(len(_FIELDS) + 1, -1)
            self._base = np.arange(self.n) * width
        for name in self._ROWS:
            getattr(self, name)[k] = getattr(one, name)[0]
        self._waypoints[k], self._starts[k] = one._waypoints[0], one._starts[0]
        self._laws[k], self._segments[k] = one._laws[0], one._segments[0]
        if one._segments[0] is not None:
            self._store(k, one._segments[0])
        self._any_law = bool(self._has_law.any())
        self._any_ilos, self._all_ilos = bool(self._ilos.any()), bool(self._ilos.all())
        self._any_alos, self._all_alos = bool(self._alos.any()), bool(self._alos.all())

    def _build(self, k: int, start: tuple[float, ...]) -> None:
        pts = (start[:3], *self._waypoints[k])
        self._store(k, [_Segment(pts[i], pts[i + 1]) for i in range(len(self._waypoints[k]))])

    def _store(self, k: int, segments: list[_Segment]) -> None:
        self._segments[k] = segments
        cols = self._base[k] + np.arange(len(segments))
        rows = [
            [getattr(s, f) for f in _FIELDS] + [s.length2 if s.length2 > 0.0 else 1.0]
            for s in segments
        ]
        self._table[:, cols] = np.array(rows).T
        self._built[k] = True

    def _gather(self) -> np.ndarray:
        """(17, N) constants of each vehicle's active segment."""
        return self._table.take(self._base + self.index, axis=1)

    def update(
        self, positions: np.ndarray, dt: float | np.ndarray | None = None
    ) -> LOSBatchCommand:
        """Commands for the (N, 3) NED ``positions``; ``dt`` (scalar or (N,)) overrides ``dt``."""
        p = np.asarray(positions, dtype=np.float64)
        if p.shape != (self.n, 3):
            raise ValueError(f"positions must have shape ({self.n}, 3), got {p.shape}")
        step = self.dt if dt is None else as_vector(dt, self.n, "dt", scalar_ok=True)
        pt = p.T  # (3, N): x, y, z rows
        if (
            np.count_nonzero(self._built) != self.n
        ):  # first update of vehicles without a start: segment 0 here
            for k in np.flatnonzero(~self._built):
                self._build(k, (float(pt[0, k]), float(pt[1, k]), float(pt[2, k])))
        seg, to_end = self._switch(pt)
        return self._command(seg, pt, to_end, step)

    def _switch(self, pt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the waypoints reached (the scalar ``while`` loop).

        Returns the active segments' constants and ``b - p`` (3, N). The scalar tests
        ``e = p - b``; IEEE subtraction is antisymmetric, so ``e.e`` and the sign of ``e.d``
        come out the same from ``t = b - p`` (``e.d > 0`` is ``t.d < 0``, NaN false in both).
        """
        seg = self._gather()
        to_end = seg[BX : BZ + 1] - pt
        pending = ~self.done
        while np.count_nonzero(pending):
            sq = to_end * to_end
            reached = sq[0] + sq[1] + sq[2] <= self._r2
            at_last = self.index == self._last
            # Passing the plane switches intermediate waypoints only (unless goal_on_pass).
            passing = self._switch_on_pass & (~at_last | self._goal_on_pass) & (seg[L2] > 0.0)
            along = to_end * seg[DX : DZ + 1]
            reached |= passing & (along[0] + along[1] + along[2] < 0.0)
            reached &= pending
            if not np.count_nonzero(reached):
                break
            self.done |= reached & at_last
            moving = reached & ~at_last
            for k in np.flatnonzero(moving & self._has_law):  # rare: one per switch
                self._carry_law_state(k)
            self.index += moving
            pending = moving
            seg = self._gather()
            to_end = seg[BX : BZ + 1] - pt
        return seg, to_end

    def _carry_law_state(self, k: int) -> None:
        """The scalar law's ``switch`` from vehicle k's active segment to the next."""
        law = self._laws[k]
        assert law is not None
        segments = self._segments[k]
        assert segments is not None
        i = int(self.index[k])
        law.h = float(self.h[k])
        law.v = float(self.v[k])
        law.switch(segments[i], segments[i + 1])
        self.h[k] = law.h
        self.v[k] = law.v

    def _command(
        self, seg: np.ndarray, pt: np.ndarray, to_end: np.ndarray, step: np.ndarray
    ) -> LOSBatchCommand:
        done = self.done.copy()
        d = seg[DX : DZ + 1]
        # Distance to the active segment (clamped projection). A zero-length segment has
        # d = 0 and a safe length2 of 1, so u = 0 as in the scalar; the sign of a zero u
        # cannot reach cte (it only enters squared), so min/max clamps it.
        rel = pt - seg[AX : AZ + 1]
        pd = rel * d
        u = (pd[0] + pd[1] + pd[2]) / seg[L2_SAFE]
        u = np.minimum(np.maximum(u, 0.0), 1.0)
        q = rel - u * d
        q = q * q
        cte = np.sqrt(q[0] + q[1] + q[2])
        px, py, pz = rel
        ch, sh = seg[CH], seg[SH]
        # Signed cross-track errors: (-px) sh + py ch is py ch - px sh exactly.
        ye = py * ch - px * sh
        ze = (px * ch + py * sh) * seg[SV] + pz * seg[CV]
        td = to_end * d
        overshot = (self.index == self._last) & (td[0] + td[1] + td[2] < 0.0)
        aim_at_point = self._point_mode | overshot
        tx, ty, tz = to_end
        bearing = np.arctan2(ty, tx)
        pi_h = seg[PI_H]
        vertical = np.isnan(pi_h)
        along_path = ~done & ~aim_at_point  # the lookahead law runs (and its state steps)
        a_h, a_v, beta, alpha = self._law_step(ye, ze, step, along_path, vertical)
        psi_d = pi_h - a_h
        np.putmask(psi_d, vertical, bearing)
        theta_d = np.minimum(np.maximum(seg[PI_V] + a_v, -_HALF_PI), _HALF_PI)
        if np.count_nonzero(aim_at_point):
            k = np.flatnonzero(aim_at_point)
            psi_d[k] = bearing[k]
            theta_d[k] = np.arctan2(-tz[k], hypot_like_math(tx[k], ty[k]))
        high = psi_d >= PI
        if np.count_nonzero(high):
            psi_d[high] -= TWO_PI
        low = psi_d < -PI
        if np.count_nonzero(low):
            psi_d[low] += TWO_PI
        if np.count_nonzero(done):  # hold the last azimuth (0 on a vertical segment), level
            psi_d[done] = np.where(vertical, 0.0, pi_h)[done]
            theta_d[done] = 0.0
        hidden = ~(done | along_path)  # point aim: no law diagnostics
        np.putmask(beta, hidden, 0.0)
        np.putmask(alpha, hidden, 0.0)
        return LOSBatchCommand(
            psi_d=psi_d,
            theta_d=theta_d,
            waypoint_index=self.index.copy(),
            done=done,
            cross_track_error=cte,
            cross_track_horizontal=ye,
            cross_track_vertical=ze,
            beta_hat=beta,
            alpha_hat=alpha,
        )

    def _law_step(
        self,
        ye: np.ndarray,
        ze: np.ndarray,
        step: np.ndarray,
        along_path: np.ndarray,
        vertical: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Steering angles (a_h, a_v) and the beta/alpha diagnostics; steps the law states.

        Plain LOS: atan(y_e / Delta). ILOS: atan((y_e + sigma y_int) / Delta). ALOS:
        beta_hat + atan(y_e / Delta). The diagnostics are the states before the step. Only the
        laws present are computed; mixed laws are selected with putmask on fresh arrays (the
        same bits as np.where, cheaper).
        """
        dh, dv = self._delta_h, self._delta_v
        if not self._any_law:
            return np.arctan(ye / dh), np.arctan(ze / dv), np.zeros(self.n), np.zeros(self.n)
        h, v = self.h, self.v
        any_ilos, any_alos = self._any_ilos, self._any_alos
        # Plain-LOS vehicles keep h = v = +0.0, so both diagnostic formulas give them 0.0.
        if any_ilos:
            eh = ye + self._gain_h * h
            ev = ze + self._gain_v * v
            uniform = self._all_ilos
            at_h = np.arctan((eh if uniform else _select(self._ilos, eh, ye)) / dh)
            at_v = np.arctan((ev if uniform else _select(self._ilos, ev, ze)) / dv)
            beta = np.arctan(self._gain_h * h / dh)
            alpha = np.arctan(self._gain_v * v / dv)
            if any_alos:
                np.putmask(beta, self._alos, h)
                np.putmask(alpha, self._alos, v)
        else:
            at_h = np.arctan(ye / dh)
            at_v = np.arctan(ze / dv)
            beta = h.copy()
            alpha = v.copy()
        if any_alos:
            a_h = h + at_h
            a_v = v + at_v
            if not self._all_alos:
                np.putmask(a_h, self._not_alos, at_h)
                np.putmask(a_v, self._not_alos, at_v)
        else:
            a_h, a_v = at_h, at_v
        stepping = along_path & self._has_law
        if np.count_nonzero(stepping):
            if any_ilos:  # d(y_int)/dt = Delta y_e / ((y_e + sigma y_int)^2 + Delta^2)
                h_new = h + step * dh * ye / (eh * eh + dh * dh)
                v_new = v + step * dv * ze / (ev * ev + dv * dv)
            if any_alos:  # d(beta_hat)/dt = gamma Delta / sqrt(Delta^2 + y_e^2) y_e
                h_alos = h + step * (self._gain_h * dh / np.sqrt(dh * dh + ye * ye) * ye)
                v_alos = v + step * (self._gain_v * dv / np.sqrt(dv * dv + ze * ze) * ze)
                if any_ilos:
                    np.putmask(h_new, self._alos, h_alos)
                    np.putmask(v_new, self._alos, v_alos)
                else:
                    h_new, v_new = h_alos, v_alos
            h_new = clamp_symmetric(h_new, self._h_max)
            v_new = clamp_symmetric(v_new, self._v_max)
            # On a (near-)vertical segment the horizontal state is frozen.
            self.h = _select(stepping & ~vertical, h_new, h)
            self.v = _select(stepping, v_new, v)
        return a_h, a_v, beta, alpha


def _select(mask: np.ndarray, if_true: np.ndarray, if_false: np.ndarray) -> np.ndarray:
    """``np.where(mask, if_true, if_false)`` for (N,) arrays via a copy and putmask."""
    out = if_false.copy()
    np.putmask(out, mask, if_true)
    return out
