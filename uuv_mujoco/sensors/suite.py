"""The vehicle's sensor suite: every sensor at its own rate, sampled at control steps.

Call ``SensorSuite.sample(state)`` once per control step with the true state (including the
initial one at t = 0). A sensor of period T fires at the first control step at or after each
multiple of T (one firing even if a step jumps past several). The IMU period must be a whole
multiple of the control period. Each sensor has its own ``numpy.random.Generator``, from
``SeedSequence(seed, spawn_key=(key,))`` with a fixed key per sensor (the same as
``SeedSequence(seed).spawn(5)[key]``), so turning one sensor on or off leaves the others'
noise unchanged, and the same seed gives identical measurements.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import mujoco
import numpy as np

from ..vehicle.simulator import VehicleState
from .config import SensorsConfig
from .depth import Depth, Heading
from .dvl import N_BEAMS, Dvl, DvlSample, site_frame_body
from .fix import Fix, FixSample
from .imu import Imu
from .imu_increment import RECORD_ROW

IMU_SITE, DVL_SITE = "imu", "dvl"
IMU_ACCELEROMETER, IMU_GYRO = "imu_accelerometer", "imu_gyro"
SEED_KEYS = {"imu": 0, "dvl": 1, "depth": 2, "heading": 3, "fix": 4}


def sensor_rng(seed: int, name: str) -> np.random.Generator:
    """The generator of one sensor, independent of which other sensors are on."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(SEED_KEYS[name],)))


class ImuSample(NamedTuple):
    """One IMU sample. The vectors are tuples of 3 floats (cheap to build per step; the filter
    takes any sequence, ``np.asarray`` makes an array)."""

    delta_theta: tuple[float, float, float]  # rad, body FRD at the interval's start
    delta_v: tuple[float, float, float]  # m/s, body FRD at the interval's start
    dt: float  # the interval, ending at Measurements.t
    accelerometer_raw: tuple[float, float, float]  # m/s^2 FRD, sensordata (one physics step old)
    gyro_raw: tuple[float, float, float]  # rad/s FRD, sensordata (one physics step old)
    delta_r: tuple[float, float, float] | None = None  # m, position increment (imu.py)
    rate: tuple[float, float, float] | None = None  # rad/s, angular rate at the sample time


class Measurements(NamedTuple):
    """What fired at this control step (None: that sensor did not fire or has no value)."""

    t: float
    imu: ImuSample | None = None
    dvl: DvlSample | None = None
    depth: float | None = None
    heading: float | None = None
    fix: FixSample | None = None


class _Schedule:
    """Due at the first step at or after each multiple of ``period``; ``tol`` (a millionth of
    a control step) absorbs the rounding of MjData.time, a sum of physics steps. Due when
    ``t >= at`` (``at`` = the next multiple - tol); ``advance(t)`` after each firing."""

    def __init__(self, period: float, control_dt: float):
        self.period, self.at = period, -math.inf
        self.tol = 1e-6 * control_dt

    def advance(self, t: float) -> None:
        self.at = (math.floor((t + self.tol) / self.period) + 1) * self.period - self.tol


Vec3 = tuple[float, float, float]

# Builds a NamedTuple from a tuple of its fields, the same object as ``Cls(*fields)`` without
# the Python-level ``__new__`` call (the per-step path is a few microseconds).
_new = tuple.__new__


def _site(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)


def _sensor_address(model: mujoco.MjModel, name: str) -> int:
    """Where a 3-vector sensor starts in sensordata; -1 if the model has no such sensor."""
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    if i < 0:
        return -1
    if int(model.sensor_dim[i]) != 3:
        raise ValueError(f"sensors.imu: the model's {name!r} sensor is not a 3-vector")
    return int(model.sensor_adr[i])


class SensorSuite:
    """All the configured sensors of one run, and their records for ``sensors.npz``."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        hull_body_id: int,
        config: SensorsConfig,
        seed: int,
        control_dt: float,
        gravity: float,
    ):
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"sensors.seed: must be an integer >= 0, got {seed!r}")
        if not (control_dt > 0 and math.isfinite(control_dt)):
            raise ValueError(f"control_dt: must be > 0, got {control_dt!r}")
        if not (gravity >= 0 and math.isfinite(gravity)):
            raise ValueError(f"gravity: must be >= 0, got {gravity!r}")
        self.config, self.data = config, data
        self._sensordata = data.sensordata  # a view of MjData's buffer, fetched once
        self.imu: Imu | None = None
        self.dvl: Dvl | None = None
        self.depth = Depth(config.depth, sensor_rng(seed, "depth")) if config.depth else None
        self.heading = (
            Heading(config.heading, sensor_rng(seed, "heading")) if config.heading else None
        )
        self.fix = Fix(config.fix, sensor_rng(seed, "fix")) if config.fix else None
        self._due: dict[str, _Schedule] = {}
        # One flat tuple per firing (see _COLUMNS), turned into arrays once, by records().
        self._rec: dict[str, list[tuple]] = {name: [] for name in _COLUMNS}
        self._acc_at = self._gyro_at = -1  # the IMU sensors' sensordata addresses (-1: absent)
        if config.imu is not None:
            ratio = (1.0 / config.imu.rate_hz) / control_dt
            if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
                raise ValueError(
                    f"sensors.imu.rate_hz: the IMU period 1/{config.imu.rate_hz:g} s must be a "
                    f"whole multiple of the control period {control_dt:g} s"
                )
            site = _site(model, IMU_SITE)
            lever = site_frame_body(model, site)[0] if site >= 0 else np.zeros(3)
            dt = round(ratio) * control_dt
            self.imu = Imu(config.imu.error_model(), dt, gravity, sensor_rng(seed, "imu"), lever)
            self._due["imu"] = _Schedule(dt, control_dt)
            self._imu_dt = dt
            self._acc_at = _sensor_address(model, IMU_ACCELEROMETER)
            self._gyro_at = _sensor_address(model, IMU_GYRO)
        if config.dvl is not None:
            site = _site(model, DVL_SITE)
            if site < 0:
                raise ValueError(f"sensors.dvl: the model has no {DVL_SITE!r} site")
            self.dvl = Dvl(model, data, hull_body_id, site, config.dvl, sensor_rng(seed, "dvl"))
        for name in ("dvl", "depth", "heading", "fix"):
            c = getattr(config, name)
            if c is not None:
                self._due[name] = _Schedule(1.0 / c.rate_hz, control_dt)
        self._imu_due = self._due.get("imu")
        # The IMU's rows, packed doubles in a buffer that doubles when full (no object per
        # sample outlives it, which keeps the garbage collector's passes cheap).
        self._imu_buf = bytearray(RECORD_ROW.size * 1024)
        self._imu_n = 0
        self._dvl_due = self._due.get("dvl")
        self._depth_due = self._due.get("depth")
        self._heading_due = self._due.get("heading")
        self._fix_due = self._due.get("fix")
        self._others_at = -math.inf  # the first time any sensor but the IMU is due

    @property
    def last_dvl(self) -> tuple | None:
        """The last DVL record (t, velocity x3, lock, ranges x4, altitude), or None."""
        rows = self._rec.get("dvl")
        return rows[-1] if rows else None

    def aiding_due(self, t: float) -> bool:
        """Whether a sensor other than the IMU fires at a step at time ``t``."""
        return t >= self._others_at

    def sample_imu(self, state: VehicleState) -> tuple[Vec3, Vec3, Vec3, Vec3] | None:
        """The IMU alone, if due (and not the first sample): (delta_theta, delta_v, delta_r,
        rate), recorded. For a step where ``aiding_due`` is False; ``sample`` calls it too."""
        t = state.t
        due = self._imu_due
        if due is None or t < due.at:
            return None
        due.advance(t)
        buf, n = self._imu_buf, self._imu_n
        if (n + 1) * RECORD_ROW.size > len(buf):
            buf.extend(bytes(len(buf)))
        inc = self.imu.sample_record(state, self._sensordata, self._acc_at, self._gyro_at, buf, n)  # type: ignore[union-attr]
        if inc is None:
            return None
        self._imu_n = n + 1
        return inc

    def sample(self, state: VehicleState) -> Measurements:
        """Fire the sensors due at this control step and record what they measured."""
        t = float(state.t)
        imu = None
        n = self._imu_n
        inc = self.sample_imu(state)
        if inc is not None:
            raw = RECORD_ROW.unpack_from(self._imu_buf, n * RECORD_ROW.size)
            imu = _new(ImuSample, (*inc[:2], self._imu_dt, raw[7:10], raw[10:13], *inc[2:]))
        if t < self._others_at:  # none of the slower sensors is due: the usual step
            return _new(Measurements, (t, imu, None, None, None, None))
        return self._sample_aiding(state, t, imu)

    def _sample_aiding(self, state: VehicleState, t: float, imu: ImuSample | None) -> Measurements:
        """The slower sensors due at this step (kept out of ``sample``'s short path)."""
        rec = self._rec
        dvl = fix = None
        depth = heading = None
        due = self._dvl_due
        if due is not None and t >= due.at:
            due.advance(t)
            dvl = self.dvl.sample(state)
            rec["dvl"].append(
                (t, *dvl.velocity_body.tolist(), dvl.lock, *dvl.ranges.tolist(), dvl.altitude)
            )
        due = self._depth_due
        if due is not None and t >= due.at:
            due.advance(t)
            depth = self.depth.sample(state)
            rec["depth"].append((t, depth))
        due = self._heading_due
        if due is not None and t >= due.at:
            due.advance(t)
            heading = self.heading.sample(state)
            rec["heading"].append((t, heading))
        due = self._fix_due
        if due is not None and t >= due.at:
            due.advance(t)
            fix = self.fix.sample(state)
            if fix is not None:
                rec["fix"].append((t, *fix.position.tolist(), *fix.sd.tolist()))
        self._others_at = min(
            (d.at for d in (self._dvl_due, self._depth_due, self._heading_due, self._fix_due)
             if d is not None), default=math.inf
        )  # fmt: skip
        return _new(Measurements, (t, imu, dvl, depth, heading, fix))

    def records(self) -> dict[str, np.ndarray]:
        """Every key of ``sensors.npz`` (empty arrays for a sensor that is off)."""
        out = {}
        for name, columns in _COLUMNS.items():
            width = sum(1 if w is None else w for _, _, w in columns)
            rows = self._rec[name]
            if name == "imu":  # already flat
                n = self._imu_n * width
                table = np.frombuffer(self._imu_buf, dtype=float, count=n).reshape(-1, width)
            else:
                flat = itertools.chain.from_iterable(rows)
                table = np.fromiter(flat, dtype=float, count=len(rows) * width).reshape(-1, width)
            i = 0
            for key, dtype, w in columns:
                if w is None:
                    out[key] = table[:, i].astype(dtype)
                    i += 1
                else:
                    out[key] = table[:, i : i + w].astype(dtype)
                    i += w
        return {key: out[key] for key in _KEYS}


# sensor -> its record's columns: (sensors.npz key, dtype, width or None for a scalar).
_COLUMNS: dict[str, tuple[tuple[str, type, int | None], ...]] = {
    "imu": (
        ("imu_t", float, None),
        ("imu_delta_theta", float, 3),
        ("imu_delta_v", float, 3),
        ("imu_accelerometer_raw", float, 3),
        ("imu_gyro_raw", float, 3),
        ("imu_delta_r", float, 3),
        ("imu_rate", float, 3),
    ),
    "dvl": (
        ("dvl_t", float, None),
        ("dvl_velocity", float, 3),
        ("dvl_lock", bool, None),
        ("dvl_ranges", float, N_BEAMS),
        ("dvl_altitude", float, None),
    ),
    "depth": (("depth_t", float, None), ("depth", float, None)),
    "heading": (("heading_t", float, None), ("heading", float, None)),
    "fix": (("fix_t", float, None), ("fix_position", float, 3), ("fix_sd", float, 3)),
}
# sensors.npz keys, in their order.
_KEYS = tuple(key for columns in _COLUMNS.values() for key, _, _ in columns)
