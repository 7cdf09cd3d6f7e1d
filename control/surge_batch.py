"""N surge-speed loops (:class:`control.surge.SurgeController`) in one numpy call.

``SurgeBatch.from_controllers([s0, s1, ...]).update(u, dt) -> tau1`` (N,), vehicle k's value
bit for bit ``s_k.update(u[k], dt)``, the integrators (anti-windup by conditional integration)
kept per vehicle. ``u_d`` is an (N,) array the caller may change between calls (the mission
sets one vehicle's ``u_d`` to 0 to hover). Only IEEE arithmetic, in the scalar order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from control.batch_math import as_vector, check_count
from control.surge import SurgeController

__all__ = ["SurgeBatch"]


class SurgeBatch:
    """PI + feedforward surge loops; state ``integral`` (N,), set point ``u_d`` (N,)."""

    def __init__(self, controllers: Sequence[SurgeController]) -> None:
        self.n = check_count(controllers, "controllers", SurgeController)
        cs = controllers
        self.u_d = np.array([c.u_d for c in cs])
        self.kp = np.array([c.kp for c in cs])
        self.ki = np.array([c.ki for c in cs])
        self.tau_min = np.array([c.tau_min for c in cs])
        self.tau_max = np.array([c.tau_max for c in cs])
        self.xu = np.array([c.xu for c in cs])
        self.xuu = np.array([c.xuu for c in cs])
        self.integral = np.array([c.integral for c in cs])  # the current state, copied

    @classmethod
    def from_controllers(cls, controllers: Sequence[SurgeController]) -> SurgeBatch:
        """One vehicle per controller, in order (state copied; the controllers are not used)."""
        return cls(controllers)

    def __len__(self) -> int:
        return self.n

    def __repr__(self) -> str:
        return f"SurgeBatch(n={self.n})"

    def reset(self) -> None:
        self.integral = np.zeros(self.n)

    def feedforward(self, u_d: np.ndarray) -> np.ndarray:
        """Steady-state drag at ``u_d`` (N,): Xu u_d + Xuu |u_d| u_d."""
        return self.xu * u_d + self.xuu * np.abs(u_d) * u_d

    def update(self, u: np.ndarray, dt: float | np.ndarray) -> np.ndarray:
        """tau1 (N,) from the measured surge speeds ``u`` (N,); ``dt`` scalar or (N,) (s)."""
        u = as_vector(u, self.n, "u")
        if np.ndim(dt) == 0:
            step: float | np.ndarray = float(dt)
            if not step > 0:
                raise ValueError("dt must be positive")
        else:
            step = as_vector(dt, self.n, "dt")
            if np.count_nonzero(step > 0) != self.n:
                raise ValueError("dt must be positive")
        u_d = as_vector(self.u_d, self.n, "u_d")
        e = u_d - u
        base = self.feedforward(u_d) + self.kp * e
        trial = self.integral + self.ki * e * step
        out = base + trial
        high = out > self.tau_max
        low = out < self.tau_min  # never with high, as tau_min < tau_max
        # Integrate unless saturated in the direction the error pushes (the scalar's
        # branches; a NaN error makes out NaN, so high and low are False and it integrates).
        hold = (high & (e >= 0.0)) | (low & (e <= 0.0))
        self.integral = np.where(hold, self.integral, trial)
        # base + the integral is the output in every branch (unsaturated it is base + trial).
        out = base + self.integral
        # The scalar's two ifs (tau_max first); a NaN stays NaN and becomes 0 below.
        out = np.minimum(np.maximum(out, self.tau_min), self.tau_max)
        nan = np.isnan(out)
        if np.count_nonzero(nan):
            out[nan] = 0.0
        return out

    __call__ = update
