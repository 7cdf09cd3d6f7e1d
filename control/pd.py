"""PD attitude controller of the paper (Eq. 14, 19), saturated.

    tau = Kp * e + Kd * de/dt,   e = desired - actual (yaw wrapped),   |tau| <= 200 N m

Paper gains: Kp = 7000 for both axes, Kd_q = 346 (pitch), Kd_r = 155.25 (yaw). With Kp = 7000
the output saturates for |e| > 200/7000 = 0.029 rad, i.e. for most of a large step.

Source of de/dt (a choice; the paper is silent): the missions pass the *measured* rate,
``error_rate = desired_rate - measured_rate`` with ``measured_rate = q`` for pitch and
``psidot = r / cos(theta)`` for yaw (Eq. 7; ~ r at small pitch), and ``desired_rate = 0``
(the LOS set point is treated as piecewise constant). Differentiating the error numerically
would kick on every set-point jump (waypoint switch) and amplify sensor noise; the measured
rate avoids both. When a set-point rate is wanted (e.g. a smoothly moving lookahead set point),
:class:`FilteredDifference` gives a low-pass-filtered backward difference of the set point to use
as ``desired_rate``.
"""

from __future__ import annotations

import math

from control.angles import wrap_angle

__all__ = [
    "KD_PITCH",
    "KD_YAW",
    "KP",
    "TORQUE_LIMIT",
    "TUNED_PD_PITCH",
    "TUNED_PD_YAW",
    "FilteredDifference",
    "PDController",
    "error_rate",
]

KP: float = 7000.0
KD_PITCH: float = 346.0
KD_YAW: float = 155.25
TORQUE_LIMIT: float = 200.0
# (Kp, Kd) tuned on equal terms with the FLC's scaling: ``python -m control.calibrate_1dof
# --controller pd`` (seeded DE, popsize 12, maxiter 60, the same ITAE + overshoot objective
# on the same 1-DOF steps), kept to 3 significant digits. Kd ends on the box's edge: on this
# plant the objective keeps rewarding stiffer, near bang-bang control (see docs/control.md).
TUNED_PD_PITCH: tuple[float, float] = (19900.0, 3000.0)
TUNED_PD_YAW: tuple[float, float] = (19600.0, 3000.0)


def error_rate(measured_rate: float, desired_rate: float = 0.0) -> float:
    """de/dt for e = desired - actual: ``desired_rate - measured_rate``."""
    return desired_rate - measured_rate


class PDController:
    """Saturated PD: ``ctrl(error, error_rate) -> torque``."""

    def __init__(
        self,
        kp: float,
        kd: float,
        limit: float = TORQUE_LIMIT,
        wrap_error: bool = False,
        name: str = "",
    ) -> None:
        if limit <= 0:
            raise ValueError("limit must be positive")
        self.kp = float(kp)
        self.kd = float(kd)
        self.limit = float(limit)
        self.wrap_error = bool(wrap_error)
        self.name = name

    @classmethod
    def paper_pitch(cls) -> PDController:
        """Kp = 7000, Kd_q = 346, saturated to +-200 N m."""
        return cls(KP, KD_PITCH, TORQUE_LIMIT, wrap_error=False, name="paper_pitch")

    @classmethod
    def paper_yaw(cls) -> PDController:
        """Kp = 7000, Kd_r = 155.25, saturated to +-200 N m, yaw error wrapped."""
        return cls(KP, KD_YAW, TORQUE_LIMIT, wrap_error=True, name="paper_yaw")

    @classmethod
    def tuned_pitch(cls) -> PDController:
        """``TUNED_PD_PITCH`` gains, saturated to +-200 N m."""
        return cls(*TUNED_PD_PITCH, TORQUE_LIMIT, wrap_error=False, name="tuned_pitch")

    @classmethod
    def tuned_yaw(cls) -> PDController:
        """``TUNED_PD_YAW`` gains, saturated to +-200 N m, yaw error wrapped."""
        return cls(*TUNED_PD_YAW, TORQUE_LIMIT, wrap_error=True, name="tuned_yaw")

    def __call__(self, error: float, error_rate: float) -> float:
        if self.wrap_error and not (-math.pi <= error < math.pi):
            error = wrap_angle(error)
        out = self.kp * error + self.kd * error_rate
        lim = self.limit
        if out > lim:
            return lim
        if out < -lim:
            return -lim
        return out

    def __repr__(self) -> str:
        return f"PDController(kp={self.kp}, kd={self.kd}, limit={self.limit}, name={self.name!r})"


class FilteredDifference:
    """Low-pass filtered backward difference: an estimate of a signal's rate.

    ``rate_k = rate_{k-1} + (dt / (T + dt)) * ((x_k - x_{k-1}) / dt - rate_{k-1})`` (first-order
    filter with time constant ``T``; ``T = 0`` is the raw difference). With ``wrap=True`` the
    difference is wrapped to [-pi, pi) (for yaw). The first call returns 0.
    """

    def __init__(self, time_constant: float = 0.05, wrap: bool = False) -> None:
        if time_constant < 0:
            raise ValueError("time_constant must be >= 0")
        self.time_constant = float(time_constant)
        self.wrap = bool(wrap)
        self.reset()

    def reset(self) -> None:
        self._prev: float | None = None
        self.rate = 0.0

    def update(self, x: float, dt: float) -> float:
        if dt <= 0:
            raise ValueError("dt must be positive")
        if self._prev is None:
            self._prev = x
            return self.rate
        dx = x - self._prev
        if self.wrap:
            dx = wrap_angle(dx)
        self._prev = x
        alpha = dt / (self.time_constant + dt)
        self.rate += alpha * (dx / dt - self.rate)
        return self.rate
