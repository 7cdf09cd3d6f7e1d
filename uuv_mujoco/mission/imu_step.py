"""The navigation loop's usual step, the IMU alone, in one compiled call.

At a control step where no aiding sensor fires, the EKF loop samples the IMU
(``Imu.sample_record``), runs the filter's mechanisation (``ErrorStateEKF.predict``) and logs
the estimate (``NavigationLoop._log_ekf``), some ten Python calls. ``ImuStep`` does the three
in one call of ``imu_step``: the compiled ``_imu_step`` (``KERNEL == "c"``), or else its oracle
``imu_step_python``, which chains the same Python references as those paths, in the same
order, so the flight is the same to the bit either way. The state stays in those objects
(``ImuStep`` reads and writes their attributes); the rare branches stay on their paths:
``ImuStep`` returns None (take the usual path) when the IMU is not due or an aiding sensor
is, at the first sample, when the IMU's error block is used up, at the filter's
re-orthonormalisation or a new dt, and when a buffer is full. The covariance propagation and
its read for the log (every ``COVARIANCE_EVERY`` steps) run after the call, in Python. At a
step where an aiding sensor fires, ``ImuStep(s, aiding=True)`` does the IMU and the
mechanisation only. ``fused_step`` hands the loop ``ImuStep.__call__`` done in C (``step``,
which saves its bytecode, not the kernel's work) when the kernel is compiled.

    imu_step(state, prev, lever | None, errors, g dt, dt, sensordata, acc, gyro, record, row,
             p, v, R, bg, ba, gdt, hist, rows | None, log_row, tail, tol, period, cls)
        -> (prev', p', v', R', delta_theta - bg dt, body velocity, euler, rate, at, estimate)

The first eleven arguments are ``increment_record``'s, the next seven ``predict``'s (with
``delta_theta``, ``delta_v`` and ``delta_r`` from the increment); ``at`` is the IMU
schedule's next time (``_Schedule.advance`` with ``tol`` and ``period``), ``estimate`` the
``cls`` (``VehicleState``) the loop returns; with ``rows`` the estimate's log row (its first
ten fields, then ``tail``) is written at row ``log_row``.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from navigation.eskf import _ORTHO_EVERY
from navigation.ins_mechanisation import predict_python

from ..sensors.imu_increment import RECORD_ROW, increment_record_python
from ..vehicle.simulator import VehicleState

if TYPE_CHECKING:
    from navigation import ErrorStateEKF

# A log row: t, position, euler, body velocity, position_cov (9), gyro and accel bias, lock.
ROW_WIDTH = 26
ROW = struct.Struct(f"{ROW_WIDTH}d")

# Builds a NamedTuple from a tuple of its fields without the Python-level __new__ call.
_new = tuple.__new__


def imu_step_python(
    s: Sequence[float], prev: Sequence[float], lever: Sequence[float] | None,
    errors: Sequence[float], g_dt: float, dt: float, sensordata: Sequence[float], acc: int,
    gyro: int, record: bytearray, row: int, p: Sequence[float], v: Sequence[float],
    R: Sequence[float], bg: Sequence[float], ba: Sequence[float], gdt: float, hist: list[float],
    rows: bytearray | None, log_row: int, tail: Sequence[float], tol: float, period: float,
    cls: type,
) -> tuple[Any, ...]:  # fmt: skip
    prev2, (dth, dv, dr, rate) = increment_record_python(
        s, prev, lever, errors, g_dt, dt, sensordata, acc, gyro, record, row
    )
    pn, vn, Rn, dth_c, body, euler = predict_python(p, v, R, bg, ba, dth, dv, dr, dt, gdt, hist)
    at = (math.floor((s[0] + tol) / period) + 1) * period - tol
    wx, wy, wz = rate
    est = _new(cls, (s[0], *pn, *euler, *body, wx - bg[0], wy - bg[1], wz - bg[2]))
    if rows is not None:
        ROW.pack_into(rows, log_row * ROW.size, *est[:10], *tail)
    return prev2, pn, vn, Rn, dth_c, body, euler, rate, at, est


try:
    from ._imu_step import imu_step, step

    KERNEL = "c"
except ImportError:  # not built: the oracle, at Python speed
    imu_step = imu_step_python
    step = None
    KERNEL = "python"
_COMPILED = imu_step


def fused_step(
    loop: Any, f: ErrorStateEKF, covariance_every: int
) -> Callable[..., VehicleState | None]:
    """``ImuStep(loop, f, covariance_every)`` (``loop`` a NavigationLoop, typed Any: its module
    imports this one); with the compiled kernel (and ``imu_step`` not patched: the tests fly
    the oracle) its ``__call__`` done in C, by ``step``, which reads and writes the same
    attributes in the same order."""
    fused = ImuStep(loop, f, covariance_every)
    if step is None or imu_step is not _COMPILED:
        return fused
    return functools.partial(step, fused.context())


class ImuStep:
    """One IMU-only step of ``loop`` with the EKF ``f``: the estimate, or None for the usual
    path (nothing changed then). With ``aiding`` (a step where an aiding sensor fires) the IMU
    and the mechanisation only: the caller samples the others, updates and logs."""

    def __init__(self, loop: Any, f: ErrorStateEKF, covariance_every: int):
        suite = loop.suite
        assert suite.imu is not None and suite._imu_due is not None
        self.loop, self.f, self.suite, self.imu = loop, f, suite, suite.imu
        self.due = suite._imu_due
        self.dt = self.imu.dt
        self.every = covariance_every

    def context(self) -> tuple[Any, ...]:
        """``step``'s first argument: the objects, and what stays fixed over the flight."""
        imu, suite, loop, due = self.imu, self.suite, self.loop, self.due
        return (suite, imu, self.f, loop, due, imu._lever_arg, imu._g_dt, self.dt,
                suite._sensordata, suite._acc_at, suite._gyro_at, loop._rows, loop.capacity,
                due.tol, due.period, VehicleState, self.every, self.f._every12, _ORTHO_EVERY,
                RECORD_ROW.size)  # fmt: skip

    def __call__(self, s: VehicleState, aiding: bool = False) -> VehicleState | None:
        suite, imu, f, loop, due = self.suite, self.imu, self.f, self.loop, self.due
        t = s.t
        i, errors = imu._next_err, imu._err
        n, k = loop.n, suite._imu_n
        steps = f._steps + 1
        if ((not aiding and t >= suite._others_at) or t < due.at or imu._prev is None
                or i == len(errors) or steps % _ORTHO_EVERY == 0 or f._dt != self.dt
                or n >= loop.capacity
                or (k + 1) * RECORD_ROW.size > len(suite._imu_buf)):  # fmt: skip
            return None
        cov = not aiding and n % self.every == 0  # the log reads P: _log_ekf writes the row
        rows = None if cov or aiding else loop._rows
        imu._prev, f._p, f._v, f._R, f._dth, body, euler, loop._rate, due.at, est = imu_step(
            s, imu._prev, imu._lever_arg, errors[i], imu._g_dt, self.dt, suite._sensordata,
            suite._acc_at, suite._gyro_at, suite._imu_buf, k, f._p, f._v, f._R, f._bg, f._ba,
            f._gdt, f._hist, rows, n, loop._tail, due.tol, due.period, VehicleState,
        )  # fmt: skip
        imu._next_err = i + 1
        suite._imu_n = k + 1
        f._steps = steps
        f._nav = (body, euler)
        if len(f._hist) >= f._every12:
            f._propagate()
        if aiding:
            return est
        if cov:
            return loop._log_ekf(s, f, False)
        loop.n = n + 1
        return est
