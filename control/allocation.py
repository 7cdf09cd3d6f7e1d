"""Control allocation: desired moments and surge force -> fin angles and propeller speed.

The attitude controllers (FLC, PD) and the surge loop produce (tau1, tau5, tau6): a surge
force [N] and pitch and yaw moments [N m], body FRD. A torpedo vehicle makes them with
control surfaces and a propeller, whose forces grow with the square of the speed:

* a fin at deflection delta gives the lift 0.5 rho U^2 A C_L delta along its lift axis at its
  centre of pressure r, so the moment r x lift is linear in delta with the effectiveness
  b = 0.5 rho A C_L (r x l) U^2 (per radian). Stacking the fins' pitch and yaw components
  gives a 2 x n matrix B(U) = B0 U^2; the allocation is delta = pinv(B0) tau / U^2, each
  deflection then clipped at its limit (the smaller of its angle limit and its stall angle).
* the propeller's thrust (1 - t) rho D^4 (K_T0 n^2 + K_T' (V_a / D) n), K_T linear in the
  advance ratio J = V_a / (n D), V_a = (1 - w) U, n in rev/s, is inverted for n (the positive
  root; when no forward speed gives the thrust, the bollard law reversed), then clipped at
  the rpm limit.

Low speed: U is taken as max(|U|, ``min_speed``), so u -> 0 never divides by zero: the fins
simply saturate (they can give no moment at rest, whatever the angle).

Anti-windup: ``Allocation.saturated`` says, per channel (surge, pitch, yaw), in which
direction the demand could not be met (+1, -1, or 0). A loop that integrates stops
integrating in that direction (the surge PI through ``surge_limits``, which sets its own
clamping range; the ILOS through ``LOSGuidance.hold``).

Plain floats and tuples, no MuJoCo: the vehicle side reads the coefficients from its model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Allocation", "FinAllocator", "FinSpec", "PropellerSpec"]

#: Below this speed [m/s] the allocation plans for this speed (the low-speed guard).
DEFAULT_MIN_SPEED = 0.2
_TOL = 1e-9


def _cross(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True)
class FinSpec:
    """One control surface as the allocation sees it (body FRD, SI, radians)."""

    name: str
    area: float  # m^2
    lift_slope: float  # C_L per rad
    position: tuple[float, float, float]  # CO -> centre of pressure
    lift_axis: tuple[float, float, float]  # lift direction for delta > 0
    max_angle: float  # rad
    stall_angle: float = math.inf  # rad; past it the lift stops growing

    def __post_init__(self) -> None:
        if not (self.area > 0 and self.lift_slope > 0 and self.max_angle > 0):
            raise ValueError(f"fin {self.name!r}: area, lift slope and max angle must be > 0")

    @property
    def limit(self) -> float:
        """The deflection past which the lift grows no more [rad]."""
        return min(self.max_angle, self.stall_angle if self.stall_angle > 0 else math.inf)

    def moment_per_rad(self, rho: float) -> tuple[float, float]:
        """(pitch, yaw) moment per radian and per (m/s)^2 of flow: 0.5 rho A C_L (r x l)."""
        m = _cross(self.position, self.lift_axis)
        k = 0.5 * rho * self.area * self.lift_slope
        return k * m[1], k * m[2]


@dataclass(frozen=True)
class PropellerSpec:
    """The propeller's thrust law (K_T linear in J), as the plugin and PVS have it."""

    diameter: float  # m
    kt_0: float  # K_T at J = 0
    kt_at_j_max: float
    j_max: float
    wake_fraction: float  # V_a = (1 - w) U
    thrust_deduction: float  # the hull feels (1 - t) T
    max_rpm: float

    def __post_init__(self) -> None:
        if not (self.diameter > 0 and self.kt_0 > 0 and self.j_max > 0 and self.max_rpm > 0):
            raise ValueError("propeller: diameter, K_T(0), J_max and max rpm must be > 0")

    def _coefficients(self, rho: float, speed: float) -> tuple[float, float, float]:
        """(scale, a, b): surge force = scale (a n^2 + b n) for n >= 0 [rev/s]."""
        d = self.diameter
        scale = (1.0 - self.thrust_deduction) * rho * d**4
        advance = (1.0 - self.wake_fraction) * max(speed, 0.0)
        b = (self.kt_at_j_max - self.kt_0) / self.j_max * advance / d
        return scale, self.kt_0, b

    def thrust(self, rpm: float, speed: float, rho: float) -> float:
        """The surge force on the hull [N] at shaft speed ``rpm`` and flow speed ``speed``."""
        scale, a, b = self._coefficients(rho, speed)
        n = rpm / 60.0
        if n > 0.0:
            return scale * (a * n * n + b * n)
        return -scale * a * n * n

    def rpm_for(self, force: float, speed: float, rho: float) -> float:
        """The shaft speed [rpm] whose surge force is ``force`` (unclipped)."""
        scale, a, b = self._coefficients(rho, speed)
        x = force / scale
        disc = b * b + 4.0 * a * x
        if x >= 0.0 or (b < 0.0 and disc >= 0.0):
            return 60.0 * (-b + math.sqrt(max(disc, 0.0))) / (2.0 * a)
        return -60.0 * math.sqrt(-x / a)  # reversed: the bollard K_T


@dataclass(frozen=True)
class Allocation:
    """One allocation: the actuator commands and what they give."""

    fins: tuple[float, ...]  # deflections [rad], the fins' order
    rpm: float
    achieved: tuple[float, float, float]  # (tau1, tau5, tau6) the commands give
    saturated: tuple[int, int, int]  # per channel: sign of the demand not met, else 0


class FinAllocator:
    """(tau1, tau5, tau6) at flow speed U -> fin deflections and propeller rpm.

    ``fins`` in the vehicle's actuator order; ``rho`` the water density the coefficients were
    made with. ``min_speed`` is the low-speed guard [m/s].
    """

    def __init__(
        self,
        rho: float,
        fins: tuple[FinSpec, ...],
        propeller: PropellerSpec,
        min_speed: float = DEFAULT_MIN_SPEED,
    ) -> None:
        if not (rho > 0 and min_speed > 0):
            raise ValueError("rho and min_speed must be > 0")
        if not fins:
            raise ValueError("fin allocation needs at least one fin")
        self.rho = float(rho)
        self.fins = tuple(fins)
        self.propeller = propeller
        self.min_speed = float(min_speed)
        # B0 (2 x n): rows pitch, yaw; columns the fins. Its pseudo-inverse (n x 2).
        self._limits = tuple(f.limit for f in self.fins)
        cols = [f.moment_per_rad(self.rho) for f in self.fins]
        self.b0 = (tuple(c[0] for c in cols), tuple(c[1] for c in cols))
        self.b0_pinv = _pinv_2xn(self.b0)
        if all(abs(v) < 1e-12 for row in self.b0_pinv for v in row):
            raise ValueError("the fins give no pitch or yaw moment")

    def effective_speed(self, speed: float) -> float:
        return max(abs(speed), self.min_speed)

    def moments(self, fins: tuple[float, ...], speed: float) -> tuple[float, float]:
        """(pitch, yaw) moments of deflections ``fins`` at ``speed`` (no guard: the physics)."""
        s2 = speed * speed
        clipped = [min(max(d, -lim), lim) for d, lim in zip(fins, self._limits, strict=True)]
        p = sum(b * d for b, d in zip(self.b0[0], clipped, strict=True))
        y = sum(b * d for b, d in zip(self.b0[1], clipped, strict=True))
        return p * s2, y * s2

    def moment_limits(self, speed: float) -> tuple[float, float]:
        """The largest |pitch|, |yaw| moment the fins give alone at ``speed`` (guarded)."""
        s2 = self.effective_speed(speed) ** 2
        return (
            s2 * sum(abs(b) * f.limit for b, f in zip(self.b0[0], self.fins, strict=True)),
            s2 * sum(abs(b) * f.limit for b, f in zip(self.b0[1], self.fins, strict=True)),
        )

    def surge_limits(self, speed: float) -> tuple[float, float]:
        """(min, max) surge force at ``speed`` from the rpm limit [N]."""
        prop, n = self.propeller, self.propeller.max_rpm
        return prop.thrust(-n, speed, self.rho), prop.thrust(n, speed, self.rho)

    def allocate(self, tau1: float, tau5: float, tau6: float, speed: float) -> Allocation:
        """The commands for the demand at flow speed ``speed`` [m/s] (the surge speed u)."""
        s2 = self.effective_speed(speed) ** 2
        fins = []
        for (kp, ky), lim in zip(self.b0_pinv, self._limits, strict=True):
            d = (kp * tau5 + ky * tau6) / s2
            fins.append(lim if d > lim else (-lim if d < -lim else d))
        fins_t = tuple(fins)
        ach5, ach6 = self.moments(fins_t, math.sqrt(s2))
        prop = self.propeller
        rpm = prop.rpm_for(tau1, max(speed, 0.0), self.rho)
        rpm = (
            prop.max_rpm if rpm > prop.max_rpm else (-prop.max_rpm if rpm < -prop.max_rpm else rpm)
        )
        ach1 = prop.thrust(rpm, max(speed, 0.0), self.rho)
        return Allocation(
            fins_t,
            rpm,
            (ach1, ach5, ach6),
            (_short(tau1, ach1), _short(tau5, ach5), _short(tau6, ach6)),
        )


def _short(demand: float, achieved: float) -> int:
    """+1 / -1 when the demand exceeds what was achieved in that direction, else 0."""
    tol = _TOL * max(1.0, abs(demand))
    if demand > achieved + tol and demand > 0.0:
        return 1
    if demand < achieved - tol and demand < 0.0:
        return -1
    return 0


def _pinv_2xn(b: tuple[tuple[float, ...], tuple[float, ...]]) -> tuple[tuple[float, float], ...]:
    """Moore-Penrose pseudo-inverse of a 2 x n matrix, as n rows (pitch gain, yaw gain)."""
    r0, r1 = b
    a00 = sum(x * x for x in r0)
    a01 = sum(x * y for x, y in zip(r0, r1, strict=True))
    a11 = sum(y * y for y in r1)
    det = a00 * a11 - a01 * a01
    scale = max(a00, a11, 1e-300)
    if abs(det) > 1e-12 * scale * scale:  # B^T (B B^T)^-1
        i00, i01, i11 = a11 / det, -a01 / det, a00 / det
        return tuple((x * i00 + y * i01, x * i01 + y * i11) for x, y in zip(r0, r1, strict=True))
    # Rank one (or zero): the moments a single direction can give; the other is left alone.
    inv0 = 1.0 / a00 if a00 > 1e-300 else 0.0
    inv1 = 1.0 / a11 if a11 > 1e-300 else 0.0
    if a00 >= a11:
        return tuple((x * inv0, 0.0) for x in r0)
    return tuple((0.0, y * inv1) for y in r1)
