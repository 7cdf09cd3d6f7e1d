"""N fuzzy controllers in one numpy call, each vehicle with its own :class:`FuzzyController`.

``FuzzyBatch.from_controllers([flc0, flc1, ...])(errors, error_rates)`` returns the (N,)
torques; vehicle k's value is bit for bit ``flc_k(errors[k], error_rates[k])``. Vehicles may mix
shapes (triangle, gaussian), t-norms (product, min), gains, centres, rule tables, limits and
yaw wrapping.

How it stays bit-identical (see :mod:`control.batch_math`): the constants are the scalar
objects' own precomputed ones (inverse spacings, the singleton table, gaussian widths), the
arithmetic is the scalar expression term by term, and every ``if`` of the scalar code becomes a
``np.where`` on the same comparison. The set lookup is done for both inputs in one pass over a
(2N,) array. Triangle vehicles need only IEEE arithmetic, so they match on any CPU. Gaussian
vehicles also use ``exp`` (``np.exp`` vs ``math.exp``: libm on this machine, equal; possibly a
few ulp apart where numpy has its own AVX-512 kernel) and Python's ``** 2`` (libm ``pow``,
reproduced exactly by :func:`control.batch_math.square_like_pow`, since ``x * x`` differs).

Where the scalar raises, the batch returns a number: an infinite error with ``wrap_error``
(``math.fmod`` raises, the batch gives NaN), and gaussian inputs so far out that ``** 2``
overflows or every membership underflows (``|gain * e| > ~1e154``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from control.batch_math import (
    as_vector,
    check_count,
    square_like_pow,
    wrap_angle_like_math,
)
from control.fuzzy import FuzzyController

__all__ = ["FuzzyBatch"]

# Offsets of r0[j], r0[j + 1], r1[j], r1[j + 1] from r0[j] in a row-major 5x5 table, as a
# column so that a (N,) index broadcasts to a (4, N) gather with contiguous rows.
_CORNERS = np.array([[0], [1], [5], [6]])


class FuzzyBatch:
    """N Takagi-Sugeno FLCs; ``batch(error, error_rate) -> torque``, all (N,) float64.

    Build with :meth:`from_controllers`; the controllers are read once (they are immutable).
    """

    def __init__(self, controllers: Sequence[FuzzyController]) -> None:
        n = check_count(controllers, "controllers", FuzzyController)
        self.n = n
        self.controllers: tuple[FuzzyController, ...] = tuple(controllers)
        cs = self.controllers
        # The scalar objects' hot-path constants (private to control.fuzzy, same package):
        # reading them, not recomputing them, keeps the inverse spacings' bits identical.
        self._gain_e = np.array([c._ge for c in cs])
        self._gain_de = np.array([c._gde for c in cs])
        self._wrap = np.array([c._wrap for c in cs])
        self._any_wrap = bool(self._wrap.any())
        self._limit = np.array([c._lim for c in cs])
        self._neg_limit = -self._limit
        self._use_min = np.array([c._min for c in cs])
        self._all_min = bool(self._use_min.all())
        self._any_min = bool(self._use_min.any())
        # Both inputs in one (2N,) array: rows 0..N-1 the error, N..2N-1 the rate.
        centres = np.array([c._ec for c in cs] + [c._dc for c in cs])  # (2N, 5)
        inverses = np.array([c._einv for c in cs] + [c._dinv for c in cs])  # (2N, 4)
        self._c0, self._c1, self._c2, self._c3, self._c4 = (
            np.ascontiguousarray(centres[:, m]) for m in range(5)
        )
        self._centres_flat = centres.ravel()
        self._inverses_flat = inverses.ravel()
        rows = np.arange(2 * n)
        self._base5 = rows * 5
        self._base5_plus3 = self._base5 + 3
        self._base5_to4 = rows  # flat index into (2N, 5) minus this = flat index into (2N, 4)
        # i5 of vehicle k is 5k + i for e and 5(N + k) + j for de, so 5 i5(e) + i5(de) =
        # 5N + 30k + 5i + j: vehicle k's 5x5 table starts at 5N + 30k (rows of 30, padded).
        padded = np.zeros((n, 30))
        padded[:, :25] = np.array([c._k for c in cs]).reshape(n, 25)
        self._singletons_padded = np.concatenate((np.zeros(5 * n), padded.ravel()))
        gauss = np.flatnonzero([c._gauss for c in cs])
        self._gauss = gauss if gauss.size else None
        if gauss.size:
            g = [cs[k] for k in gauss]
            self._g_e_centres = np.array([c._ec for c in g]).T.copy()  # (5, G)
            self._g_de_centres = np.array([c._dc for c in g]).T.copy()
            # _gauss_memberships computes k = -0.5 / (sig * sig) on each call: same floats.
            self._g_e_k = np.array([-0.5 / (c._esig * c._esig) for c in g])
            self._g_de_k = np.array([-0.5 / (c._dsig * c._dsig) for c in g])
            self._g_table = np.array([c._k for c in g]).reshape(len(g), 25).T.copy()  # (25, G)
            self._g_min = self._use_min[gauss]
            self._g_limit = self._limit[gauss]

    @classmethod
    def from_controllers(cls, controllers: Sequence[FuzzyController]) -> FuzzyBatch:
        """One vehicle per controller, in order."""
        return cls(controllers)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        gauss = 0 if self._gauss is None else len(self._gauss)
        return f"FuzzyBatch(n={self.n}, gaussian={gauss}, min_tnorm={int(self._use_min.sum())})"

    def __call__(self, error: np.ndarray, error_rate: np.ndarray) -> np.ndarray:
        """Torques (N,) for ``error`` (N,) (rad) and ``error_rate`` (N,) (rad/s)."""
        n = self.n
        e = as_vector(error, n, "error")
        de = as_vector(error_rate, n, "error_rate")
        if self._any_wrap:
            wrapped = wrap_angle_like_math(e)
            if wrapped is not e:  # some error outside [-pi, pi)
                e = np.where(self._wrap, wrapped, e)
        xy = np.concatenate((self._gain_e * e, self._gain_de * de))
        # The firing pair (set i with 1 - a, set i + 1 with a), as the scalar's branches
        # x < c2 ? (x < c1 ? 0 : 1) : (x < c3 ? 2 : 3) give it (NaN -> 3); flat indices.
        i5 = self._base5_plus3 - (xy < self._c3) - (xy < self._c2) - (xy < self._c1)
        a = (xy - self._centres_flat.take(i5)) * self._inverses_flat.take(i5 - self._base5_to4)
        # The shoulders (putmask, not np.where: same bits, a quarter of the cost).
        np.putmask(a, xy <= self._c0, 0.0)
        np.putmask(a, xy >= self._c4, 1.0)
        ai = a[:n]
        bj = a[n:]
        a0 = 1.0 - ai
        b0 = 1.0 - bj
        if self._all_min:
            w00, w01, w10, w11 = _min_weights(a0, ai, b0, bj)
        else:
            w00, w01, w10, w11 = a0 * b0, a0 * bj, ai * b0, ai * bj
            if self._any_min:
                m = self._use_min
                v00, v01, v10, v11 = _min_weights(a0, ai, b0, bj)
                w00 = np.where(m, v00, w00)
                w01 = np.where(m, v01, w01)
                w10 = np.where(m, v10, w10)
                w11 = np.where(m, v11, w11)
        # The four firing singletons r0[j], r0[j + 1], r1[j], r1[j + 1] in one gather; the
        # padded table is laid out so that 5 * i5(e) + i5(de) is the flat index of r0[j].
        k = self._singletons_padded.take(5 * i5[:n] + i5[n:] + _CORNERS)
        out = (w00 * k[0] + w01 * k[1] + w10 * k[2] + w11 * k[3]) / (w00 + w01 + w10 + w11)
        # min(max(out, -lim), lim): the scalar's two ifs, NaN kept (maximum propagates it).
        out = np.minimum(np.maximum(out, self._neg_limit), self._limit)
        if self._gauss is not None:
            g = self._gauss
            out[g] = self._eval_gaussian(xy[g], xy[n + g])
        return out

    def _eval_gaussian(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The scalar ``_eval_gaussian`` on the gaussian vehicles: all 25 rules, in order."""
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            mu_e = _gauss_memberships(x, self._g_e_centres, self._g_e_k)
            mu_d = _gauss_memberships(y, self._g_de_centres, self._g_de_k)
            use_min = self._g_min
            num = np.zeros_like(x)
            den = np.zeros_like(x)
            for i in range(5):
                me = mu_e[i]
                for j in range(5):
                    md = mu_d[j]
                    w = np.where(use_min, np.where(me < md, me, md), me * md)
                    num = num + w * self._g_table[i * 5 + j]
                    den = den + w
            out = num / den
        lim = self._g_limit
        # max(-lim, min(lim, out)) as Python evaluates it (a NaN becomes +lim).
        low = np.where(out < lim, out, lim)
        return np.where(low > -lim, low, -lim)


def _min_weights(
    a0: np.ndarray, a: np.ndarray, b0: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The min t-norm's ``p if p < q else q`` (not np.minimum: that differs on NaN)."""
    return (
        np.where(a0 < b0, a0, b0),
        np.where(a0 < b, a0, b),
        np.where(a < b0, a, b0),
        np.where(a < b, a, b),
    )


def _gauss_memberships(x: np.ndarray, centres: np.ndarray, k: np.ndarray) -> np.ndarray:
    """(5, G) memberships: ``exp(k (x - c)**2)``, outer sets shouldered, as the scalar does."""
    mu = np.exp(k * square_like_pow(x - centres))
    mu[0] = np.where(x <= centres[0], 1.0, mu[0])
    mu[4] = np.where(x >= centres[4], 1.0, mu[4])
    return mu
