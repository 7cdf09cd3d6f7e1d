"""The ``uuv.hydrodynamics`` plugin's forces as a Warp kernel, one thread per world.

A port of ``plugin/hydrodynamics.c`` (itself a port of ``kernels.py``) that keeps every
expression in the same order. ``read_layout`` reads the coefficients from an MjModel that
declares the plugin exactly as the plugin's ``setup()`` does (its ``<custom>`` numerics, the
hull's mass, inertia and armature, its config attributes), so the same MJCF gives the same
numbers. The kernels are generic in the float type: MJWarp runs them in float32 through its
passive callback, and the tests run the float64 overload against the C plugin to 1e-12.

Per world, as the plugin keeps them in ``plugin_state``: the current (NED, m/s) and an
external force (body FRD, N), here ``(nworld, 3)`` arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import warp as wp

from .plugin import PLUGIN_NAME

# Plugin config attributes, in the order the plugin declares them (kAttributes): the
# compiled model stores their values NUL-separated in that order.
ATTRIBUTES = ("restoring", "numeric_prefix", "surge_actuator", "current")

# Layout of the coefficient vector the kernels read.
A1, A2, A3 = wp.constant(0), wp.constant(1), wp.constant(2)  # aniso added mass
G1, G2, G3 = wp.constant(3), wp.constant(4), wp.constant(5)  # closed-form gains
M_ISO = wp.constant(6)
LIN = wp.constant(7)  # 6 linear damping coefficients
QUAD = wp.constant(13)  # 6 quadratic ones
BUOY, BG, NET_DOWN = wp.constant(19), wp.constant(20), wp.constant(21)
SURGE_ON, CTRL_LIMITED, CTRL_LO, CTRL_HI, GEAR = (wp.constant(i) for i in range(22, 27))
NCOEF = 27


@dataclass(frozen=True)
class HydroLayout:
    """What one plugin instance computes with: coefficients and where it reads and writes."""

    dof: int
    qadr: int  # qpos address of the hull's first joint
    vadr: int  # qvel / qfrc_passive address
    ctrladr: int  # ctrl address of the surge actuator (0 if surge added mass is off)
    coef: np.ndarray  # float64, NCOEF, in the layout above
    current: tuple[float, float, float]  # the configured current (the plugin's reset state)


def _config(model: mujoco.MjModel, instance: int) -> dict[str, str]:
    start = int(model.plugin_attradr[instance])
    end = int(model.plugin_attradr[instance + 1]) if instance + 1 < model.nplugin else None
    raw = bytes(model.plugin_attr[start:end]).split(b"\0")
    return {k: raw[i].decode() if i < len(raw) else "" for i, k in enumerate(ATTRIBUTES)}


def _numeric(model: mujoco.MjModel, prefix: str, name: str, size: int) -> np.ndarray:
    full = prefix + name
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, full)
    if i < 0:
        raise ValueError(f"{PLUGIN_NAME}: the model has no numeric {full!r}")
    if model.numeric_size[i] != size:
        raise ValueError(f"{PLUGIN_NAME}: numeric {full!r} has size {model.numeric_size[i]}")
    adr = int(model.numeric_adr[i])
    data = np.array(model.numeric_data[adr : adr + size], dtype=np.float64)
    if not np.all(np.isfinite(data)):
        raise ValueError(f"{PLUGIN_NAME}: numeric {full!r} is not finite")
    return data


def _dof(model: mujoco.MjModel, body: int) -> int:
    n, j0 = int(model.body_jntnum[body]), int(model.body_jntadr[body])
    if n == 1 and model.jnt_type[j0] == mujoco.mjtJoint.mjJNT_FREE:
        return 6
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    axes = ((1, 0, 0), (0, -1, 0), (0, 0, -1), (0, 0, -1), (0, -1, 0))
    types = (slide, slide, slide, hinge, hinge)
    ok = n == 5 and all(
        model.jnt_type[j0 + k] == types[k]
        and np.allclose(model.jnt_axis[j0 + k], axes[k], rtol=0, atol=1e-12)
        and np.allclose(model.jnt_pos[j0 + k], 0, rtol=0, atol=1e-12)
        and model.jnt_qposadr[j0 + k] == model.jnt_qposadr[j0] + k
        and model.jnt_dofadr[j0 + k] == model.jnt_dofadr[j0] + k
        for k in range(5)
    )
    if not ok:
        raise ValueError(f"{PLUGIN_NAME}: the hull's joints are neither free nor the 5-DOF set")
    if model.body_parentid[body] != 0 or np.any(np.abs(model.body_quat[body, 1:]) >= 1e-12):
        raise ValueError(f"{PLUGIN_NAME}: the 5-DOF hull must be a child of the world")
    return 5


def read_layout(model: mujoco.MjModel, instance: int | None = None) -> HydroLayout:
    """The plugin's ``setup()`` in Python: the same checks, the same float64 operations."""
    if instance is None:
        bodies = np.flatnonzero(model.body_plugin >= 0)
        if len(bodies) != 1:
            raise ValueError(f"the model needs exactly one body carrying {PLUGIN_NAME}")
        instance = int(model.body_plugin[bodies[0]])
    body = [int(b) for b in np.flatnonzero(model.body_plugin == instance)]
    if len(body) != 1:
        raise ValueError(f"{PLUGIN_NAME}: instance {instance} must be on exactly one body")
    b = body[0]
    dof = _dof(model, b)
    if np.any(np.abs(model.body_ipos[b]) >= 1e-12) or np.any(
        np.abs(model.body_iquat[b, 1:]) >= 1e-12
    ):
        raise ValueError(f"{PLUGIN_NAME}: the hull's centre of mass must be at its origin")
    j0 = int(model.body_jntadr[b])
    qadr, vadr = int(model.jnt_qposadr[j0]), int(model.jnt_dofadr[j0])
    cfg = _config(model, instance)
    restoring = cfg["restoring"] or "auto"
    if restoring not in ("auto", "literal", "stable"):
        raise ValueError(f"{PLUGIN_NAME}: restoring={restoring!r}")
    stable = dof == 6 if restoring == "auto" else restoring == "stable"
    current = tuple(float(c) for c in (cfg["current"] or "0 0 0").split())
    if len(current) != 3 or not all(math.isfinite(c) for c in current):
        raise ValueError(f"{PLUGIN_NAME}: current={cfg['current']!r}")
    # An MjSpec-attached hull ("<p>hydrodynamics") finds "<p>hydro_*" and "<p>surge_force".
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_PLUGIN, instance) or ""
    attach = name[: -len("hydrodynamics")] if name.endswith("hydrodynamics") else ""
    prefix = cfg["numeric_prefix"] or f"{attach}hydro_"
    total = _numeric(model, prefix, "mass_total", 6)
    lin = _numeric(model, prefix, "damping_linear", 6)
    quad = _numeric(model, prefix, "damping_quadratic", 6)
    rho, volume, zg, zb = (_numeric(model, prefix, k, 1)[0] for k in
                           ("density", "volume", "z_gravity", "z_buoyancy"))  # fmt: skip
    if rho < 0 or volume < 0:
        raise ValueError(f"{PLUGIN_NAME}: {prefix}density and {prefix}volume must be >= 0")
    stable_bg = _numeric(model, prefix, "stable_bg", 1)[0] if stable else zb
    mass = float(model.body_mass[b])
    arm = model.dof_armature[vadr : vadr + 3]
    iso = float(arm[0])
    if arm[1] != iso or arm[2] != iso or iso < 0:
        raise ValueError(f"{PLUGIN_NAME}: the translational armature must be one value >= 0")
    aniso = [(float(total[k]) - mass) - iso for k in range(3)]
    if min(aniso) < 0:
        raise ValueError(f"{PLUGIN_NAME}: {prefix}mass_total is below mass + armature")
    inertia = model.body_inertia[b]
    if any(abs(total[3 + k] - inertia[k]) > 1e-9 * max(1.0, abs(total[3 + k])) for k in range(3)):
        raise ValueError(f"{PLUGIN_NAME}: the hull's inertia must include the added inertia")
    if lin.min() < 0 or quad.min() < 0:
        raise ValueError(f"{PLUGIN_NAME}: damping coefficients must be >= 0")
    m_iso = mass + iso
    gain = [a / (m_iso + a) for a in aniso]
    g = model.opt.gravity
    gravity = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    z_gravity = zb + stable_bg if stable else zg
    # As hydrodynamics.c: B = rho |g| V, W = m |g| written B m / (rho V).
    B = rho * gravity * volume
    W = B * (mass / (rho * volume)) if rho * volume > 0 else mass * gravity
    surge = mujoco.mj_name2id(
        model, mujoco.mjtObj.mjOBJ_ACTUATOR, cfg["surge_actuator"] or f"{attach}surge_force"
    )
    ctrl = limited = lo = hi = gear = 0.0
    if gain[0] != 0:
        if surge < 0 or model.actuator_ctrlnum[surge] != 1:
            raise ValueError(f"{PLUGIN_NAME}: surge added mass needs its one-control actuator")
        ctrl = int(model.actuator_ctrladr[surge])
        limited = float(bool(model.actuator_ctrllimited[ctrl]))
        lo, hi = (float(x) for x in model.actuator_ctrlrange[ctrl])
        gear = float(model.actuator_gear[int(model.actuator_outadr[surge]), 0])
    coef = np.array(
        [*aniso, *gain, m_iso, *lin, *quad, B, z_gravity * W - zb * B, mass * gravity - B,
         float(gain[0] != 0), limited, lo, hi, gear],
        dtype=np.float64,
    )  # fmt: skip
    assert coef.size == NCOEF
    return HydroLayout(dof, qadr, vadr, int(ctrl), coef, current)  # type: ignore[arg-type]


@wp.func
def _coriolis_damping(c: wp.array(dtype=Any), u: Any, v: Any, w: Any, p: Any, q: Any, r: Any):
    # -C_A(nu_r) nu_r with A' = diag(a1, a2, a3, 0, 0, 0), then linear and quadratic damping.
    au, av, aw = c[A1] * u, c[A2] * v, c[A3] * w
    t0 = av * r - aw * q - (c[LIN + 0] + c[QUAD + 0] * wp.abs(u)) * u
    t1 = aw * p - au * r - (c[LIN + 1] + c[QUAD + 1] * wp.abs(v)) * v
    t2 = au * q - av * p - (c[LIN + 2] + c[QUAD + 2] * wp.abs(w)) * w
    t3 = av * w - aw * v - (c[LIN + 3] + c[QUAD + 3] * wp.abs(p)) * p
    t4 = aw * u - au * w - (c[LIN + 4] + c[QUAD + 4] * wp.abs(q)) * q
    t5 = au * v - av * u - (c[LIN + 5] + c[QUAD + 5] * wp.abs(r)) * r
    return t0, t1, t2, t3, t4, t5


@wp.func
def _surge_force(c: wp.array(dtype=Any), x: Any):
    # The control clamped as MuJoCo clamps it (Python's min(max(u, lo), hi)), times the gear.
    u = x
    if c[CTRL_LIMITED] != type(x)(0.0):
        if c[CTRL_LO] > u:
            u = c[CTRL_LO]
        if c[CTRL_HI] < u:
            u = c[CTRL_HI]
    return u * c[GEAR]


@wp.kernel
def hydro_5dof(
    c: wp.array(dtype=Any),
    qadr: int,
    vadr: int,
    cadr: int,
    qpos: wp.array2d(dtype=Any),
    qvel: wp.array2d(dtype=Any),
    ctrl: wp.array2d(dtype=Any),
    current: wp.array2d(dtype=Any),
    external: wp.array2d(dtype=Any),
    qfrc: wp.array2d(dtype=Any),
):
    """compute5: qpos = [x, y, z, psi, theta] NED, qvel their rates."""
    i = wp.tid()
    g1, g2, g3, mi = c[G1], c[G2], c[G3], c[M_ISO]
    B, bg, net_down = c[BUOY], c[BG], c[NET_DOWN]
    psi, th = qpos[i, qadr + 3], qpos[i, qadr + 4]
    psid, thd = qvel[i, vadr + 3], qvel[i, vadr + 4]
    ct, st, cp, sp = wp.cos(th), wp.sin(th), wp.cos(psi), wp.sin(psi)
    xr = qvel[i, vadr + 0] - current[i, 0]
    yr = qvel[i, vadr + 1] - current[i, 1]
    zr = qvel[i, vadr + 2] - current[i, 2]
    u = cp * ct * xr + sp * ct * yr - st * zr
    v = cp * yr - sp * xr
    w = cp * st * xr + sp * st * yr + ct * zr
    p, q, r = -st * psid, thd, ct * psid
    t0, t1, t2, t3, t4, t5 = _coriolis_damping(c, u, v, w, p, q, r)
    fx, fy, fz = t0 + external[i, 0], t1 + external[i, 1], t2 + external[i, 2]
    mx, my, mz = t3, t4 - bg * st, t5
    fy = fy - g2 * (fy - mi * (r * u - p * w))
    fz = fz - g3 * (fz + net_down * ct - mi * (p * v - q * u))
    if c[SURGE_ON] != type(fx)(0.0):
        tau1 = _surge_force(c, ctrl[i, cadr])
        fx = fx - g1 * (fx + tau1 - net_down * st - mi * (q * w - r * v))
    qfrc[i, vadr + 0] = qfrc[i, vadr + 0] + (cp * ct * fx - sp * fy + cp * st * fz)
    qfrc[i, vadr + 1] = qfrc[i, vadr + 1] + (sp * ct * fx + cp * fy + sp * st * fz)
    qfrc[i, vadr + 2] = qfrc[i, vadr + 2] + (ct * fz - st * fx - B)
    qfrc[i, vadr + 3] = qfrc[i, vadr + 3] + (ct * mz - st * mx)
    qfrc[i, vadr + 4] = qfrc[i, vadr + 4] + my


@wp.kernel
def hydro_6dof(
    c: wp.array(dtype=Any),
    qadr: int,
    vadr: int,
    cadr: int,
    qpos: wp.array2d(dtype=Any),
    qvel: wp.array2d(dtype=Any),
    ctrl: wp.array2d(dtype=Any),
    current: wp.array2d(dtype=Any),
    external: wp.array2d(dtype=Any),
    qfrc: wp.array2d(dtype=Any),
):
    """compute6: free joint, MuJoCo frames (world z up, body FLU)."""
    i = wp.tid()
    g1, g2, g3, mi = c[G1], c[G2], c[G3], c[M_ISO]
    B, bg, net_up = c[BUOY], c[BG], -c[NET_DOWN]
    qw, qx = qpos[i, qadr + 3], qpos[i, qadr + 4]
    qy, qz = qpos[i, qadr + 5], qpos[i, qadr + 6]
    p, q, r = qvel[i, vadr + 3], qvel[i, vadr + 4], qvel[i, vadr + 5]
    one, two = type(qw)(1.0), type(qw)(2.0)
    r00 = one - two * (qy * qy + qz * qz)
    r01 = two * (qx * qy - qw * qz)
    r02 = two * (qx * qz + qw * qy)
    r10 = two * (qx * qy + qw * qz)
    r11 = one - two * (qx * qx + qz * qz)
    r12 = two * (qy * qz - qw * qx)
    r20 = two * (qx * qz - qw * qy)
    r21 = two * (qy * qz + qw * qx)
    r22 = one - two * (qx * qx + qy * qy)
    # The current in MuJoCo's world frame is (n, -e, -d).
    vx = qvel[i, vadr + 0] - current[i, 0]
    vy = qvel[i, vadr + 1] - -current[i, 1]
    vz = qvel[i, vadr + 2] - -current[i, 2]
    u = r00 * vx + r10 * vy + r20 * vz
    v = r01 * vx + r11 * vy + r21 * vz
    w = r02 * vx + r12 * vy + r22 * vz
    t0, t1, t2, t3, t4, t5 = _coriolis_damping(c, u, v, w, p, q, r)
    # Body FLU: the FRD external force flips in y and z; the restoring moment from R's last row.
    fx, fy, fz = t0 + external[i, 0], t1 - external[i, 1], t2 - external[i, 2]
    mx, my, mz = t3 - bg * r21, t4 + bg * r20, t5
    fy = fy - g2 * (fy + net_up * r21 - mi * (r * u - p * w))
    fz = fz - g3 * (fz + net_up * r22 - mi * (p * v - q * u))
    if c[SURGE_ON] != type(fx)(0.0):
        tau1 = _surge_force(c, ctrl[i, cadr])
        fx = fx - g1 * (fx + tau1 + net_up * r20 - mi * (q * w - r * v))
    qfrc[i, vadr + 0] = qfrc[i, vadr + 0] + (r00 * fx + r01 * fy + r02 * fz)
    qfrc[i, vadr + 1] = qfrc[i, vadr + 1] + (r10 * fx + r11 * fy + r12 * fz)
    qfrc[i, vadr + 2] = qfrc[i, vadr + 2] + (r20 * fx + r21 * fy + r22 * fz + B)
    qfrc[i, vadr + 3] = qfrc[i, vadr + 3] + mx
    qfrc[i, vadr + 4] = qfrc[i, vadr + 4] + my
    qfrc[i, vadr + 5] = qfrc[i, vadr + 5] + mz


def launch(
    layout: HydroLayout,
    coef: wp.array,
    qpos: wp.array,
    qvel: wp.array,
    ctrl: wp.array,
    current: wp.array,
    external: wp.array,
    qfrc: wp.array,
) -> None:
    """Add the hydrodynamic forces of every world (rows of the 2-D arrays) to ``qfrc``."""
    kernel = hydro_5dof if layout.dof == 5 else hydro_6dof
    wp.launch(
        kernel,
        dim=qpos.shape[0],
        inputs=[coef, layout.qadr, layout.vadr, layout.ctrladr, qpos, qvel, ctrl, current,
                external],
        outputs=[qfrc],
        device=qpos.device,
    )  # fmt: skip
