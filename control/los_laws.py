"""Integral (ILOS) and adaptive (ALOS) line-of-sight laws for :class:`control.LOSGuidance`.

Conventions (those of :mod:`control.los`): NED with z down, theta > 0 nose up, psi from north
to east. On a segment with azimuth pi_h and elevation pi_v (> 0 climbing), y_e > 0 is to
starboard of the path and z_e > 0 below it. A law returns the two steering angles a_h, a_v of

    psi_d   = pi_h - a_h
    theta_d = pi_v + a_v

Plain LOS (``law="los"``, handled in :mod:`control.los`): a_h = atan(y_e/Delta_h),
a_v = atan(z_e/Delta_v).

ILOS (Borhaug, Pavlov and Pettersen, IEEE CDC 2008), the horizontal law and its vertical twin:

    a_h = atan((y_e + sigma_h y_int) / Delta_h)
    a_v = atan((z_e + sigma_v z_int) / Delta_v)
    d(y_int)/dt = Delta_h y_e / ((y_e + sigma_h y_int)^2 + Delta_h^2)
    d(z_int)/dt = Delta_v z_e / ((z_e + sigma_v z_int)^2 + Delta_v^2)

ALOS (Fossen and Aguiar, Automatica 163, 2024, 111556), 3-D:

    a_h = beta_hat  + atan(y_e / Delta_h)
    a_v = alpha_hat + atan(z_e / Delta_v)
    d(beta_hat)/dt  = gamma_h Delta_h / sqrt(Delta_h^2 + y_e^2) y_e
    d(alpha_hat)/dt = gamma_v Delta_v / sqrt(Delta_v^2 + z_e^2) z_e

Signs: with water speed u_r and the current V, dy_e/dt = u_r sin(psi - pi_h) + V.n_h and
dz_e/dt = -u_r sin(theta - pi_v) + V.n_v (n_h to starboard, n_v down, both normal to the path).
A current pushing to starboard (or down) makes y_e (or z_e) > 0; the states then grow positive,
psi_d turns to port (theta_d noses up) and the vehicle crabs back against the current.
At steady state on the path, sin(beta_hat) = sin(atan(sigma_h y_int / Delta_h)) = V_perp / u_r,
the crab angle (likewise alpha_hat in the vertical plane). ``beta_hat``/``alpha_hat`` of a law
report that angle for both laws (for ILOS the equivalent atan(sigma y_int / Delta)).

Default gains (``None``): the critically damped values of the small-signal loop on a straight
path without current at the ground speed ``design_speed`` U (default 0.7 m/s, the cruise):
ILOS sigma = U/4 (m/s, independent of Delta), ALOS gamma = U/(4 Delta^2) (rad/(m s)); both give
the characteristic polynomial s^2 + (U/Delta) s + U^2/(4 Delta^2), time constant 2 Delta/U
(17 s for Delta = 6 m: sigma = 0.175 m/s, gamma = 0.0049 rad/(m s)). Larger gains do not speed
the decay (the damping term U/Delta is fixed by Delta), they only make it oscillate; a faster
loop needs a shorter lookahead.

Projection (anti-windup): after each forward-Euler step the estimate is clamped to
|beta_hat| <= beta_max, |alpha_hat| <= alpha_max; for ILOS the integral is clamped so that its
equivalent angle stays in the same set, |sigma y_int| <= Delta tan(beta_max). The ALOS rate is
also bounded by gamma Delta by construction, and the ILOS rate falls as |y_e + sigma y_int|
grows, so a start far off the path winds the states up only to the bounds.

Waypoint switch (``on_switch``): the states estimate the current across the path, which a
constant current keeps in the earth frame, but which the path frame turns with the segment.
``"project"`` (default) reads the states as the normalised current c = V.n / u_r along the old
horizontal and vertical path normals n_h, n_v (c = sin(beta_hat) or the ILOS equivalent), takes
the unobservable along-path part as zero, and re-projects c onto the new normals:
c'_h = c_h (n_h.n_h') + c_v (n_v.n_h'), c'_v = c_h (n_h.n_v') + c_v (n_v.n_v'). A small turn
keeps the estimate, a U-turn flips it, a right-angle turn (where the whole new cross current was
the old along-path current, never seen) zeroes it. It assumes the same water speed on both
legs; with a surge loop holding ground speed, a current along the new leg changes u_r and so
the crab angle, which the states then adapt to. On a 135 deg turn in a 0.3 m/s cross current
(the tests' kinematic plant) "project" gives about half the second-leg error integral of
"reset" and a quarter of "keep" (which steers the wrong way). ``"keep"`` keeps the raw states,
``"reset"`` zeroes them. ``reset()`` zeroes the states (a new run must not inherit the last
current).
"""

from __future__ import annotations

import math
from typing import Protocol

__all__ = [
    "DEFAULT_ALPHA_MAX",
    "DEFAULT_BETA_MAX",
    "DEFAULT_DESIGN_SPEED",
    "LAWS",
    "ON_SWITCH",
    "ALOSLaw",
    "ILOSLaw",
    "make_law",
]

LAWS: tuple[str, ...] = ("los", "ilos", "alos")
ON_SWITCH: tuple[str, ...] = ("project", "keep", "reset")
#: Ground speed (m/s) the default gains are tuned for (the mission's cruise speed).
DEFAULT_DESIGN_SPEED: float = 0.7
#: Bound on the crab-angle estimate (rad): covers cross currents up to half the water speed.
DEFAULT_BETA_MAX: float = math.radians(30.0)
#: Bound on the vertical estimate (rad); the paper's missions keep |theta| under ~0.2 rad.
DEFAULT_ALPHA_MAX: float = math.radians(20.0)


class PathFrame(Protocol):
    """Cosines and sines of a segment's azimuth (ch, sh) and elevation (cv, sv)."""

    ch: float
    sh: float
    cv: float
    sv: float


def _clamp(x: float, lim: float) -> float:
    return lim if x > lim else (-lim if x < -lim else x)


class _Law:
    """State, gains and bounds shared by the laws; ``h``, ``v`` are the two states."""

    __slots__ = (
        "_h_max",
        "_v_max",
        "alpha_max",
        "beta_max",
        "delta_h",
        "delta_v",
        "gain_h",
        "gain_v",
        "h",
        "hold_h",
        "hold_v",
        "on_switch",
        "v",
    )

    def __init__(
        self,
        delta_h: float,
        delta_v: float,
        gain_h: float,
        gain_v: float,
        beta_max: float,
        alpha_max: float,
        on_switch: str,
    ) -> None:
        self.delta_h = delta_h
        self.delta_v = delta_v
        self.gain_h = gain_h
        self.gain_v = gain_v
        self.beta_max = beta_max
        self.alpha_max = alpha_max
        self.on_switch = on_switch
        self._h_max, self._v_max = self._state_bounds()
        self.h = 0.0
        self.v = 0.0
        # Anti-windup (control.allocation): +1 (-1) stops h (v) from growing (shrinking),
        # the direction the actuators cannot follow; 0 lets it move. Set by the caller.
        self.hold_h = 0
        self.hold_v = 0

    def reset(self) -> None:
        self.h = 0.0
        self.v = 0.0
        self.hold_h = 0
        self.hold_v = 0

    def _advance(self, h: float, v: float) -> None:
        """Take the stepped states (h, v), except where they move against a hold."""
        if not (self.hold_h and (h - self.h) * self.hold_h > 0.0):
            self.h = h
        if not (self.hold_v and (v - self.v) * self.hold_v > 0.0):
            self.v = v

    def _state_bounds(self) -> tuple[float, float]:
        """The projection bounds on ``h``, ``v`` that keep beta_hat, alpha_hat in bounds."""
        raise NotImplementedError

    def step(self, ye: float, ze: float, dt: float, adapt_h: bool) -> tuple[float, float]:
        """Steering angles (a_h, a_v) from the current states, then one Euler step of them."""
        raise NotImplementedError

    def _ratios(self) -> tuple[float, float]:
        """The states as normalised cross currents c_h, c_v (sines of the equivalent angles)."""
        raise NotImplementedError

    def _set_ratios(self, c_h: float, c_v: float) -> None:
        raise NotImplementedError

    @property
    def beta_hat(self) -> float:
        """The horizontal state as an angle (rad): the crab angle it holds on the path."""
        raise NotImplementedError

    @property
    def alpha_hat(self) -> float:
        """The vertical state as an angle (rad)."""
        raise NotImplementedError

    def switch(self, old: PathFrame, new: PathFrame) -> None:
        """Carry the states from segment ``old`` to segment ``new`` (see module docstring)."""
        if self.on_switch == "keep":
            return
        if self.on_switch == "reset":
            self.reset()
            return
        c_h, c_v = self._ratios()
        # Path normals n_h = (-sh, ch, 0), n_v = (ch sv, sh sv, cv), as y_e, z_e are measured.
        hh = old.sh * new.sh + old.ch * new.ch
        vh = old.sv * (old.sh * new.ch - old.ch * new.sh)
        hv = new.sv * (old.ch * new.sh - old.sh * new.ch)
        vv = old.sv * new.sv * hh + old.cv * new.cv
        self._set_ratios(
            _clamp(c_h * hh + c_v * vh, math.sin(self.beta_max)),
            _clamp(c_h * hv + c_v * vv, math.sin(self.alpha_max)),
        )


class ILOSLaw(_Law):
    """Integral LOS: gains sigma_h, sigma_v (m/s); states y_int, z_int (s)."""

    __slots__ = ()

    def _state_bounds(self) -> tuple[float, float]:
        # |sigma y_int| <= Delta tan(beta_max): the equivalent angle stays within beta_max.
        return (
            self.delta_h * math.tan(self.beta_max) / self.gain_h,
            self.delta_v * math.tan(self.alpha_max) / self.gain_v,
        )

    def step(self, ye: float, ze: float, dt: float, adapt_h: bool) -> tuple[float, float]:
        dh = self.delta_h
        dv = self.delta_v
        eh = ye + self.gain_h * self.h
        ev = ze + self.gain_v * self.v
        h = _clamp(self.h + dt * dh * ye / (eh * eh + dh * dh), self._h_max) if adapt_h else self.h
        self._advance(h, _clamp(self.v + dt * dv * ze / (ev * ev + dv * dv), self._v_max))
        return math.atan(eh / dh), math.atan(ev / dv)

    def _ratios(self) -> tuple[float, float]:
        eh = self.gain_h * self.h
        ev = self.gain_v * self.v
        return (
            eh / math.sqrt(eh * eh + self.delta_h * self.delta_h),
            ev / math.sqrt(ev * ev + self.delta_v * self.delta_v),
        )

    def _set_ratios(self, c_h: float, c_v: float) -> None:
        self.h = self.delta_h * c_h / math.sqrt(1.0 - c_h * c_h) / self.gain_h
        self.v = self.delta_v * c_v / math.sqrt(1.0 - c_v * c_v) / self.gain_v

    @property
    def beta_hat(self) -> float:
        return math.atan(self.gain_h * self.h / self.delta_h)

    @property
    def alpha_hat(self) -> float:
        return math.atan(self.gain_v * self.v / self.delta_v)


class ALOSLaw(_Law):
    """Adaptive LOS: gains gamma_h, gamma_v (rad/(m s)); states beta_hat, alpha_hat (rad)."""

    __slots__ = ()

    def _state_bounds(self) -> tuple[float, float]:
        return self.beta_max, self.alpha_max

    def step(self, ye: float, ze: float, dt: float, adapt_h: bool) -> tuple[float, float]:
        dh = self.delta_h
        dv = self.delta_v
        a_h = self.h + math.atan(ye / dh)
        a_v = self.v + math.atan(ze / dv)
        h = self.h
        if adapt_h:
            rate = self.gain_h * dh / math.sqrt(dh * dh + ye * ye) * ye
            h = _clamp(self.h + dt * rate, self._h_max)
        rate = self.gain_v * dv / math.sqrt(dv * dv + ze * ze) * ze
        self._advance(h, _clamp(self.v + dt * rate, self._v_max))
        return a_h, a_v

    def _ratios(self) -> tuple[float, float]:
        return math.sin(self.h), math.sin(self.v)

    def _set_ratios(self, c_h: float, c_v: float) -> None:
        self.h = math.asin(c_h)
        self.v = math.asin(c_v)

    @property
    def beta_hat(self) -> float:
        return self.h

    @property
    def alpha_hat(self) -> float:
        return self.v


def _gain(value: float | None, default: float, name: str) -> float:
    g = default if value is None else float(value)
    if not (g > 0.0 and math.isfinite(g)):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return g


def make_law(
    law: str,
    delta_h: float,
    delta_v: float,
    *,
    sigma: float | None = None,
    sigma_vertical: float | None = None,
    gamma: float | None = None,
    gamma_vertical: float | None = None,
    beta_max: float = DEFAULT_BETA_MAX,
    alpha_max: float = DEFAULT_ALPHA_MAX,
    on_switch: str = "project",
    design_speed: float = DEFAULT_DESIGN_SPEED,
) -> ILOSLaw | ALOSLaw | None:
    """The law object for ``law`` (None for plain ``"los"``), gains checked and defaulted.

    ``delta_h``, ``delta_v``: lookahead distances (m). Gains left ``None`` take the critically
    damped defaults for ``design_speed`` (module docstring).
    """
    if law not in LAWS:
        raise ValueError(f"law must be one of {LAWS}, got {law!r}")
    if on_switch not in ON_SWITCH:
        raise ValueError(f"on_switch must be one of {ON_SWITCH}, got {on_switch!r}")
    for name, bound in (("beta_max", beta_max), ("alpha_max", alpha_max)):
        # Below pi/2 so one wrap of psi_d suffices and the ILOS bound tan(.) is finite.
        if not 0.0 < bound < 0.5 * math.pi:
            raise ValueError(f"{name} must be in (0, pi/2), got {bound!r}")
    u = _gain(design_speed, DEFAULT_DESIGN_SPEED, "design_speed")
    if law == "los":
        return None
    # Gains of the law not chosen are ignored, so a scenario may carry both sets.
    if law == "ilos":
        cls, names, given = ILOSLaw, ("sigma", "sigma_vertical"), (sigma, sigma_vertical)
        defaults = (0.25 * u, 0.25 * u)
    else:
        cls, names, given = ALOSLaw, ("gamma", "gamma_vertical"), (gamma, gamma_vertical)
        defaults = (0.25 * u / (delta_h * delta_h), 0.25 * u / (delta_v * delta_v))
    g_h, g_v = (_gain(g, d, n) for g, d, n in zip(given, defaults, names, strict=True))
    return cls(delta_h, delta_v, g_h, g_v, beta_max, alpha_max, on_switch)
