"""The paper's hydrodynamic terms (Eq. 12-13) in Fossen's matrix form, as pure functions.

No MuJoCo here: these are the readable definitions that the fast per-step kernels in
``kernels.py`` are tested against. Vectors are in the body frame FRD, ordered
[surge, sway, heave, roll, pitch, yaw]. Velocities are relative to the water,
nu_r = nu - nu_current, where a constant current is zero by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

Vec6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class HydroParams:
    """Rigid body, added mass, damping and hydrostatics of the vehicle (SI units)."""

    mass: float  # rigid-body mass m [kg]
    # The hull body's principal inertia Ixx, Iyy, Izz [kg m^2] as the MJCF carries it: the
    # rigid inertia plus any rotational added inertia, which moves exactly as rigid inertia
    # does (same kinetic-energy form), so MuJoCo integrates it with its gyroscopic terms.
    inertia: tuple[float, float, float]
    mass_total: Vec6  # m11 .. m66: rigid body plus added mass
    damping_linear: Vec6  # Xu Yv Zw Kp Mq Nr
    damping_quadratic: Vec6  # Xuu Yvv Zww Kpp Mqq Nrr
    density: float  # water density rho [kg/m^3]
    volume: float  # displaced volume V [m^3]
    z_gravity: float  # zG, below the body origin [m]
    z_buoyancy: float  # zB [m]
    # |g| of the scene the hull is in [m/s^2]: W and B follow it (the paper's is 9.8).
    gravity: float = 9.8

    @property
    def buoyancy(self) -> float:
        """B = rho |g| V [N] (in this order: the paper's 1025 * 9.8 * (185/1025) is 1813.0)."""
        return self.density * self.gravity * self.volume

    @property
    def weight(self) -> float:
        """W = m |g| [N], written B m / (rho V): a neutral hull (m = rho V) has W == B exactly."""
        displaced = self.density * self.volume
        return (
            self.buoyancy * (self.mass / displaced) if displaced > 0 else self.mass * self.gravity
        )

    @property
    def rigid(self) -> Vec6:
        return (self.mass, self.mass, self.mass, *self.inertia)

    @property
    def added_mass(self) -> Vec6:
        """Diagonal of M_A = M - M_RB (Fossen's -X_udot, ..., -N_rdot)."""
        return tuple(t - r for t, r in zip(self.mass_total, self.rigid, strict=True))  # type: ignore[return-value]

    @property
    def restoring_moment_arm(self) -> float:
        """zG W - zB B [N m]: the pitch/roll restoring stiffness."""
        return self.z_gravity * self.weight - self.z_buoyancy * self.buoyancy

    def with_stable_restoring(self, bg: float) -> HydroParams:
        """Variant with the centre of gravity ``bg`` metres below the centre of buoyancy."""
        return replace(self, z_gravity=self.z_buoyancy + bg)


def paper_params() -> HydroParams:
    """Section 5.1 of the paper, as models/uuv/uuv.xml carries it.

    The body inertia 3.2, 80, 80 is the rigid 3.2, 40, 40 plus the rotational added inertia
    0, 40, 40 (the model card's split), so ``added_mass`` is 30, 70, 70, 0, 0, 0: the part
    that MuJoCo does not carry as body inertia.
    """
    return HydroParams(
        mass=185.0,
        inertia=(3.2, 80.0, 80.0),
        mass_total=(215.0, 255.0, 255.0, 3.2, 80.0, 80.0),
        damping_linear=(70.0, 100.0, 100.0, 10.0, 50.0, 50.0),
        damping_quadratic=(100.0, 200.0, 200.0, 10.0, 100.0, 100.0),
        density=1025.0,
        volume=185.0 / 1025.0,  # neutral: W = B = 185 x 9.8 = 1813 N at the paper's g
        z_gravity=0.01,
        z_buoyancy=0.01,
        gravity=9.8,
    )


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def added_mass_coriolis(nu: np.ndarray, added_mass: np.ndarray) -> np.ndarray:
    """C_A(nu) for a diagonal M_A (Fossen 2011, Eq. 6.43); skew-symmetric by construction."""
    a1 = added_mass[:3] * nu[:3]
    a2 = added_mass[3:] * nu[3:]
    c = np.zeros((6, 6))
    c[:3, 3:] = -skew(a1)
    c[3:, :3] = -skew(a1)
    c[3:, 3:] = -skew(a2)
    return c


def damping(nu: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> np.ndarray:
    """D(nu) nu: linear plus quadratic, diagonal."""
    return (np.asarray(linear) + np.asarray(quadratic) * np.abs(nu)) * nu


def restoring(phi: float, theta: float, params: HydroParams) -> np.ndarray:
    """g(eta) for CG and CB on the body z axis (Fossen 2011, Eq. 4.6)."""
    W, B = params.weight, params.buoyancy
    bg = params.restoring_moment_arm
    ct, st, cf, sf = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    return np.array(
        [(W - B) * st, -(W - B) * ct * sf, -(W - B) * ct * cf, bg * ct * sf, bg * st, 0.0]
    )


def hydrodynamic_force(
    nu_r: np.ndarray, phi: float, theta: float, params: HydroParams
) -> np.ndarray:
    """Every hydrodynamic term but the acceleration one: -C_A(nu_r) nu_r - D(nu_r) nu_r - g."""
    ma = np.asarray(params.added_mass)
    return (
        -added_mass_coriolis(nu_r, ma) @ nu_r
        - damping(nu_r, np.asarray(params.damping_linear), np.asarray(params.damping_quadratic))
        - restoring(phi, theta, params)
    )
