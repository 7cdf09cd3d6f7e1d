"""Strapdown IMU: angle and velocity increments over each sample interval, with errors.

Convention (the navigation filter's mechanisation depends on it), for the interval from
sample k to k+1 of length dt, R = R_nb (body FRD -> NED), v = NED velocity of the IMU site:

    delta_theta = Log(R_k^T R_{k+1})                        [rad, body frame at t_k]
    delta_v     = R_k^T (v_{k+1} - v_k - g_n dt), g_n = (0, 0, +g)   [m/s, body at t_k]

so R_{k+1} = R_k Exp(delta_theta) and v_{k+1} = v_k + R_k delta_v + g_n dt exactly. The truth
comes from consecutive ``VehicleState`` samples (exact, no extra MuJoCo call), in plain Python
floats: the attitude as the unit quaternion q of the Euler angles, dq = q_k^* q_{k+1} (sign
chosen for w >= 0), delta_theta = 2 atan2(|dq_v|, dq_w) dq_v / |dq_v|, and
delta_v = dq nu'_{k+1} dq^* - nu'_k - g dt R_k^T e_3 with nu' = nu + omega x lever (the
site's body velocity; R_k^T R_{k+1} = Rot(dq)). Errors:

    measured = true + (turn_on + b_k + r_k) dt + white,  white ~ N(0, (arw)^2 dt)  (vrw: delta_v)
    b_{k+1}  = exp(-dt/tau) b_k + sd sqrt(1 - exp(-2 dt/tau)) w
    r_{k+1}  = r_k + bias_rw sqrt(dt) w'       (only when *_bias_rw > 0; r_0 = 0)

turn_on is drawn once per run, b_0 from the GM's stationary law N(0, sd^2). ``Imu`` draws its
errors in blocks of ``ERROR_BLOCK`` samples (``ImuErrors.static_record``) and hands them out
one per sample; the stream is a function of the seed alone (see ``ImuErrors``).
"""

from __future__ import annotations

import math

import numpy as np

from navigation import ImuErrorModel
from navigation.so3 import so3_exp, so3_log

from .. import frames
from ..vehicle.simulator import VehicleState
from .imu_errors import ar1_sequence
from .imu_increment import increment, increment_record, quat_from_euler

__all__ = ["ERROR_BLOCK", "Imu", "ImuErrors", "quat_from_euler", "so3_exp", "so3_log"]

ERROR_BLOCK = 1024  # IMU error samples drawn at a time
_ZERO = np.zeros(3)
Vec3 = tuple[float, float, float]


def _decays(sd: np.ndarray, tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, q) of b' = a b + q w per axis: a = exp(-dt/tau) (0 for tau = 0, 1 for tau = inf)."""
    pos = tau > 0
    x = np.where(pos, dt / np.where(pos, tau, 1.0), math.inf)
    return np.exp(-x), sd * np.sqrt(-np.expm1(-2.0 * x))


class ImuErrors:
    """The error stream of one IMU: turn-on biases, GM biases, bias random walks, white noise.

    Draws per run: 6 normals for the turn-on biases, 6 for b_0; per sample 12 normals (gyro
    white, accel white, gyro GM, accel GM), plus 6 for the random walks when a ``*_bias_rw`` is
    > 0, drawn as one row per sample, so a block of n rows is the same numbers as n single
    samples.
    ``static_record(n)`` is vectorised (the GM through ``ar1_sequence``); n calls of
    ``static_record(1)`` (= ``next``) run the plain recursion, and agree with one call of
    ``static_record(n)`` to rounding (~1e-15 relative, not bit for bit: the block form scales a
    cumulative sum). The stream of a given block size is a function of the seed alone.
    """

    def __init__(self, model: ImuErrorModel, dt: float, rng: np.random.Generator):
        self.model, self.dt, self.rng = model, dt, rng
        m = model
        self.sd_bias = np.repeat([m.gyro_bias_sd, m.accel_bias_sd], 3)
        taus = np.repeat([m.gyro_bias_tau, m.accel_bias_tau], 3)
        self.a, self.q = _decays(self.sd_bias, taus, dt)
        self.white = np.repeat([m.gyro_arw, m.accel_vrw], 3) * math.sqrt(dt)
        self.walk_step = np.repeat([m.gyro_bias_rw, m.accel_bias_rw], 3) * math.sqrt(dt)
        self.turn_on = np.repeat([m.gyro_turn_on_sd, m.accel_turn_on_sd], 3) * rng.standard_normal(
            6
        )
        self.bias = self.sd_bias * rng.standard_normal(6)
        self.walk = np.zeros(6)

    def next(self) -> np.ndarray:
        """Errors (6,) to add to (delta_theta, delta_v) for this interval; advances the bias."""
        return self.static_record(1)[0]

    def static_record(self, n: int) -> np.ndarray:
        """The next ``n`` error samples (n, 6) at once (vectorised)."""
        walks = bool(self.walk_step.any())
        w = self.rng.standard_normal((n, 18 if walks else 12))  # one row per sample
        b = ar1_sequence(self.bias, self.a, self.q * w[:, 6:12])
        out = (self.turn_on + b) * self.dt + self.white * w[:, :6]
        self.bias = self.a * b[-1] + self.q * w[-1, 6:12]
        if walks:
            steps = self.walk_step * w[:, 12:]
            walk = np.empty((n, 6))  # r_k, k = 0..n-1
            walk[0] = self.walk
            walk[1:] = self.walk + np.cumsum(steps[:-1], axis=0)
            out += walk * self.dt
            self.walk = walk[-1] + steps[-1]
        return out


class Imu:
    """Increments from consecutive true states; the first call only stores the state.

    ``lever_arm`` is the IMU site in the body frame (FRD, from the body origin) [m].
    ``sample`` works in plain floats and returns tuples; ``truth`` is the numpy reference.
    """

    def __init__(
        self,
        model: ImuErrorModel,
        dt: float,
        gravity: float,
        rng: np.random.Generator,
        lever_arm: np.ndarray = _ZERO,
        block: int = ERROR_BLOCK,
    ):
        if isinstance(block, bool) or not isinstance(block, int) or block < 1:
            raise ValueError(f"block: must be an integer >= 1, got {block!r}")
        self.dt, self.block = dt, block
        self.errors = ImuErrors(model, dt, rng)
        self.g_dt = np.array([0.0, 0.0, gravity * dt])
        self._g_dt = float(gravity * dt)
        self.lever = np.asarray(lever_arm, dtype=float)
        self._has_lever = bool(np.any(self.lever != 0.0))
        self._lever = tuple(float(c) for c in self.lever)
        self._lever_arg = self._lever if self._has_lever else None
        self._prev: tuple[float, ...] | None = None
        self._err: list[list[float]] = []
        self._next_err = 0

    def truth(self, s: VehicleState) -> tuple[np.ndarray, np.ndarray]:
        """(R_nb, NED velocity of the IMU site) of a state."""
        R = frames.rotation_ned_from_euler(s.phi, s.theta, s.psi)
        nu = np.array([s.u, s.v, s.w])
        if self._has_lever:
            nu = nu + np.cross((s.p, s.q, s.r), self.lever)
        return R, R @ nu

    def sample(self, s: VehicleState) -> tuple[Vec3, Vec3, Vec3, Vec3] | None:
        """(delta_theta, delta_v, delta_r, rate) over the interval ending at ``s``; None on the
        first call. rate is the angular rate at the interval's end, with the increment's error
        per second (bias, and white noise of density ARW).
        delta_r = R_k^T (p_{k+1} - p_k - v_k dt - g_n dt^2 / 2) is the position (scrolling)
        increment of the IMU site, with the error dt/2 times delta_v's (:mod:`.imu_increment`,
        compiled)."""
        prev = self._prev
        if prev is None:
            self._prev = increment(s, None, self._lever_arg, None, self._g_dt, self.dt)[0]
            return None
        i = self._next_err  # the errors of this sample, from the current block
        if i == len(self._err):
            self._err, i = self.errors.static_record(self.block).tolist(), 0
        self._next_err = i + 1
        self._prev, out = increment(s, prev, self._lever_arg, self._err[i], self._g_dt, self.dt)
        return out

    def sample_record(
        self, s: VehicleState, sensordata: object, acc: int, gyro: int, record: bytearray, row: int
    ) -> tuple[Vec3, Vec3, Vec3, Vec3] | None:
        """``sample``, with the sample's record written at ``row`` of ``record`` in one compiled
        call (:func:`.imu_increment.increment_record_python` says what it holds); the first
        call writes nothing."""
        prev = self._prev
        if prev is None:
            return self.sample(s)
        i = self._next_err
        if i == len(self._err):
            self._err, i = self.errors.static_record(self.block).tolist(), 0
        self._next_err = i + 1
        self._prev, out = increment_record(s, prev, self._lever_arg, self._err[i], self._g_dt,
                                           self.dt, sensordata, acc, gyro, record, row)  # fmt: skip
        return out
