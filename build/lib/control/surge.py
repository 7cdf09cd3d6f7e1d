"""Surge-speed loop: PI on u with drag feedforward and anti-windup, writes tau1 (N).

    tau1 = clip(Xu u_d + Xuu |u_d| u_d  +  kp (u_d - u)  +  ki * integral(u_d - u) dt)

The paper says only "constant velocity"; this loop holds the cruise speed u_d. Anti-windup is
by clamping (conditional integration): the integrator does not integrate while the output is
saturated in the direction the error would push it.

Gain sizing on m11 udot = -Xu u - Xuu |u| u + tau1 (m11 = 215, Xu = 70, Xuu = 100): linearised
at u_d = 1 m/s the plant is 1 / (215 s + 270); with kp = 300 N s/m and ki = 150 N/m the closed
loop 215 s^2 + 570 s + 150 has poles at -0.3 and -2.35 rad/s (no overshoot); the feedforward
carries the steady-state drag, so the integrator only trims model error.
"""

from __future__ import annotations

import math

__all__ = ["DEFAULT_TAU1_LIMIT", "SurgeController"]

XU = 70.0
XUU = 100.0
#: +-(Xu u + Xuu u^2) at u = 2.5 m/s = 800 N (pass the vehicle model's range instead).
DEFAULT_TAU1_LIMIT: float = XU * 2.5 + XUU * 2.5**2


class SurgeController:
    """PI + feedforward surge-speed controller; ``update(u, dt) -> tau1``.

    Args:
        u_d: cruise speed (m/s), may be changed between calls (``ctrl.u_d = ...``).
        kp, ki: PI gains (N s/m, N/m).
        tau_min, tau_max: output range (N); default +-:data:`DEFAULT_TAU1_LIMIT`.
        xu, xuu: drag coefficients used by the feedforward (0 disables it).
    """

    def __init__(
        self,
        u_d: float = 1.0,
        kp: float = 300.0,
        ki: float = 150.0,
        tau_min: float = -DEFAULT_TAU1_LIMIT,
        tau_max: float = DEFAULT_TAU1_LIMIT,
        xu: float = XU,
        xuu: float = XUU,
    ) -> None:
        if not tau_min < tau_max:
            raise ValueError("tau_min must be < tau_max")
        if kp < 0 or ki < 0:
            raise ValueError("gains must be non-negative")
        self.u_d = float(u_d)
        self.kp = float(kp)
        self.ki = float(ki)
        self.tau_min = float(tau_min)
        self.tau_max = float(tau_max)
        self.xu = float(xu)
        self.xuu = float(xuu)
        self.reset()

    def reset(self) -> None:
        self.integral = 0.0

    def feedforward(self, u_d: float) -> float:
        """Steady-state drag at u_d: Xu u_d + Xuu |u_d| u_d."""
        return self.xu * u_d + self.xuu * abs(u_d) * u_d

    def update(self, u: float, dt: float) -> float:
        """One control step from the measured surge speed ``u`` (m/s); returns tau1 (N)."""
        if not dt > 0:
            raise ValueError("dt must be positive")
        e = self.u_d - u
        base = self.feedforward(self.u_d) + self.kp * e
        trial = self.integral + self.ki * e * dt
        out = base + trial
        if out > self.tau_max:
            if e < 0.0:
                self.integral = trial
            out = base + self.integral
        elif out < self.tau_min:
            if e > 0.0:
                self.integral = trial
            out = base + self.integral
        else:
            self.integral = trial
        if out > self.tau_max:
            return self.tau_max
        if out < self.tau_min:
            return self.tau_min
        return out if math.isfinite(out) else 0.0

    __call__ = update
