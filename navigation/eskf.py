"""Loosely coupled error-state Kalman filter (ESKF) with strapdown INS mechanisation.

Conventions: NED navigation frame, FRD body frame, ``R`` = NED <- body, gravity
``g_n = (0, 0, +g)``, no Earth rotation. Per IMU sample (period ``dt``) the IMU delivers body-frame
increments over [t_k, t_{k+1}] with ``R_{k+1} = R_k Exp(delta_theta)`` and
``v_{k+1} = v_k + R_k delta_v + g_n dt``; measured = true + bias * dt + noise
(:mod:`navigation.imu_model`). The nominal mechanisation is exactly that convention, with the
trapezoid for position, and runs on plain Python floats (no numpy per sample).

Error state (15): ``[dp (NED), dv (NED), dtheta (body, R_true = R Exp(dtheta)), dba, dbg]``,
and with ``dvl_bias_sd > 0`` (18) a DVL velocity bias ``db_dvl`` (body frame, a random constant,
:mod:`navigation.eskf_transition`; the DVL model is ``h = R^T v + omega x l + b_dvl``).
Per-sample discrete transition (Sola 2017, sec. 5.4, with the attitude block exact rather than
``I - [w]x dt``, and the position rows following the trapezoid):

    dv'     = dv - R [dv_imu]x dtheta - R dt dba + R n_a
    dp'     = dp + dt dv + dt/2 (dv' - dv)
    dtheta' = Exp(dtheta_imu)^T dtheta - dt dbg - n_g
    db'     = phi b,  phi = exp(-dt / tau)   (per :meth:`ImuErrorModel.bias_discrete`)

The covariance is propagated lazily, every ``covariance_every`` samples, by the product of
the per-sample transitions (:mod:`navigation.eskf_transition`); the updates, their chi-square
gate and the ESKF injection and reset are in :mod:`navigation.eskf_updates` (and
:mod:`navigation.gating`), the input checks in :mod:`navigation.validation` and the 9-float
3 x 3 arithmetic in :mod:`navigation.mat9`. This module holds :class:`ErrorStateEKF`'s
construction, its properties, ``predict`` (inline, on floats) and ``_propagate``, and
:func:`initial_covariance`.
"""

from __future__ import annotations

import math

import numpy as np

from navigation.eskf_transition import _P, STATE_SIZE, _Interval, assemble_transition
from navigation.eskf_updates import _MeasurementUpdates
from navigation.gating import chi2_gate
from navigation.imu_model import ImuErrorModel
from navigation.ins_mechanisation import predict as _predict
from navigation.mat9 import _orthonormalised
from navigation.so3 import euler_from_rotation
from navigation.validation import _finite_scalar, _rotation, _state_covariance, _vec3, _vector

__all__ = ["STATE_SIZE", "ErrorStateEKF", "initial_covariance"]

# Re-orthonormalise the nominal R every this many predicts: round-off drifts ~1e-16 per step.
_ORTHO_EVERY = 64


def initial_covariance(
    position_sd: float | np.ndarray,
    velocity_sd: float | np.ndarray,
    attitude_sd: float,
    heading_sd: float,
    imu: ImuErrorModel,
) -> np.ndarray:
    """Diagonal 15 x 15 P0: roll/pitch sd ``attitude_sd``, yaw sd ``heading_sd`` (rad), biases
    from ``sqrt(turn_on^2 + bias_sd^2)``. ``position_sd``/``velocity_sd`` are scalars or (3,)."""
    sds = []
    for name, value in (("position_sd", position_sd), ("velocity_sd", velocity_sd)):
        a = np.broadcast_to(np.asarray(value, dtype=float), (3,))
        if not np.all(np.isfinite(a)) or np.any(a < 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        sds.append(a)
    for name, value in (("attitude_sd", attitude_sd), ("heading_sd", heading_sd)):
        if _finite_scalar(name, value) < 0.0:
            raise ValueError(f"{name} must be >= 0, got {value!r}")
    if not isinstance(imu, ImuErrorModel):
        raise ValueError(f"imu must be an ImuErrorModel, got {type(imu).__name__}")
    sds.append(np.array([attitude_sd, attitude_sd, heading_sd], dtype=float))
    sds.append(np.full(3, imu.bias_initial_sd("accel")))
    sds.append(np.full(3, imu.bias_initial_sd("gyro")))
    return np.diag(np.concatenate(sds) ** 2)


class ErrorStateEKF(_MeasurementUpdates):
    """15-state ESKF: INS prediction from IMU increments, DVL / depth / heading / position fixes.

    ``predict`` runs at the IMU rate; each ``update_*`` returns True if the measurement passed
    the chi-square gate (and was applied), False if it was rejected. ``last_nis`` holds the NIS
    of the latest update attempt, accepted or not. The covariance is propagated every
    ``covariance_every`` predicts (exact product of the per-sample transitions; see
    :mod:`navigation.eskf_transition`), and always before an update or a read of ``P`` /
    ``position_cov``; 1 propagates at every sample. The updates are in the base class
    (:mod:`navigation.eskf_updates`). ``dvl_bias_sd`` > 0 (scalar or per axis, m/s) adds
    the DVL velocity bias states with that prior sd (``state_size`` 18; see ``dvl_bias``).
    """

    def __init__(
        self,
        position: np.ndarray,
        velocity_ned: np.ndarray,
        rotation: np.ndarray,
        P0: np.ndarray,
        imu: ImuErrorModel,
        gravity: float,
        gyro_bias: np.ndarray | None = None,
        accel_bias: np.ndarray | None = None,
        gate_probability: float = 0.9999,
        min_variance: float = 1e-12,
        covariance_every: int = 10,
        dvl_bias_sd: float | tuple[float, float, float] = 0.0,
    ) -> None:
        if not isinstance(imu, ImuErrorModel):
            raise ValueError(f"imu must be an ImuErrorModel, got {type(imu).__name__}")
        self._p = tuple(_vector("position", position).tolist())
        self._v = tuple(_vector("velocity_ned", velocity_ned).tolist())
        self._R = tuple(_rotation("rotation", rotation).ravel().tolist())
        # 15 x 15, or 18 x 18 with the DVL bias prior (P0 15 x 15 padded, or 18 x 18).
        self._P = _state_covariance(P0, dvl_bias_sd, STATE_SIZE)
        self._nx = len(self._P)
        self._bd = (0.0, 0.0, 0.0)  # nominal DVL bias (body frame); stays 0 with 15 states
        self._bg = tuple(
            _vector("gyro_bias", np.zeros(3) if gyro_bias is None else gyro_bias).tolist()
        )
        self._ba = tuple(
            _vector("accel_bias", np.zeros(3) if accel_bias is None else accel_bias).tolist()
        )
        g = _finite_scalar("gravity", gravity)
        if g <= 0.0:
            raise ValueError(f"gravity must be positive (NED: g_n = (0, 0, +g)), got {gravity!r}")
        self._g = g
        gp = _finite_scalar("gate_probability", gate_probability)
        if not 0.0 < gp <= 1.0:
            raise ValueError(f"gate_probability must be in (0, 1], got {gate_probability!r}")
        self._gate1 = chi2_gate(gp, 1)
        self._gate3 = chi2_gate(gp, 3)
        mv = _finite_scalar("min_variance", min_variance)
        if mv <= 0.0:
            raise ValueError(f"min_variance must be positive, got {min_variance!r}")
        self._min_var = mv
        if isinstance(covariance_every, bool) or not isinstance(covariance_every, int | np.integer):
            raise ValueError(f"covariance_every must be an int >= 1, got {covariance_every!r}")
        if covariance_every < 1:
            raise ValueError(f"covariance_every must be an int >= 1, got {covariance_every!r}")
        self._every = int(covariance_every)
        self._every12 = 12 * self._every
        self.imu = imu
        self._dth = (0.0, 0.0, 0.0)  # last bias-corrected gyro increment (body), for the DVL
        # (body velocity, Euler angles) of the nominal state, from predict; None once stale.
        self._nav: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._last_nis = math.nan
        self._steps = 0
        self._dt = math.nan
        self._gdt = math.nan
        # Since the last propagation, 12 floats per sample i: the nominal R_i at its start
        # (row-major) and its nav-frame increment a_i = R_i dv_i.
        self._hist: list[float] = []
        self._sym_due = False
        # Deferred ESKF reset: the true P is Gf P Gf^T, Gf = I but G on the attitude block
        # (9 row-major floats, or None). Applied by the next propagation (F <- F Gf), folded
        # into the next update's H (H <- H Gf), or applied when P is read.
        self._G: tuple[float, ...] | None = None
        self._intervals: dict[int, _Interval] = {}

    # ---------------------------------------------------------------- properties
    @property
    def position(self) -> np.ndarray:
        return np.array(self._p)

    @property
    def velocity_ned(self) -> np.ndarray:
        return np.array(self._v)

    @property
    def velocity_body(self) -> np.ndarray:
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._R
        vx, vy, vz = self._v
        return np.array(
            (
                r00 * vx + r10 * vy + r20 * vz,
                r01 * vx + r11 * vy + r21 * vz,
                r02 * vx + r12 * vy + r22 * vz,
            )
        )

    @property
    def rotation(self) -> np.ndarray:
        return np.array(self._R).reshape(3, 3)

    @property
    def euler(self) -> np.ndarray:
        """(phi, theta, psi), ZYX."""
        return euler_from_rotation(self.rotation)

    @property
    def gyro_bias(self) -> np.ndarray:
        return np.array(self._bg)

    @property
    def accel_bias(self) -> np.ndarray:
        return np.array(self._ba)

    @property
    def dvl_bias(self) -> np.ndarray:
        """The DVL velocity bias estimate (body frame); zeros with 15 states."""
        return np.array(self._bd)

    @property
    def state_size(self) -> int:
        """15, or 18 with the DVL bias states (``dvl_bias_sd > 0``): the size of ``P``."""
        return self._nx

    def navigation_state(self) -> tuple[tuple[float, ...], ...]:
        """(position, velocity_body, euler, gyro_bias, accel_bias) as tuples of floats: the
        estimate a control loop reads every step, without arrays (cheap; no propagation): the
        body velocity and angles ``predict`` computed, unless an update moved the state since."""
        nav = self._nav
        if nav is not None:
            return self._p, nav[0], nav[1], self._bg, self._ba
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self._R
        vx, vy, vz = self._v
        body = (r00 * vx + r10 * vy + r20 * vz, r01 * vx + r11 * vy + r21 * vz,
                r02 * vx + r12 * vy + r22 * vz)  # fmt: skip
        euler = (math.atan2(r21, r22), -math.asin(max(-1.0, min(1.0, r20))), math.atan2(r10, r00))
        return self._p, body, euler, self._bg, self._ba

    def _settle(self) -> np.ndarray:
        """The covariance with the pending propagation and reset applied (and symmetric)."""
        if self._hist:
            self._propagate()
        P = self._P
        if self._G is not None:
            G = np.array(self._G).reshape(3, 3)
            self._G = None
            P[6:9] = G @ P[6:9]
            P[:, 6:9] = P[:, 6:9] @ G.T
            self._sym_due = True
        if self._sym_due:
            P += P.T
            P *= 0.5
            self._sym_due = False
        return P

    @property
    def P(self) -> np.ndarray:
        return self._settle().copy()

    @property
    def position_cov(self) -> np.ndarray:
        """The position block of ``P``. A pending attitude reset acts on the attitude rows and
        columns only, so it is left pending (cheap to read at every log step)."""
        if self._hist:
            self._propagate()
        B = self._P[_P, _P]
        return 0.5 * (B + B.T) if self._sym_due else B.copy()

    @property
    def last_nis(self) -> float:
        return self._last_nis

    # ---------------------------------------------------------------- prediction
    def _set_dt(self, dt: object) -> None:
        dt = float(dt)  # type: ignore[arg-type]
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")
        if self._hist:
            self._propagate()  # the recorded samples belong to the old dt
        self._intervals = {}
        self._dt = dt
        self._gdt = self._g * dt

    def predict(
        self,
        delta_theta: np.ndarray,
        delta_v: np.ndarray,
        dt: float,
        delta_r: np.ndarray | None = None,
    ) -> None:
        """One IMU sample: nominal mechanisation now, covariance every ``covariance_every``.

        ``delta_r`` (optional): the IMU's position (scrolling) increment, body frame at the
        interval's start, ``p_{k+1} = p_k + v_k dt + R_k delta_r + g_n dt^2/2``; without it the
        trapezoid, i.e. ``delta_r = delta_v dt/2``. Its error is that of ``delta_v`` times dt/2,
        so the covariance is the same either way."""
        if dt != self._dt:
            self._set_dt(dt)
        hist = self._hist  # any sequences of 3 floats (the simulator's IMU gives tuples)
        self._p, self._v, R, self._dth, body, euler = _predict(
            self._p, self._v, self._R, self._bg, self._ba, delta_theta, delta_v, delta_r,
            self._dt, self._gdt, hist,
        )  # fmt: skip
        self._steps += 1
        if self._steps % _ORTHO_EVERY == 0:
            R = _orthonormalised(R)
            self._sym_due = True
            self._nav = None
        else:
            self._nav = (body, euler)
        self._R = R
        if len(hist) >= self._every12:
            self._propagate()

    def _propagate(self) -> None:
        """P = F P F^T + Q over the samples recorded since the last call.

        F is the product of the per-sample transitions (:mod:`navigation.eskf_transition`) but
        for F[., BG], where G_i = dt sum_{j<i} pg^j R_{j+1} is taken as i dt R_0 (the rotation
        over the interval is neglected in these second-order blocks, exact for N = 1):
        F[V, BG] = [S3]x R_0, S3 = sum i dt a_i; F[P, BG] = [S4]x R_0, S4 = sum w_i i dt a_i.
        """
        hist = self._hist
        n = len(hist) // 12
        if n == 0:
            return
        c = self._intervals.get(n)
        if c is None:
            c = self._intervals[n] = _Interval(n, self._dt, self.imu, self._min_var, self._nx)
        self._hist = []
        F = c.F0.copy()
        assemble_transition(F, c.index, c.W, hist, self._G, self._R, c.gn)
        self._G = None
        P = F @ self._P @ F.T
        P += c.Q
        if self._sym_due:
            P += P.T
            P *= 0.5
            self._sym_due = False
        self._P = P

    def _set_nominal(self, position: object, velocity_ned: object, rotation: object) -> None:
        """Overwrite the nominal p, v, R (tests); pending covariance steps are applied first."""
        self._settle()
        self._nav = None
        self._p = _vec3("position", position)
        self._v = _vec3("velocity_ned", velocity_ned)
        self._R = tuple(_rotation("rotation", rotation).ravel().tolist())
