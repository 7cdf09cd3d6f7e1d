"""The one place where the paper's frames meet MuJoCo's.

Paper (Fossen): earth frame NED (x north, y east, z down), body frame FRD (x forward,
y starboard, z down), Euler angles ZYX (psi, theta, phi), theta > 0 nose up.
MuJoCo and viser: world x north, y west, z up; body x forward, y port, z up.
Both maps are the rotation T = diag(1, -1, -1) (a half turn about north), so a vector
converts by negating its y and z components, and a rotation R by T R T.

In the 5-DOF set-up the slide joints are declared along +north, +east and +down and the
hinges along down (yaw) and starboard (pitch), so qpos = [x, y, z, psi, theta] and
qvel = [xdot, ydot, zdot, psidot, thetadot] are already in the paper's frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

# Joint axes of the 5-DOF set-up, in MuJoCo coordinates (world for slides, body for pitch).
SLIDE_AXES_MJ = {"north": (1.0, 0.0, 0.0), "east": (0.0, -1.0, 0.0), "down": (0.0, 0.0, -1.0)}
YAW_AXIS_MJ = (0.0, 0.0, -1.0)
PITCH_AXIS_MJ = (0.0, -1.0, 0.0)

_T = np.diag([1.0, -1.0, -1.0])


def wrap_angle(angle: float) -> float:
    """Smallest signed angle equivalent to ``angle``, in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def ned_to_mj(vec: np.ndarray) -> np.ndarray:
    """NED (or FRD) vector(s), shape (..., 3), to MuJoCo world (or FLU body) coordinates."""
    out = np.array(vec, dtype=float, copy=True)
    out[..., 1:3] *= -1.0
    return out


mj_to_ned = ned_to_mj  # T is its own inverse.


def rotation_ned_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """R_nb (body FRD -> NED), Fossen's ZYX convention."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + sp * st * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def euler_from_rotation_ned(R: np.ndarray) -> tuple[float, float, float]:
    """(phi, theta, psi) of R_nb; theta is clipped away from the +-pi/2 singularity."""
    st = max(-1.0, min(1.0, -float(R[2, 0])))
    return math.atan2(R[2, 1], R[2, 2]), math.asin(st), math.atan2(R[1, 0], R[0, 0])


def quat_mj_from_rotation_ned(R_nb: np.ndarray) -> np.ndarray:
    """MuJoCo world quaternion (w, x, y, z) of a body whose NED attitude is R_nb."""
    return quat_from_matrix(_T @ R_nb @ _T)


def rotation_ned_from_quat_mj(quat: np.ndarray) -> np.ndarray:
    """R_nb from a MuJoCo world quaternion of the hull body."""
    return _T @ matrix_from_quat(quat) @ _T


def quat_mj_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    return quat_mj_from_rotation_ned(rotation_ned_from_euler(phi, theta, psi))


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(c) for c in q)
    n = w * w + x * x + y * y + z * z
    s = 2.0 / n
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
            [s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)],
            [s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)],
        ]
    )


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    out /= np.linalg.norm(out)
    return -out if out[0] < 0 else out


def body_velocity_5dof(qvel: tuple[float, ...], theta: float, psi: float) -> tuple[float, ...]:
    """Body velocities (u, v, w, p, q, r) of the 5-DOF set-up from its qvel.

    The roll hinge is absent, so p = -psidot sin(theta) is not zero when the hull is pitched
    and turning: the paper's reduced model drops it.
    """
    xd, yd, zd, psid, thd = qvel
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    u = cp * ct * xd + sp * ct * yd - st * zd
    v = -sp * xd + cp * yd
    w = cp * st * xd + sp * st * yd + ct * zd
    return u, v, w, -st * psid, thd, ct * psid


def state_6dof_from_free_joint(qpos: Sequence[float], qvel: Sequence[float]) -> tuple[float, ...]:
    """(x, y, z, phi, theta, psi, u, v, w, p, q, r), NED/ZYX/FRD, of a free joint's qpos (7)
    and qvel (6), in plain floats (one call per control step): with T = diag(1, -1, -1),
    R_nb = T R_mj T, nu1 = T R_mj^T v_mj and omega_b = T omega_mj. ``rotation_ned_from_quat_mj``
    and ``euler_from_rotation_ned`` are the numpy reference."""
    px, py, pz, w, x, y, z = qpos
    vx, vy, vz, ox, oy, oz = qvel
    s = 2.0 / (w * w + x * x + y * y + z * z)
    r00, r01, r02 = 1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)
    r10, r11, r12 = s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)
    r20, r21, r22 = s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)
    st = max(-1.0, min(1.0, r20))  # -R_nb[2, 0] = R_mj[2, 0]
    phi, theta, psi = math.atan2(r21, r22), math.asin(st), math.atan2(-r10, r00)
    u = r00 * vx + r10 * vy + r20 * vz
    v = -(r01 * vx + r11 * vy + r21 * vz)
    w_ = -(r02 * vx + r12 * vy + r22 * vz)
    return px, -py, -pz, phi, theta, psi, u, v, w_, ox, -oy, -oz


def surge_from_free_joint(quat: Sequence[float], vel: Sequence[float]) -> float:
    """u: the body x axis (FLU x = FRD x) against the world-axes velocity of a free joint."""
    w, x, y, z = quat
    return (
        (1.0 - 2.0 * (y * y + z * z)) * vel[0]
        + 2.0 * (x * y + w * z) * vel[1]
        + 2.0 * (x * z - w * y) * vel[2]
    )


def ned_positions_to_viewer(points: np.ndarray) -> np.ndarray:
    """NED points (..., 3) to viser/MuJoCo z-up world coordinates."""
    return ned_to_mj(points)


def ned_to_figure(points: np.ndarray) -> np.ndarray:
    """NED points (..., 3) to the paper's Figure 9 axes: x north, y east, height = -depth.

    (A left-handed plot frame, kept because the paper draws it so; plots only.)
    """
    out = np.array(points, dtype=float, copy=True)
    out[..., 2] *= -1.0
    return out


# ---- ENU/FLU: ROS (REP 103/105) and Foxglove ------------------------------------------------
# World ENU (x east, y north, z up) from NED swaps x and y and negates z: the matrix A below, a
# half turn about the north-east diagonal. Body FLU from FRD negates y and z: B = T. Both are
# their own inverses, so an attitude R_nb becomes A R_nb B (FLU body -> ENU world).
_A_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_Q_A_ENU = np.array([0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0])  # (w, x, y, z) of A
_Q_B_FLU = np.array([0.0, 1.0, 0.0, 0.0])  # (w, x, y, z) of T, a half turn about x


def ned_to_enu(vec: np.ndarray) -> np.ndarray:
    """NED vector(s), shape (..., 3), to ENU: (east, north, up)."""
    v = np.asarray(vec, dtype=float)
    out = v[..., [1, 0, 2]].copy()
    out[..., 2] *= -1.0
    return out


enu_to_ned = ned_to_enu  # A is its own inverse.


def frd_to_flu(vec: np.ndarray) -> np.ndarray:
    """Body FRD vector(s), shape (..., 3), to FLU (forward, left, up): ROS's base_link."""
    return ned_to_mj(vec)


def rotation_enu_flu_from_ned(R_nb: np.ndarray) -> np.ndarray:
    """R (body FLU -> world ENU) of a body whose NED attitude is R_nb (FRD -> NED)."""
    return _A_ENU @ np.asarray(R_nb, dtype=float) @ _T


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of (..., 4) quaternions (w, x, y, z), broadcast."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
         aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
        axis=-1,
    )  # fmt: skip


def quat_enu_flu_from_euler(phi: ArrayLike, theta: ArrayLike, psi: ArrayLike) -> np.ndarray:
    """(w, x, y, z), w >= 0, of the FLU body in the ENU world from Fossen's NED Euler angles;
    vectorised (arrays of angles give shape (N, 4)). NED heading 90 deg (east) is ENU yaw 0."""
    hf, ht, hp = (np.asarray(a, dtype=float) / 2.0 for a in (phi, theta, psi))
    cf, sf, ct, st, cp, sp = np.cos(hf), np.sin(hf), np.cos(ht), np.sin(ht), np.cos(hp), np.sin(hp)
    q_nb = np.stack(  # q_z(psi) q_y(theta) q_x(phi): Fossen's ZYX
        [cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp,
         cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp],
        axis=-1,
    )  # fmt: skip
    q = _quat_mul(_quat_mul(_Q_A_ENU, q_nb), _Q_B_FLU)
    return np.where(q[..., :1] < 0, -q, q)
