"""The filter's per-sample nominal mechanisation, as one function on tuples of floats.

``predict_python`` is the reference; ``predict`` is the compiled kernel (``navigation._ins``,
built by ``pip install`` from ``_ins.c``) doing the same arithmetic in the same order, so the
two agree to the bit; ``KERNEL`` says which one ``predict`` is ("c", or "python" when the
extension is not built, e.g. a source tree without ``pip install``).

    predict(p, v, R, bg, ba, delta_theta, delta_v, delta_r | None, dt, g dt, hist)
        -> (p', v', R', delta_theta - bg dt, R'^T v', (roll, pitch, yaw) of R')

with R' = R Exp(delta_theta - bg dt), v' = v + R (delta_v - ba dt) + g_n dt, p' by the
scrolling increment delta_r (or the trapezoid without it); it appends R (9 floats) and the
nav-frame increment a = R (delta_v - ba dt) (3) to the list ``hist`` (the covariance's record).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from navigation.mat9 import _exp9, _mul9

Vec = Sequence[float]


def predict_python(
    p: Vec, v: Vec, R: Vec, bg: Vec, ba: Vec, delta_theta: Vec, delta_v: Vec,
    delta_r: Vec | None, dt: float, gdt: float, hist: list[float],
) -> tuple[tuple[float, ...], ...]:  # fmt: skip
    tx, ty, tz = delta_theta
    ux, uy, uz = delta_v
    bx, by, bz = bg
    x, y, z = tx - bx * dt, ty - by * dt, tz - bz * dt
    bx, by, bz = ba
    ux, uy, uz = ux - bx * dt, uy - by * dt, uz - bz * dt
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
    ax = r00 * ux + r01 * uy + r02 * uz
    ay = r10 * ux + r11 * uy + r12 * uz
    az = r20 * ux + r21 * uy + r22 * uz
    vx, vy, vz = v
    wx, wy, wz = vx + ax, vy + ay, vz + az + gdt
    h = 0.5 * dt
    px, py, pz = p
    if delta_r is None:
        pn = (px + h * (vx + wx), py + h * (vy + wy), pz + h * (vz + wz))
    else:
        hh = h * dt
        qx, qy, qz = delta_r
        qx, qy, qz = qx - bx * hh, qy - by * hh, qz - bz * hh
        pn = (
            px + vx * dt + r00 * qx + r01 * qy + r02 * qz,
            py + vy * dt + r10 * qx + r11 * qy + r12 * qz,
            pz + vz * dt + r20 * qx + r21 * qy + r22 * qz + h * gdt,
        )
    hist += R  # R_i, the rotation at the start of this sample
    hist += (ax, ay, az)
    Rn = _mul9(tuple(R), _exp9(x, y, z))
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = Rn
    body = (r00 * wx + r10 * wy + r20 * wz, r01 * wx + r11 * wy + r21 * wz,
            r02 * wx + r12 * wy + r22 * wz)  # fmt: skip
    euler = (math.atan2(r21, r22), -math.asin(max(-1.0, min(1.0, r20))), math.atan2(r10, r00))
    return pn, (wx, wy, wz), Rn, (x, y, z), body, euler


try:
    from navigation._ins import predict

    KERNEL = "c"
except ImportError:  # not built: the reference, at Python speed
    predict = predict_python
    KERNEL = "python"
