"""The IMU's increments over one interval from two true states, as one function on floats.

``increment_python`` is the reference; ``increment`` is the compiled kernel
(``uuv_mujoco.sensors._imu``, built by ``pip install`` from ``_imu.c``) with the same
arithmetic in the same order, so the two agree to the bit; ``KERNEL`` says which one
``increment`` is ("c", or "python" when the extension is not built).

    increment(state, prev | None, lever | None, errors | None, g dt, dt) -> (prev', out)

``state`` is a ``VehicleState`` (t, x, y, z, phi, theta, psi, u, v, w, p, q, r); ``prev`` the
10 floats this function returned for the previous sample (None at the first, when ``out`` is
None too); ``errors`` the sample's 6 errors (delta_theta, delta_v). ``out`` is
(delta_theta, delta_v, delta_r, rate), each 3 floats; the convention is in :mod:`.imu`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

Vec3 = tuple[float, float, float]


def quat_from_euler(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of R_nb = Rz(psi) Ry(theta) Rx(phi), in plain floats."""
    cf, sf = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cp, sp = math.cos(0.5 * psi), math.sin(0.5 * psi)
    ctcp, stsp, ctsp, stcp = ct * cp, st * sp, ct * sp, st * cp
    return (
        cf * ctcp + sf * stsp,
        sf * ctcp - cf * stsp,
        cf * stcp + sf * ctsp,
        cf * ctsp - sf * stcp,
    )


def increment_python(
    s: Sequence[float],
    prev: Sequence[float] | None,
    lever: Sequence[float] | None,
    errors: Sequence[float] | None,
    g_dt: float,
    dt: float,
) -> tuple[tuple[float, ...], tuple[Vec3, Vec3, Vec3, Vec3] | None]:
    _, px, py, pz, phi, theta, psi, u, v, ww, p, q, r = map(float, s)
    w, x, y, z = quat_from_euler(phi, theta, psi)
    if lever is not None:
        lx, ly, lz = lever
        u, v, ww = u + q * lz - r * ly, v + r * lx - p * lz, ww + p * ly - q * lx
    now = (w, x, y, z, u, v, ww, px, py, pz)
    if prev is None:
        return now, None
    assert errors is not None
    w0, x0, y0, z0, u0, v0, ww0, px0, py0, pz0 = prev
    # dq = q0^* q1: R0^T R1 = Rot(dq).
    dw = w0 * w + x0 * x + y0 * y + z0 * z
    dx = w0 * x - w * x0 - (y0 * z - z0 * y)
    dy = w0 * y - w * y0 - (z0 * x - x0 * z)
    dz = w0 * z - w * z0 - (x0 * y - y0 * x)
    if dw < 0.0:
        dw, dx, dy, dz = -dw, -dx, -dy, -dz
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    k = 2.0 * math.atan2(n, dw) / n if n > 0.0 else 2.0
    # Rot(dq) nu1 = nu1 + dw t + d x t, t = 2 d x nu1.
    tx, ty, tz = 2.0 * (dy * ww - dz * v), 2.0 * (dz * u - dx * ww), 2.0 * (dx * v - dy * u)
    e0, e1, e2, e3, e4, e5 = errors
    g2 = 2.0 * g_dt  # R0^T g_n dt = g dt (third row of R0)
    gx, gy, gz = (
        g2 * (x0 * z0 - w0 * y0),
        g2 * (y0 * z0 + w0 * x0),
        g2 * (0.5 - x0 * x0 - y0 * y0),
    )
    # R0^T d for the NED displacement d of the body origin (rotation by q0^*), plus the
    # lever arm's own turn (Rot(dq) l - l) for the site.
    ddx, ddy, ddz = px - px0, py - py0, pz - pz0
    sx, sy, sz = (
        2.0 * (z0 * ddy - y0 * ddz),
        2.0 * (x0 * ddz - z0 * ddx),
        2.0 * (y0 * ddx - x0 * ddy),
    )
    bx = ddx + w0 * sx - (y0 * sz - z0 * sy)
    by = ddy + w0 * sy - (z0 * sx - x0 * sz)
    bz = ddz + w0 * sz - (x0 * sy - y0 * sx)
    if lever is not None:
        lx, ly, lz = lever
        tx2, ty2, tz2 = (
            2.0 * (dy * lz - dz * ly),
            2.0 * (dz * lx - dx * lz),
            2.0 * (dx * ly - dy * lx),
        )
        bx += dw * tx2 + (dy * tz2 - dz * ty2)
        by += dw * ty2 + (dz * tx2 - dx * tz2)
        bz += dw * tz2 + (dx * ty2 - dy * tx2)
    h = 0.5 * dt
    c = 1.0 / dt  # the rate output's error: the increment's, per second
    return now, (
        (k * dx + e0, k * dy + e1, k * dz + e2),
        (
            u + dw * tx + (dy * tz - dz * ty) - u0 - gx + e3,
            v + dw * ty + (dz * tx - dx * tz) - v0 - gy + e4,
            ww + dw * tz + (dx * ty - dy * tx) - ww0 - gz + e5,
        ),
        (bx - u0 * dt - h * gx + h * e3, by - v0 * dt - h * gy + h * e4,
         bz - ww0 * dt - h * gz + h * e5),
        (p + c * e0, q + c * e1, r + c * e2),
    )  # fmt: skip


def increment_record_python(
    s: Sequence[float],
    prev: Sequence[float],
    lever: Sequence[float] | None,
    errors: Sequence[float],
    g_dt: float,
    dt: float,
    sensordata: Sequence[float],
    acc: int,
    gyro: int,
    record: bytearray,
    row: int,
) -> tuple[tuple[float, ...], tuple[Vec3, Vec3, Vec3, Vec3]]:
    """``increment``, and the sample's record written as RECORD_WIDTH doubles at row ``row``
    of ``record``: t, delta_theta, delta_v, the accelerometer and the gyro read from
    ``sensordata[acc:acc + 3]`` and ``[gyro:gyro + 3]`` in FRD (NaN where the index is < 0),
    delta_r, rate."""
    now, out = increment_python(s, prev, lever, errors, g_dt, dt)
    assert out is not None
    dth, dv, dr, rate = out
    if acc + 3 > len(sensordata) or gyro + 3 > len(sensordata):
        raise IndexError("increment_record: sensordata or record too short")
    raw = []
    for i in (acc, gyro):  # FLU -> FRD: y and z change sign
        x, y, z = (float(v) for v in sensordata[i : i + 3]) if i >= 0 else (0.0, 0.0, 0.0)
        raw += [x, -y, -z] if i >= 0 else [math.nan] * 3
    if row < 0 or (row + 1) * RECORD_ROW.size > len(record):
        raise IndexError("increment_record: sensordata or record too short")
    RECORD_ROW.pack_into(record, row * RECORD_ROW.size, float(s[0]), *dth, *dv, *raw, *dr, *rate)
    return now, out


# A record row of increment_record: 19 doubles.
RECORD_WIDTH = 19
RECORD_ROW = struct.Struct(f"{RECORD_WIDTH}d")

try:
    from ._imu import increment, increment_record

    KERNEL = "c"
except ImportError:  # not built: the reference, at Python speed
    increment = increment_python
    increment_record = increment_record_python
    KERNEL = "python"
