"""The measurement updates of :class:`navigation.eskf.ErrorStateEKF`, in its base class.

Updates use the standard form ``P - K S K^T`` (written ``P - U U^T`` with ``U = P H^T L^-T``,
``S = L L^T``, so the subtracted term is symmetric PSD) followed by symmetrisation, rather than
the Joseph form; a chi-square gate on the normalised innovation squared (NIS), the ESKF
injection ``x = x (+) dx`` and the reset ``P = G P G^T`` with the attitude block
``G = I - [dtheta / 2]x`` (Sola eq. 287). With the optional DVL bias states (indices 15:18, the
filter's ``_nx`` = 18) the injection adds to the nominal ``b_dvl`` (the reset leaves that block
alone), the DVL model is ``h = R^T v + omega x l + b_dvl`` (H = I there) and the other updates
have zeros in those columns.

The gate thresholds, the covariance, the nominal state and the pending reset are the
attributes that ErrorStateEKF.__init__ sets; an update first applies the pending
propagation (``ErrorStateEKF._propagate``).
"""

from __future__ import annotations

import math

import numpy as np

from navigation.eskf_gain import update_scalar, update_vector3
from navigation.mat9 import _exp9, _mul9
from navigation.validation import _cov3, _finite_scalar, _variance, _vec3

_TWO_PI = 2.0 * math.pi
# The DVL's H from column 3 on with the bias states: [0 (12 columns) | I] to be filled in.
_H_DVL_BIAS = np.hstack((np.zeros((3, 12)), np.eye(3)))


class _MeasurementUpdates:
    """DVL / depth / heading / position updates, their gate and the ESKF injection and reset."""

    def _inject(self, dx: list[float]) -> None:
        """x = x (+) dx, then the reset G = I - [dtheta / 2]x, composed into the pending one.

        ``dx`` is in the frame of the stored P (before the pending reset Gp): its attitude part
        is rotated by Gp here (the other parts are untouched by Gf)."""
        p, v, ba, bg = self._p, self._v, self._ba, self._bg
        self._nav = None  # navigation_state's cache: the state moves
        self._p = (p[0] + dx[0], p[1] + dx[1], p[2] + dx[2])
        self._v = (v[0] + dx[3], v[1] + dx[4], v[2] + dx[5])
        tx, ty, tz = dx[6], dx[7], dx[8]
        Gp = self._G
        if Gp is not None:
            g00, g01, g02, g10, g11, g12, g20, g21, g22 = Gp
            tx, ty, tz = (
                g00 * tx + g01 * ty + g02 * tz,
                g10 * tx + g11 * ty + g12 * tz,
                g20 * tx + g21 * ty + g22 * tz,
            )
        self._R = _mul9(self._R, _exp9(tx, ty, tz))
        self._ba = (ba[0] + dx[9], ba[1] + dx[10], ba[2] + dx[11])
        self._bg = (bg[0] + dx[12], bg[1] + dx[13], bg[2] + dx[14])
        if len(dx) > 15:
            bd = self._bd
            self._bd = (bd[0] + dx[15], bd[1] + dx[16], bd[2] + dx[17])
        hx, hy, hz = 0.5 * tx, 0.5 * ty, 0.5 * tz
        G = (1.0, hz, -hy, -hz, 1.0, hx, hy, -hx, 1.0)
        self._G = G if Gp is None else _mul9(G, Gp)

    def _update1(self, y: float, j0: int, h: tuple[float, ...], r: float) -> bool:
        """Scalar update: innovation y, H nonzero only at columns j0.. (values h), variance r.

        ``h`` has one value (any column) or three (j0 = 6: the attitude block, which a pending
        reset multiplies)."""
        if self._hist:
            self._propagate()
        if len(h) == 3 and j0 == 6 and self._G is not None:  # H <- H Gf
            g00, g01, g02, g10, g11, g12, g20, g21, g22 = self._G
            a, b, c = h
            h = (
                a * g00 + b * g10 + c * g20,
                a * g01 + b * g11 + c * g21,
                a * g02 + b * g12 + c * g22,
            )
        nis, dx = update_scalar(self._P, j0, h, r, y, self._gate1)
        self._last_nis = nis
        if dx is None:  # rejected by the gate (also a NaN NIS)
            return False
        self._inject(dx)
        return True

    def _update3(
        self, y: tuple[float, float, float], j0: int, H: np.ndarray | None, Rm: list[list[float]]
    ) -> bool:
        """3-D update: H nonzero only at columns j0..j0+k (the 3 x k array ``H``; None = I).

        H must already include a pending reset on its attitude columns (update_dvl does)."""
        if self._hist:
            self._propagate()
        nis, dx = update_vector3(self._P, j0, H, Rm, y, self._gate3)
        self._last_nis = nis
        if dx is None:
            return False
        self._sym_due = True  # P - U U^T, symmetrised later: see _settle, _propagate
        self._inject(dx)
        return True

    def update_dvl(
        self,
        v_body: np.ndarray,
        cov: np.ndarray,
        lever_arm: np.ndarray = (0.0, 0.0, 0.0),
        omega_body: np.ndarray | None = None,
    ) -> bool:
        """DVL velocity in the body frame: ``h = R^T v + omega x lever_arm`` (``+ b_dvl`` with
        the DVL bias states).

        ``cov`` is 3x3 or a (3,) diagonal. With ``omega_body=None`` the last bias-corrected gyro
        rate is used; then the gyro bias enters ``h`` (Jacobian ``[l]x``) and the gyro's white
        noise ``gyro_arw^2 / dt`` per axis is added to ``cov`` through the lever arm.
        """
        z0, z1, z2 = _vec3("v_body", v_body)
        mv = self._min_var
        Rm = _cov3("cov", cov, 0.0)
        lx, ly, lz = _vec3("lever_arm", lever_arm)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._R
        vx, vy, vz = self._v
        a = r00 * vx + r10 * vy + r20 * vz  # v_b = R^T v
        b = r01 * vx + r11 * vy + r21 * vz
        c = r02 * vx + r12 * vy + r22 * vz
        # Attitude columns [R^T v]x, times a pending reset G (H <- H Gf).
        k = (0.0, -c, b, c, 0.0, -a, -b, a, 0.0)
        if self._G is not None:
            k = _mul9(k, self._G)
        k00, k01, k02, k10, k11, k12, k20, k21, k22 = k
        rows = (
            (r00, r10, r20, k00, k01, k02),
            (r01, r11, r21, k10, k11, k12),
            (r02, r12, r22, k20, k21, k22),
        )  # [R^T | [R^T v]x] on (dv, dtheta)
        if lx == 0.0 and ly == 0.0 and lz == 0.0:
            H = np.array(rows)
            y = (z0 - a, z1 - b, z2 - c)
        else:
            if omega_body is None:
                dt = self._dt
                if math.isfinite(dt):
                    wx, wy, wz = self._dth
                    wx, wy, wz = wx / dt, wy / dt, wz / dt
                    # (arw^2 / dt) [l]x [l]x^T = q (|l|^2 I - l l^T)
                    q = self.imu.gyro_arw**2 / dt
                    ll = lx * lx + ly * ly + lz * lz
                    add = (
                        (q * (ll - lx * lx), -q * lx * ly, -q * lx * lz),
                        (-q * ly * lx, q * (ll - ly * ly), -q * ly * lz),
                        (-q * lz * lx, -q * lz * ly, q * (ll - lz * lz)),
                    )
                    Rm = [[Rm[i][j] + add[i][j] for j in range(3)] for i in range(3)]
                else:
                    wx = wy = wz = 0.0
                # (w - dbg) x l = w x l + [l]x dbg
                H = np.array(
                    (
                        (*rows[0], 0.0, 0.0, 0.0, 0.0, -lz, ly),
                        (*rows[1], 0.0, 0.0, 0.0, lz, 0.0, -lx),
                        (*rows[2], 0.0, 0.0, 0.0, -ly, lx, 0.0),
                    )
                )
            else:
                wx, wy, wz = _vec3("omega_body", omega_body)
                H = np.array(rows)
            # h = v_b + w x l
            y = (
                z0 - (a + wy * lz - wz * ly),
                z1 - (b + wz * lx - wx * lz),
                z2 - (c + wx * ly - wy * lx),
            )
        for i in range(3):
            Rm[i][i] = max(Rm[i][i], mv)
        if self._nx > 15:  # + b_dvl: H = I on columns 15:18 (12:15 from j0 = 3)
            bx, by, bz = self._bd
            y = (y[0] - bx, y[1] - by, y[2] - bz)
            Hb = _H_DVL_BIAS.copy()
            Hb[:, : H.shape[1]] = H
            H = Hb
        return self._update3(y, 3, H, Rm)

    def update_depth(self, z: float, var: float) -> bool:
        """Depth (NED z, positive down): ``h = p_z``."""
        zm = _finite_scalar("z", z)
        v = _variance("var", var)
        return self._update1(zm - self._p[2], 2, (1.0,), max(v, self._min_var))

    def update_heading(self, psi: float, var: float) -> bool:
        """Yaw of ``R`` (ZYX psi); innovation wrapped to [-pi, pi); analytic body-frame Jacobian."""
        pm = _finite_scalar("psi", psi)
        v = _variance("var", var)
        r00, r01, r02, r10, r11, r12 = self._R[:6]
        n2 = r00 * r00 + r10 * r10
        if n2 < 1e-12:  # pitch at +-90 deg: yaw undefined, nothing to learn
            self._last_nis = math.nan
            return False
        # psi = atan2(r1, r0) with r = R e1; d r = -R [e1]x dtheta, so
        # d psi = (r0 d r1 - r1 d r0) / n2 = w . (dtheta x e1), w = (r0 R[1, :] - r1 R[0, :]) / n2,
        # and w . (dtheta x e1) = dtheta . (e1 x w) = (0, -w_z, w_y) . dtheta.
        w1 = (r00 * r11 - r10 * r01) / n2
        w2 = (r00 * r12 - r10 * r02) / n2
        innovation = (pm - math.atan2(r10, r00) + math.pi) % _TWO_PI - math.pi
        return self._update1(innovation, 6, (0.0, -w2, w1), max(v, self._min_var))

    def update_position(self, p_ned: np.ndarray, cov: np.ndarray) -> bool:
        """A NED position fix (e.g. USBL/LBL/GNSS at the surface): ``h = p``."""
        z0, z1, z2 = _vec3("p_ned", p_ned)
        Rm = _cov3("cov", cov, self._min_var)
        p = self._p
        return self._update3((z0 - p[0], z1 - p[1], z2 - p[2]), 0, None, Rm)
