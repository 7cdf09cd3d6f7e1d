"""N saturated PD controllers, N rate filters, and the FLC/PD mixer, one numpy call each.

* :class:`PDBatch`: N :class:`control.pd.PDController`; ``kp e + kd de`` saturated, yaw
  errors wrapped like the scalar ``wrap_angle`` (:func:`control.batch_math.wrap_angle_like_math`).
* :class:`AttitudeBatch`: one axis (pitch or yaw) of N vehicles whose controllers may be a mix
  of :class:`control.fuzzy.FuzzyController` and :class:`control.pd.PDController`. It splits
  the vehicles by type once, at construction, and scatters the two batches' outputs back in
  vehicle order; with a single type it calls that batch directly.
* :class:`FilteredDifferenceBatch`: N :class:`control.pd.FilteredDifference` rate estimates.

All are bit-identical to the scalar objects: only IEEE arithmetic and fmod, in the scalar
order, every ``if`` a ``np.where`` on the same comparison.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from control.batch_math import as_vector, check_count, wrap_angle_like_math
from control.fuzzy import FuzzyController
from control.fuzzy_batch import FuzzyBatch
from control.pd import FilteredDifference, PDController

__all__ = ["AttitudeBatch", "FilteredDifferenceBatch", "PDBatch"]


class PDBatch:
    """N saturated PDs; ``batch(error, error_rate) -> torque``, all (N,) float64."""

    def __init__(self, controllers: Sequence[PDController]) -> None:
        self.n = check_count(controllers, "controllers", PDController)
        self.controllers: tuple[PDController, ...] = tuple(controllers)
        cs = self.controllers
        self.kp = np.array([c.kp for c in cs])
        self.kd = np.array([c.kd for c in cs])
        self.limit = np.array([c.limit for c in cs])
        self._neg_limit = -self.limit
        self._wrap = np.array([c.wrap_error for c in cs])
        self._any_wrap = bool(self._wrap.any())

    @classmethod
    def from_controllers(cls, controllers: Sequence[PDController]) -> PDBatch:
        """One vehicle per controller, in order."""
        return cls(controllers)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return f"PDBatch(n={self.n})"

    def __call__(self, error: np.ndarray, error_rate: np.ndarray) -> np.ndarray:
        """Torques (N,) for ``error`` (N,) and ``error_rate`` (N,)."""
        e = as_vector(error, self.n, "error")
        de = as_vector(error_rate, self.n, "error_rate")
        if self._any_wrap:
            wrapped = wrap_angle_like_math(e)
            if wrapped is not e:
                e = np.where(self._wrap, wrapped, e)
        out = self.kp * e + self.kd * de
        # The scalar's two ifs; maximum/minimum keep a NaN, as the scalar returns it.
        return np.minimum(np.maximum(out, self._neg_limit), self.limit)


class AttitudeBatch:
    """One attitude axis of N vehicles, each with an FLC or a PD (mixed freely).

    ``AttitudeBatch.from_controllers([flc, pd, flc, ...])(error, error_rate)``; vehicle k's
    torque is ``controllers[k](error[k], error_rate[k])``, bit for bit.
    """

    def __init__(self, controllers: Sequence[FuzzyController | PDController]) -> None:
        self.n = check_count(controllers, "controllers", (FuzzyController, PDController))
        self.controllers = tuple(controllers)
        is_flc = np.array([isinstance(c, FuzzyController) for c in controllers])
        self.flc_index = np.flatnonzero(is_flc)
        self.pd_index = np.flatnonzero(~is_flc)
        cs = self.controllers
        self.flc = FuzzyBatch([cs[k] for k in self.flc_index]) if self.flc_index.size else None
        self.pd = PDBatch([cs[k] for k in self.pd_index]) if self.pd_index.size else None

    @classmethod
    def from_controllers(
        cls, controllers: Sequence[FuzzyController | PDController]
    ) -> AttitudeBatch:
        """One vehicle per controller, in order."""
        return cls(controllers)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return f"AttitudeBatch(n={self.n}, flc={self.flc_index.size}, pd={self.pd_index.size})"

    def __call__(self, error: np.ndarray, error_rate: np.ndarray) -> np.ndarray:
        """Torques (N,) in vehicle order."""
        e = as_vector(error, self.n, "error")
        de = as_vector(error_rate, self.n, "error_rate")
        if self.pd is None:
            assert self.flc is not None
            return self.flc(e, de)
        if self.flc is None:
            return self.pd(e, de)
        out = np.empty(self.n)
        fi, pi = self.flc_index, self.pd_index
        out[fi] = self.flc(e[fi], de[fi])
        out[pi] = self.pd(e[pi], de[pi])
        return out


class FilteredDifferenceBatch:
    """N low-pass filtered backward differences; ``update(x, dt) -> rate`` (N,).

    Each vehicle's first call (after construction from a fresh filter, or :meth:`reset`)
    stores the sample and returns the current rate (0), as the scalar does.
    """

    def __init__(self, filters: Sequence[FilteredDifference]) -> None:
        self.n = check_count(filters, "filters", FilteredDifference)
        self.time_constant = np.array([f.time_constant for f in filters])
        self._wrap = np.array([f.wrap for f in filters])
        self._any_wrap = bool(self._wrap.any())
        # The filters' current state, so a batch may take over mid-run.
        self._primed = np.array([f._prev is not None for f in filters])
        self._prev = np.array([0.0 if f._prev is None else f._prev for f in filters])
        self.rate = np.array([f.rate for f in filters])

    @classmethod
    def from_filters(cls, filters: Sequence[FilteredDifference]) -> FilteredDifferenceBatch:
        """One vehicle per filter, in order (its state is copied, the filter is not used)."""
        return cls(filters)

    def __len__(self) -> int:
        return self.n

    def reset(self) -> None:
        self._primed[:] = False
        self._prev[:] = 0.0
        self.rate = np.zeros(self.n)

    def update(self, x: np.ndarray, dt: float | np.ndarray) -> np.ndarray:
        """Rates (N,) for samples ``x`` (N,) taken ``dt`` (scalar or (N,), s) after the last."""
        x = as_vector(x, self.n, "x")
        step = as_vector(dt, self.n, "dt", scalar_ok=True)
        if not np.all(step > 0):
            raise ValueError("dt must be positive")
        dx = x - self._prev
        if self._any_wrap:
            wrapped = wrap_angle_like_math(dx)
            if wrapped is not dx:
                dx = np.where(self._wrap, wrapped, dx)
        alpha = step / (self.time_constant + step)
        new_rate = self.rate + alpha * (dx / step - self.rate)
        self.rate = np.where(self._primed, new_rate, self.rate)
        self._prev = x.copy()
        self._primed[:] = True
        return self.rate.copy()
