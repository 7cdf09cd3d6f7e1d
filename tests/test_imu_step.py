"""The navigation loop's fused IMU-only step: the compiled call against its oracle, to the bit,
and the EKF mission the same with it, on its oracle, and without it."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from uuv_mujoco.mission import imu_step, run_mission
from uuv_mujoco.mission.imu_step import ROW, ROW_WIDTH, ImuStep, imu_step_python
from uuv_mujoco.paths import default_scenario
from uuv_mujoco.scenario import load_scenario
from uuv_mujoco.sensors.imu_increment import RECORD_ROW, increment_python
from uuv_mujoco.vehicle.simulator import VehicleState


def test_the_kernel_is_built() -> None:
    assert imu_step.KERNEL == "c"
    assert imu_step.imu_step.__module__ == "uuv_mujoco.mission._imu_step"


def _rotation(rng: np.random.Generator) -> tuple[float, ...]:
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return tuple((q * np.sign(np.linalg.det(q))).ravel().tolist())


def _vec(rng: np.random.Generator, scale: float = 1.0) -> tuple[float, ...]:
    return tuple((scale * rng.standard_normal(3)).tolist())


def _state(rng: np.random.Generator, t: float) -> VehicleState:
    x = rng.standard_normal(12)
    x[3:6] *= 2.0  # angles up to a few rad: both signs of the quaternion's dw
    return VehicleState(t, *x.tolist())


@pytest.mark.parametrize("lever", [None, (0.3, -0.05, 0.1)])
@pytest.mark.parametrize("addresses", [(0, 3), (-1, 2), (-1, -1)])
def test_the_kernel_equals_its_oracle_to_the_bit(lever, addresses) -> None:
    rng = np.random.default_rng(19)
    acc, gyro = addresses
    n = 60
    bufs = {k: (bytearray(RECORD_ROW.size * n), bytearray(ROW.size * n)) for k in ("c", "py")}
    hists: dict[str, list[float]] = {"c": [], "py": []}
    prev = increment_python(_state(rng, 0.0), None, lever, None, 0.098, 0.01)[0]
    for k in range(n):
        dt = 0.01 if k % 3 else float(rng.uniform(1e-3, 0.1))
        s = _state(rng, 0.01 * (k + 1))
        if k % 5 == 0:  # slow enough for the series branch of Exp
            s = s._replace(phi=0.0, theta=0.0, psi=0.0)
            prev = increment_python(s._replace(u=0.1), None, lever, None, 0.098, dt)[0]
        R = _rotation(rng)
        args = (
            s, prev, lever, tuple(rng.standard_normal(6).tolist()), 9.8 * dt, dt,
            rng.standard_normal(9), acc, gyro,
        )  # fmt: skip
        filt = (_vec(rng), _vec(rng), R, _vec(rng, 1e-3), _vec(rng, 1e-2), 9.8 * dt)
        tail = tuple(rng.standard_normal(ROW_WIDTH - 10).tolist())
        sched = (1e-6 * dt, dt, VehicleState)
        log = k % 4 != 0  # rows None: no log row written
        out = {}
        for key, fn in (("c", imu_step.imu_step), ("py", imu_step_python)):
            record, rows = bufs[key]
            out[key] = fn(*args, record, k, *filt, hists[key], rows if log else None, k, tail,
                          *sched)  # fmt: skip
        assert out["c"] == out["py"] and repr(out["c"]) == repr(out["py"])  # -0.0 too
        est = out["c"][-1]
        assert type(est) is VehicleState and est.t is s.t
        assert all(type(x) is float for x in est)
        assert hists["c"] == hists["py"] and len(hists["c"]) == 12 * (k + 1)
        prev = out["c"][0]
    assert bufs["c"][0] == bufs["py"][0]  # the IMU records (NaN where a sensor is absent)
    assert bufs["c"][1] == bufs["py"][1]  # the log rows
    assert any(np.frombuffer(bufs["c"][1], dtype=float) != 0.0)


def test_the_kernel_checks_its_buffers_before_writing() -> None:
    rng = np.random.default_rng(2)
    s = _state(rng, 0.01)
    prev = increment_python(s, None, None, None, 0.098, 0.01)[0]
    z3 = (0.0, 0.0, 0.0)
    hist: list[float] = []
    record, rows = bytearray(RECORD_ROW.size), bytearray(ROW.size)

    def call(rec: bytearray, row: int, log: bytearray | None, log_row: int) -> object:
        return imu_step.imu_step(s, prev, None, (0.0,) * 6, 0.098, 0.01, np.zeros(6), 0, 3,
                                 rec, row, z3, z3, _rotation(rng), z3, z3, 0.098, hist, log,
                                 log_row, (0.0,) * 16, 1e-8, 0.01, VehicleState)  # fmt: skip

    for bad in ((record, 1, rows, 0), (record, 0, rows, 1), (record, -1, None, 0),
                (bytes(RECORD_ROW.size), 0, None, 0)):  # fmt: skip
        with pytest.raises((IndexError, BufferError, TypeError)):
            call(*bad)
    with pytest.raises(IndexError):  # sensordata too short for the gyro's address
        imu_step.imu_step(s, prev, None, (0.0,) * 6, 0.098, 0.01, np.zeros(5), 0, 3, record, 0,
                          z3, z3, _rotation(rng), z3, z3, 0.098, hist, None, 0, (), 1e-8, 0.01,
                          VehicleState)  # fmt: skip
    assert hist == [] and record == bytes(len(record)) and rows == bytes(len(rows))
    with pytest.raises(TypeError, match="24 arguments"):
        imu_step.imu_step(s)
    assert call(record, 0, rows, 0)[-1].t == 0.01 and len(hist) == 12


def _flight(sc: object) -> tuple[dict, dict, np.ndarray]:
    r = run_mission(sc)  # type: ignore[arg-type]
    return r.navigation, r.sensors, r.log.data


def test_the_ekf_mission_flies_the_same_with_and_without_the_fused_step(monkeypatch) -> None:
    # The compiled step, ImuStep in Python on the compiled kernel and on its oracle, and the
    # usual path alone: the same flight, to the bit.
    sc = load_scenario(default_scenario("paper_mission_ekf"))
    sc = dataclasses.replace(sc, timing=dataclasses.replace(sc.timing, time_limit=30.0))
    made: list[object] = []
    calls = {"fused": 0, "aiding": 0}
    call = ImuStep.__call__

    def make(*args: object) -> object:
        made.append(imu_step.fused_step(*args))  # type: ignore[arg-type]
        return made[-1]

    def counted(self: ImuStep, s: VehicleState, aiding: bool = False) -> VehicleState | None:
        est = call(self, s, aiding)
        calls["aiding" if aiding else "fused"] += est is not None
        return est

    monkeypatch.setattr("uuv_mujoco.mission.navigation_loop.fused_step", make)
    compiled = _flight(sc)
    assert isinstance(made[-1], functools.partial) and made[-1].func is imu_step.step
    monkeypatch.setattr(ImuStep, "__call__", counted)
    monkeypatch.setattr("uuv_mujoco.mission.navigation_loop.fused_step", ImuStep)
    python = _flight(sc)
    assert calls["fused"] > 2500 and calls["aiding"] > 250  # of 3000 steps, 300 aided
    monkeypatch.setattr("uuv_mujoco.mission.navigation_loop.fused_step", make)
    monkeypatch.setattr("uuv_mujoco.mission.imu_step.imu_step", imu_step_python)
    oracle = _flight(sc)
    assert isinstance(made[-1], ImuStep)
    monkeypatch.setattr("uuv_mujoco.mission.navigation_loop.fused_step", lambda *a: None)
    plain = _flight(sc)
    for other in (python, oracle, plain):
        for a, b in zip(compiled[:2], other[:2], strict=True):
            assert a.keys() == b.keys()
            for key in a:
                assert np.array_equal(a[key], b[key], equal_nan=True), key
        assert np.array_equal(compiled[2], other[2], equal_nan=True)
