"""Per-physics-stage hydrodynamic force kernels, written in plain floats for speed.

A kernel reads qpos/qvel and *adds* generalized forces to qfrc_passive, through
memoryviews captured at construction. MuJoCo calls it from ``mjcb_passive`` at every
integrator stage, so RK4 sees the forces as smooth functions of the state.

Added mass (see models/uuv/README.md, "Added mass"):
- The isotropic part of the translational added mass, iso = min(X_udot, Y_vdot, Z_wdot),
  is dof armature on the translational dofs; its Coriolis terms then come from the
  rotating body frame, exactly.
- The rotational added inertia A22 is added to the compiled hull's inertia: its kinetic
  energy has the rigid-body form, so MuJoCo's own equations then carry its inertia about
  any hinge axis and its gyroscopic terms (A22 w) x w exactly.
- The rest, A' = diag(X_udot, Y_vdot, Z_wdot) - iso, is applied as -A' dnu_r/dt with the
  acceleration in closed form from the current state and the forces known at this stage,
  because the translational block of MuJoCo's inertia is (m + iso) I (centre of mass at
  the joint origin). No previous-step acceleration is used, so nothing lags or goes unstable.

The kernels equal ``hydrodynamics.hydrodynamic_force`` term by term (tests check it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

from .hydrodynamics import HydroParams


class _Coefficients:
    """Constants that both kernels use, unpacked once."""

    def __init__(self, params: HydroParams, gravity: float, armature: float | None = None):
        params = replace(params, gravity=gravity)  # W and B follow the model's own gravity
        added = params.added_mass
        # The translational armature MuJoCo carries; model.py sets it to min(added[:3]).
        self.iso = min(added[:3]) if armature is None else armature
        self.aniso = tuple(a - self.iso for a in added[:3])
        mi = params.mass + self.iso
        self.m_iso = mi
        # Closed-form gain A'_k / (m + iso + A'_k) along each translational axis.
        self.gain = tuple(a / (mi + a) for a in self.aniso)
        self.lin = params.damping_linear
        self.quad = params.damping_quadratic
        self.buoyancy = params.buoyancy
        self.bg = params.restoring_moment_arm
        # MuJoCo applies the rigid body's weight itself; buoyancy and the moment are ours.
        self.net_down = params.mass * gravity - params.buoyancy


def make_kernel_5dof(
    params: HydroParams,
    gravity: float,
    qpos: memoryview,
    qvel: memoryview,
    qfrc: memoryview,
    ctrl_surge: Callable[[], float],
    current_ned: Sequence[float],
    external_body: list[float],
    armature: float | None = None,
) -> Callable[[], None]:
    """Kernel for qpos = [x, y, z, psi, theta] (NED slides, yaw about down, pitch about
    starboard). ``external_body`` is a mutable FRD force [X, Y, Z] that is applied and
    included in the added-mass closed form (used to test sway/heave added mass)."""
    c = _Coefficients(params, gravity, armature)
    a1, a2, a3 = c.aniso
    g1, g2, g3 = c.gain
    mi = c.m_iso
    Xu, Yv, Zw, Kp, Mq, Nr = c.lin
    Xuu, Yvv, Zww, Kpp, Mqq, Nrr = c.quad
    B, bg, net_down = c.buoyancy, c.bg, c.net_down
    cur = current_ned  # read at every call: the mission may change it between steps
    ext = external_body
    cos, sin = math.cos, math.sin
    surge_aniso = g1 != 0.0

    def kernel() -> None:
        psi, th = qpos[3], qpos[4]
        xd, yd, zd, psid, thd = qvel
        cn, ce, cd = cur
        ct, st, cp, sp = cos(th), sin(th), cos(psi), sin(psi)
        xr, yr, zr = xd - cn, yd - ce, zd - cd
        u = cp * ct * xr + sp * ct * yr - st * zr
        v = cp * yr - sp * xr
        w = cp * st * xr + sp * st * yr + ct * zr
        p = -st * psid
        q = thd
        r = ct * psid
        au, av, aw = a1 * u, a2 * v, a3 * w
        # -C_A(nu_r) nu_r with A', then damping.
        fx = av * r - aw * q - (Xu + Xuu * abs(u)) * u + ext[0]
        fy = aw * p - au * r - (Yv + Yvv * abs(v)) * v + ext[1]
        fz = au * q - av * p - (Zw + Zww * abs(w)) * w + ext[2]
        mx = av * w - aw * v - (Kp + Kpp * abs(p)) * p
        my = aw * u - au * w - (Mq + Mqq * abs(q)) * q - bg * st
        mz = au * v - av * u - (Nr + Nrr * abs(r)) * r
        # Added mass A' dnu_r/dt in closed form (net weight along NED down is (-st, 0, ct)).
        fy -= g2 * (fy - mi * (r * u - p * w))
        fz -= g3 * (fz + net_down * ct - mi * (p * v - q * u))
        if surge_aniso:
            fx -= g1 * (fx + ctrl_surge() - net_down * st - mi * (q * w - r * v))
        qfrc[0] += cp * ct * fx - sp * fy + cp * st * fz
        qfrc[1] += sp * ct * fx + cp * fy + sp * st * fz
        qfrc[2] += ct * fz - st * fx - B
        qfrc[3] += ct * mz - st * mx
        qfrc[4] += my

    return kernel


def make_kernel_6dof(
    params: HydroParams,
    gravity: float,
    qpos: memoryview,
    qvel: memoryview,
    qfrc: memoryview,
    ctrl_surge: Callable[[], float],
    current_ned: Sequence[float],
    external_body: list[float],
    armature: float | None = None,
) -> Callable[[], None]:
    """Kernel for a free joint: qpos = [pos (MuJoCo world), quat], qvel = [world linear
    velocity, body angular velocity]. It works in MuJoCo's frames (world z up, body FLU):
    T = diag(1, -1, -1) is a proper rotation and every coefficient matrix is diagonal, so
    the Fossen terms keep their form there."""
    c = _Coefficients(params, gravity, armature)
    a1, a2, a3 = c.aniso
    g1, g2, g3 = c.gain
    mi = c.m_iso
    Xu, Yv, Zw, Kp, Mq, Nr = c.lin
    Xuu, Yvv, Zww, Kpp, Mqq, Nrr = c.quad
    B, bg, net_up = c.buoyancy, c.bg, -c.net_down
    cur = current_ned  # NED, read at every call
    ext = external_body
    surge_aniso = g1 != 0.0

    def kernel() -> None:
        _, _, _, qw, qx, qy, qz = qpos
        vx, vy, vz, p, q, r = qvel
        # R (body FLU -> world) from the unit quaternion.
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r02 = 2.0 * (qx * qz + qw * qy)
        r10 = 2.0 * (qx * qy + qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r12 = 2.0 * (qy * qz - qw * qx)
        r20 = 2.0 * (qx * qz - qw * qy)
        r21 = 2.0 * (qy * qz + qw * qx)
        r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
        # The current in MuJoCo's world frame is (n, -e, -d).
        vx, vy, vz = vx - cur[0], vy - -cur[1], vz - -cur[2]
        u = r00 * vx + r10 * vy + r20 * vz
        v = r01 * vx + r11 * vy + r21 * vz
        w = r02 * vx + r12 * vy + r22 * vz
        au, av, aw = a1 * u, a2 * v, a3 * w
        fx = av * r - aw * q - (Xu + Xuu * abs(u)) * u + ext[0]
        fy = aw * p - au * r - (Yv + Yvv * abs(v)) * v - ext[1]
        fz = au * q - av * p - (Zw + Zww * abs(w)) * w - ext[2]
        # Restoring moment (zG W - zB B) (e_z x up_body), with CG below CB along body -z.
        mx = av * w - aw * v - (Kp + Kpp * abs(p)) * p - bg * r21
        my = aw * u - au * w - (Mq + Mqq * abs(q)) * q + bg * r20
        mz = au * v - av * u - (Nr + Nrr * abs(r)) * r
        # Added mass in closed form; net buoyancy minus weight acts along world up.
        fy -= g2 * (fy + net_up * r21 - mi * (r * u - p * w))
        fz -= g3 * (fz + net_up * r22 - mi * (p * v - q * u))
        if surge_aniso:
            fx -= g1 * (fx + ctrl_surge() + net_up * r20 - mi * (q * w - r * v))
        qfrc[0] += r00 * fx + r01 * fy + r02 * fz
        qfrc[1] += r10 * fx + r11 * fy + r12 * fz
        qfrc[2] += r20 * fx + r21 * fy + r22 * fz + B
        qfrc[3] += mx
        qfrc[4] += my
        qfrc[5] += mz

    return kernel


def make_kernel_5dof_paper_exact(
    params: HydroParams,
    gravity: float,
    qpos: memoryview,
    qvel: memoryview,
    qfrc: memoryview,
    ctrl: Callable[[], tuple[float, float, float]],
    current_ned: Sequence[float],
    external_body: list[float],
) -> Callable[[], None]:
    """The 'paper-exact' option: generalized forces that make MuJoCo's roll-locked rigid
    body follow Eq. 7 + Eq. 13 exactly.

    The paper's reduced model drops what a roll-locked rigid body keeps: the roll rate
    p = -r tan(theta) in the Coriolis terms, the gimbal terms of the yaw/pitch hinges and
    the cos^2(theta) share of the yaw inertia. Here the kernel computes the paper's
    accelerations, maps them to qacc*, and supplies Q = M qacc* + c(q, qdot) - Q_actuators,
    with M and c of the 5-DOF hinge chain in closed form. Contacts are not part of Eq. 13.
    """
    if any(float(c) != 0.0 for c in current_ned):
        raise ValueError("the paper-exact option has no water current (Eq. 13 has none)")
    params = replace(params, gravity=gravity)
    m11, m22, m33, _, m55, m66 = params.mass_total
    Xu, Yv, Zw, _, Mq, Nr = params.damping_linear
    Xuu, Yvv, Zww, _, Mqq, Nrr = params.damping_quadratic
    bg = params.restoring_moment_arm
    iso = min(params.added_mass[:3])
    m_slide = params.mass + iso
    # The compiled hull carries rigid plus rotational added inertia (see module docstring).
    Ixx, Iyy, Izz = (i + a for i, a in zip(params.inertia, params.added_mass[3:], strict=True))
    weight_mj = params.mass * gravity
    ext = external_body
    cos, sin = math.cos, math.sin

    def kernel() -> None:
        psi, th = qpos[3], qpos[4]
        xd, yd, zd, psid, thd = qvel
        tau1, tau5, tau6 = ctrl()
        ct, st, cp, sp = cos(th), sin(th), cos(psi), sin(psi)
        u = cp * ct * xd + sp * ct * yd - st * zd
        v = cp * yd - sp * xd
        w = cp * st * xd + sp * st * yd + ct * zd
        q, r, p = thd, ct * psid, -st * psid
        # Eq. 13.
        ud = (m22 * v * r - m33 * w * q - (Xu + Xuu * abs(u)) * u + tau1 + ext[0]) / m11
        vd = (-m11 * u * r - (Yv + Yvv * abs(v)) * v + ext[1]) / m22
        wd = (m11 * u * q - (Zw + Zww * abs(w)) * w + ext[2]) / m33
        qd = ((m33 - m11) * u * w - (Mq + Mqq * abs(q)) * q - bg * st + tau5) / m55
        rd = ((m11 - m22) * u * v - (Nr + Nrr * abs(r)) * r + tau6) / m66
        # Eq. 7 differentiated: NED acceleration R (nudot + omega x nu), omega the true rate.
        bx = ud + q * w - r * v
        by = vd + r * u - p * w
        bz = wd + p * v - q * u
        ax = cp * ct * bx - sp * by + cp * st * bz
        ay = sp * ct * bx + cp * by + sp * st * bz
        az = ct * bz - st * bx
        psidd = (rd + st * thd * psid) / ct
        # Q = M qacc* + c - Q_act; MuJoCo's gravity is part of c on the down slide.
        d_inertia = (Ixx - Izz) * st * ct
        qfrc[0] += m_slide * ax - tau1 * cp * ct
        qfrc[1] += m_slide * ay - tau1 * sp * ct
        qfrc[2] += m_slide * az - weight_mj + tau1 * st
        qfrc[3] += (
            (Ixx * st * st + Izz * ct * ct) * psidd + 2.0 * d_inertia * thd * psid - tau6 * ct
        )
        qfrc[4] += Iyy * qd - d_inertia * psid * psid - tau5

    return kernel
