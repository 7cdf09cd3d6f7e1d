"""A Fossen-form 6-DOF vehicle (numpy only), and the REMUS 100 as PVS publishes it.

Frames and units as everywhere in the package (see ``uuv_mujoco.frames``): NED earth
frame, FRD body frame, ZYX Euler angles, SI units, radians. The equations of motion are
written about the body origin CO (the centre of the hull), with the centre of gravity CG
and the centre of buoyancy CB anywhere (Fossen 2021, eqs. 6.1-6.5)::

    eta_dot = J(eta) nu
    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu) nu + D(nu) nu + g(eta) = tau

where tau sums the hull lift and drag, the cross-flow drag, the control surfaces and the
propeller. The actuators (fins, shaft speed) are first-order lags towards their commands,
with their deflection (or speed) held inside a limit and an optional rate limit.

An ocean current (constant and irrotational, ``FossenVehicle.current``, NED m/s) enters
as Fossen does it (2021, sec. 10.3): every hydrodynamic term sees the velocity relative to
the water, nu_r = nu - [R^T v_c, 0], the added mass M_A d(nu_r)/dt with
d/dt [R^T v_c, 0] = [-w x R^T v_c, 0]; the rigid body keeps nu (C_RB(nu) nu)::

    (M_RB + M_A) nu_dot = tau(nu_r) - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta)
                          + M_A [-w x R^T v_c, 0]

The parameters (and ``remus100()``, the REMUS 100 of PythonVehicleSimulator) are in
``fossen_params``; they are re-exported here.
"""

from __future__ import annotations

import math

import numpy as np

from ..frames import rotation_ned_from_euler
from .fossen_params import Fin, FossenParams, Propeller, Vec3, remus100, replaced

__all__ = ["Fin", "FossenParams", "FossenVehicle", "Propeller", "remus100", "replaced"]


def skew(a: np.ndarray) -> np.ndarray:
    """S(a), with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs ten times more on vectors this small)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def rigid_body_mass(mass: float, inertia_cg: Vec3, r_cg: Vec3) -> np.ndarray:
    """M_RB about the CO for a body whose CG sits at ``r_cg`` (Fossen 2021, eq. 3.44)."""
    s = skew(np.asarray(r_cg, dtype=float))
    out = np.zeros((6, 6))
    out[:3, :3] = mass * np.eye(3)
    out[:3, 3:] = -mass * s
    out[3:, :3] = mass * s
    out[3:, 3:] = np.diag(inertia_cg) - mass * s @ s
    return out


def coriolis_matrix(mass_matrix: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) of a symmetric 6x6 inertia, in the skew-symmetric (Kirchhoff) form.

    With momenta h1 = M11 v + M12 w and h2 = M21 v + M22 w, C nu = [w x h1, v x h1 + w x h2]
    (Fossen 2021, Thm. 3.2): the same for the rigid body and the added mass.
    """
    h = mass_matrix @ nu
    s1, s2 = skew(h[:3]), skew(h[3:])
    out = np.zeros((6, 6))
    out[:3, 3:] = -s1
    out[3:, :3] = -s1
    out[3:, 3:] = -s2
    return out


def euler_rates_matrix(phi: float, theta: float) -> np.ndarray:
    """T(phi, theta): body rates [p, q, r] -> Euler-angle rates (ZYX)."""
    sf, cf, ct, tt = math.sin(phi), math.cos(phi), math.cos(theta), math.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


class FossenVehicle:
    """The equations of motion of one parameter set.

    The state is x = [eta (6), nu (6), fin deflections (one per fin), shaft speed (rpm)];
    a command is [fin deflections (rad), shaft speed (rpm)], in the same order.
    """

    def __init__(self, params: FossenParams, current: Vec3 = (0.0, 0.0, 0.0)):
        self.params = params
        self.current = np.asarray(current, dtype=float)  # NED [m/s]; may be reassigned
        p = params
        self.m_rb = rigid_body_mass(p.mass, p.inertia_cg, p.r_cg)
        self.m_a = np.asarray(p.added_mass, dtype=float)
        self.m_inv = np.linalg.inv(self.m_rb + self.m_a)
        self.ca_keep = np.ones((6, 6))
        for i, j in p.dropped_added_coriolis:
            self.ca_keep[i, j] = self.ca_keep[j, i] = 0.0
        self.r_cg, self.r_cb = np.asarray(p.r_cg, float), np.asarray(p.r_cb, float)
        # Cross-flow strips: n + 1 nodes from tail to nose, each L / n wide (PVS's quadrature).
        n = p.crossflow_strips
        self.strip_x = -p.hull_length / 2 + np.arange(n + 1) * p.hull_length / n
        self.strip_width = p.hull_length / n
        aspect = p.hull_diameter**2 / p.hull_area if p.hull_area > 0 else 0.0  # 0: no lift
        self.hull_aspect = aspect
        # Lift slope of a low-aspect-ratio wing (Beard and McLain 2012, as in Fossen 2021).
        self.hull_cl_alpha = math.pi * aspect / (1 + math.sqrt(1 + (aspect / 2) ** 2))
        self.fin_axes = {
            f.name: tuple(
                np.asarray(v, dtype=float) for v in (f.span_axis, f.lift_axis, f.position)
            )
            for f in p.fins
        }
        self.n_actuators = len(p.fins) + 1
        self.limits = np.array([*(f.max_angle for f in p.fins), p.propeller.max_rpm])
        self.lags = np.array([*(f.time_constant for f in p.fins), p.propeller.time_constant])
        self.max_rates = np.array([*(f.max_rate for f in p.fins), p.propeller.max_rate])

    # -- generalized forces, each the force on the vehicle (the "tau" side) --

    def coriolis_added(self, nu: np.ndarray) -> np.ndarray:
        return coriolis_matrix(self.m_a, nu) * self.ca_keep

    def restoring(self, eta: np.ndarray) -> np.ndarray:
        """g(eta): weight at the CG, buoyancy at the CB, as they enter the left-hand side."""
        p = self.params
        down = rotation_ned_from_euler(eta[3], eta[4], eta[5]).T[:, 2]  # NED down in body axes
        f_w, f_b = p.weight * down, -p.buoyancy * down
        return -np.concatenate([f_w + f_b, cross(self.r_cg, f_w) + cross(self.r_cb, f_b)])

    def damping(self, nu: np.ndarray) -> np.ndarray:
        """-D(nu) nu: linear (fading with speed where PVS lets it) and quadratic."""
        p = self.params
        speed = float(np.linalg.norm(nu[:3]))
        lin = np.asarray(p.linear_damping) * np.exp(-np.asarray(p.linear_damping_fade) * speed)
        return -lin * nu - np.asarray(p.quadratic_damping) * np.abs(nu) * nu

    def hull_lift_drag(self, nu: np.ndarray) -> np.ndarray:
        """Lift and drag of the hull as a wing of span D and area S, in the x-z plane."""
        p = self.params
        if p.hull_area == 0:
            return np.zeros(6)
        alpha = math.atan2(nu[2], nu[0])
        q_dyn = 0.5 * p.rho * float(nu[:3] @ nu[:3]) * p.hull_area
        cl = self.hull_cl_alpha * alpha
        cd = p.hull_cd0 + cl**2 / (math.pi * p.hull_oswald * self.hull_aspect)
        drag, lift = q_dyn * cd, q_dyn * cl
        ca, sa = math.cos(alpha), math.sin(alpha)
        # Drag against the flow, lift normal to it: flow axes -> body axes by alpha.
        return np.array([-ca * drag + sa * lift, 0.0, -sa * drag - ca * lift, 0.0, 0.0, 0.0])

    def crossflow(self, nu: np.ndarray) -> np.ndarray:
        """Strip-theory cross-flow drag: each strip's local sway (heave) speed squared."""
        p = self.params
        x, dx, k = self.strip_x, self.strip_width, 0.5 * p.rho * p.hull_diameter
        v_local = nu[1] + x * nu[5]
        w_local = nu[2] - x * nu[4]
        fy = -k * p.crossflow_cd_sway * np.abs(v_local) * v_local * dx
        fz = -k * p.crossflow_cd_heave * np.abs(w_local) * w_local * dx
        return np.array([0.0, fy.sum(), fz.sum(), 0.0, -(x * fz).sum(), (x * fy).sum()])

    def fin_force(self, fin: Fin, deflection: float, nu: np.ndarray) -> np.ndarray:
        """Lift and drag of one fin at ``deflection`` (rad), as a force and moment on the CO."""
        rho = self.params.rho
        span, lift_axis, position = self.fin_axes[fin.name]
        vel = nu[:3]
        speed2 = float(vel @ vel) - float(vel @ span) ** 2
        q_dyn = 0.5 * rho * speed2 * fin.area
        cl = fin.lift_slope * max(-fin.stall_angle, min(fin.stall_angle, deflection))
        force = q_dyn * cl * lift_axis
        force[0] -= q_dyn * fin.drag_per_rad2 * deflection**2
        return np.concatenate([force, cross(position, force)])

    def propeller_force(self, rpm: float, nu: np.ndarray) -> np.ndarray:
        """Thrust along x (less the thrust deduction) and the shaft torque as a roll moment."""
        prop, rho = self.params.propeller, self.params.rho
        n = rpm / 60.0
        d = prop.diameter
        kt, kq = prop.kt_0, prop.kq_0
        thrust = rho * d**4 * kt * abs(n) * n
        torque = rho * d**5 * kq * abs(n) * n
        if n > 0.0:
            # n^2 K(J) with K linear in J = V_a / (n D): the J term is linear in n.
            advance = (1.0 - prop.wake_fraction) * float(np.linalg.norm(nu[:3]))
            thrust += rho * d**4 * (prop.kt_at_j_max - kt) / prop.j_max * advance / d * n
            torque += rho * d**5 * (prop.kq_at_j_max - kq) / prop.j_max * advance / d * n
        tau = np.zeros(6)
        tau[0] = (1.0 - prop.thrust_deduction) * thrust
        tau[3] = prop.roll_torque_factor * torque
        return tau

    # -- dynamics --

    def actuator_rates(self, actual: np.ndarray, command: np.ndarray) -> np.ndarray:
        """First-order lags, rate-limited, and stopped at the deflection (speed) limit."""
        rate = np.clip((command - actual) / self.lags, -self.max_rates, self.max_rates)
        held = ((actual >= self.limits) & (rate > 0)) | ((actual <= -self.limits) & (rate < 0))
        return np.where(held, 0.0, rate)

    def clamp_actuators(self, x: np.ndarray) -> np.ndarray:
        """The state with its actuators back inside their limits (after an integrator step)."""
        x[12:] = np.clip(x[12:], -self.limits, self.limits)
        return x

    def current_body(self, eta: np.ndarray) -> np.ndarray:
        """The current in body axes, R^T v_c [m/s] (FRD)."""
        return rotation_ned_from_euler(eta[3], eta[4], eta[5]).T @ self.current

    def forces(self, eta: np.ndarray, nu: np.ndarray, actual: np.ndarray) -> np.ndarray:
        """tau(nu_r) - C_RB(nu) nu - C_A(nu_r) nu_r - D(nu_r) nu_r - g(eta) + M_A dnu_c, the
        right-hand side of (M_RB + M_A) nu_dot (nu_r = nu without a current)."""
        acts = np.clip(actual, -self.limits, self.limits)
        nu_r = np.array(nu, dtype=float)
        current = np.any(self.current != 0.0)
        if current:
            v_c = self.current_body(eta)
            nu_r[:3] -= v_c
        tau = self.hull_lift_drag(nu_r) + self.crossflow(nu_r) + self.damping(nu_r)
        for fin, deflection in zip(self.params.fins, acts[:-1], strict=True):
            tau = tau + self.fin_force(fin, float(deflection), nu_r)
        tau = tau + self.propeller_force(float(acts[-1]), nu_r)
        c_nu = coriolis_matrix(self.m_rb, nu) @ nu + self.coriolis_added(nu_r) @ nu_r
        out = tau - c_nu - self.restoring(eta)
        if current:
            # M_A nu_r_dot = M_A (nu_dot - dnu_c), dnu_c = [-w x v_c, 0]: to the right side.
            out = out + self.m_a @ np.concatenate([-cross(nu[3:], v_c), np.zeros(3)])
        return out

    def derivative(self, x: np.ndarray, command: np.ndarray) -> np.ndarray:
        eta, nu, actual = x[:6], x[6:12], x[12:]
        R = rotation_ned_from_euler(eta[3], eta[4], eta[5])
        eta_dot = np.concatenate([R @ nu[:3], euler_rates_matrix(eta[3], eta[4]) @ nu[3:]])
        nu_dot = self.m_inv @ self.forces(eta, nu, actual)
        return np.concatenate([eta_dot, nu_dot, self.actuator_rates(actual, command)])

    def energy(self, x: np.ndarray) -> float:
        """Kinetic energy (rigid body and added mass) plus the potential of weight and buoyancy."""
        p, eta, nu = self.params, x[:6], x[6:12]
        R = rotation_ned_from_euler(eta[3], eta[4], eta[5])
        z_cg, z_cb = eta[2] + (R @ self.r_cg)[2], eta[2] + (R @ self.r_cb)[2]
        kinetic = 0.5 * nu @ (self.m_rb + self.m_a) @ nu
        return float(kinetic - p.weight * z_cg + p.buoyancy * z_cb)  # NED: down is +z
