"""The compiled per-sample kernels against their Python oracles, to the bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from navigation import ImuErrorModel, eskf_gain, ins_mechanisation
from navigation.eskf_transition import (
    _Interval,
    assemble_transition,
    assemble_transition_python,
)
from navigation.ins_mechanisation import predict_python
from uuv_mujoco.mission import run_mission
from uuv_mujoco.mission.imu_step import imu_step_python
from uuv_mujoco.paths import default_scenario
from uuv_mujoco.scenario import load_scenario
from uuv_mujoco.sensors import imu_increment
from uuv_mujoco.sensors.imu_increment import (
    RECORD_ROW,
    RECORD_WIDTH,
    increment_python,
    increment_record_python,
)
from uuv_mujoco.vehicle.simulator import VehicleState


def test_the_kernels_are_built() -> None:
    # pip install builds both; a source tree without it falls back to the oracles.
    assert ins_mechanisation.KERNEL == "c"
    assert eskf_gain.update_scalar.__module__ == "navigation._ins"
    assert assemble_transition.__module__ == "navigation._ins"
    assert imu_increment.KERNEL == "c"


def _rotation(rng: np.random.Generator) -> tuple[float, ...]:
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return tuple((q * np.sign(np.linalg.det(q))).ravel().tolist())


@pytest.mark.parametrize("with_dr", [False, True])
def test_predict_kernel_equals_its_oracle_to_the_bit(with_dr: bool) -> None:
    rng = np.random.default_rng(3)
    for k in range(2000):
        # Small increments (the series branch of Exp) and large ones (Rodrigues).
        scale = 1e-3 if k % 2 else 0.5
        vec = [tuple(rng.standard_normal(3).tolist()) for _ in range(5)]
        th = tuple((scale * rng.standard_normal(3)).tolist())
        dr = vec[4] if with_dr else None
        args = (vec[0], vec[1], _rotation(rng), vec[2], vec[3], th, vec[4], dr,
                float(rng.uniform(1e-3, 0.1)), float(rng.uniform(0.0, 1.0)))  # fmt: skip
        h_c: list[float] = []
        h_py: list[float] = []
        out_c = ins_mechanisation.predict(*args, h_c)
        out_py = predict_python(*args, h_py)
        assert out_c == out_py
        assert h_c == h_py and len(h_c) == 12


def test_the_cached_navigation_state_equals_the_state_recomputed() -> None:
    # predict hands navigation_state its body velocity and angles; an update invalidates them.
    from navigation import ErrorStateEKF, initial_covariance

    imu = ImuErrorModel.tactical()
    f = ErrorStateEKF(np.zeros(3), np.array([1.0, 0.1, 0.0]), np.eye(3),
                      initial_covariance(0.2, 0.05, 0.01, 0.03, imu), imu, 9.8)  # fmt: skip
    rng = np.random.default_rng(4)
    for k in range(200):
        f.predict(tuple((1e-3 * rng.standard_normal(3)).tolist()), (0.01, 0.0, 0.098), 0.01)
        if k % 7 == 0:
            f.update_depth(f.position[2] + 0.05, 0.01)
        cached = f.navigation_state()
        f._nav = None
        assert cached == f.navigation_state()


def test_predict_kernel_names_a_bad_input() -> None:
    z3, z9 = (0.0,) * 3, (0.0,) * 9
    with pytest.raises(ValueError, match="rotation"):
        ins_mechanisation.predict(z3, z3, z3, z3, z3, z3, z3, None, 0.01, 0.1, [])
    with pytest.raises(TypeError, match="hist"):
        ins_mechanisation.predict(z3, z3, z9, z3, z3, z3, z3, None, 0.01, 0.1, ())


def _covariance(rng: np.random.Generator, n: int) -> np.ndarray:
    A = rng.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("n", [15, 18])
def test_update_kernels_equal_their_numpy_references(n: int) -> None:
    rng = np.random.default_rng(11)
    accepted = 0
    for k in range(400):
        P = _covariance(rng, n)
        y = float(rng.standard_normal()) * (0.1 if k % 3 else 30.0)  # some fail the gate
        if k % 2:
            args = (2, (1.0,) if k % 4 == 1 else (0.7,), 0.3, y, 10.0)
            kernel, reference = eskf_gain.update_scalar, eskf_gain.update_scalar_python
        else:
            m = 3 if k % 4 == 0 else 6
            H = None if k % 8 == 0 else np.ascontiguousarray(rng.standard_normal((3, m)))
            R = _covariance(rng, 3).tolist()
            args = (3, H, R, tuple(rng.standard_normal(3).tolist()), 40.0)
            kernel, reference = eskf_gain.update_vector3, eskf_gain.update_vector3_python
        P_c, P_py = P.copy(), P.copy()
        nis_c, dx_c = kernel(P_c, *args)
        nis_py, dx_py = reference(P_py, *args)
        assert nis_c == pytest.approx(nis_py, rel=1e-12)
        assert (dx_c is None) == (dx_py is None)
        if dx_c is not None:
            accepted += 1
            np.testing.assert_allclose(dx_c, dx_py, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(P_c, P_py, rtol=1e-11, atol=1e-12 * float(np.abs(P).max()))
    assert 100 < accepted < 400  # both branches of the gate


def test_the_scalar_update_kernel_is_exact_for_one_column() -> None:
    # One nonzero H column: elementwise arithmetic only, the same bits as numpy's.
    rng = np.random.default_rng(2)
    P = _covariance(rng, 18)
    P_c, P_py = P.copy(), P.copy()
    assert eskf_gain.update_scalar(P_c, 2, (1.0,), 0.3, 0.1, 10.0) == (
        eskf_gain.update_scalar_python(P_py, 2, (1.0,), 0.3, 0.1, 10.0)
    )
    assert np.array_equal(P_c, P_py)


def test_update_kernels_name_a_bad_input() -> None:
    with pytest.raises(ValueError, match="P"):
        eskf_gain.update_scalar(np.eye(3)[:, :2].copy(), 0, (1.0,), 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="j0"):
        eskf_gain.update_scalar(np.eye(3), 2, (1.0, 0.0, 0.0), 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="H"):
        eskf_gain.update_vector3(np.eye(6), 0, np.zeros((2, 3)), np.eye(3).tolist(), (0, 0, 0), 1)


@pytest.mark.parametrize(("n", "size"), [(1, 15), (10, 15), (10, 18), (7, 18)])
def test_transition_kernel_equals_its_reference(n: int, size: int) -> None:
    rng = np.random.default_rng(n + size)
    imu = ImuErrorModel.tactical()
    c = _Interval(n, 0.01, imu, 1e-12, size)
    for k in range(50):
        hist: list[float] = []
        for _ in range(n):
            hist += [*_rotation(rng), *(0.01 * rng.standard_normal(3)).tolist()]
        G = None if k % 2 else _rotation(rng)
        RN = _rotation(rng)
        F_c, F_py = c.F0.copy(), c.F0.copy()
        assemble_transition(F_c, c.index, c.W, hist, G, RN, c.gn)
        assemble_transition_python(F_py, c.index, c.W, hist, G, RN, c.gn)
        np.testing.assert_allclose(F_c, F_py, rtol=1e-12, atol=1e-15)
        assert not np.array_equal(F_c, c.F0)


def _state(rng: np.random.Generator, t: float) -> VehicleState:
    x = rng.standard_normal(12)
    x[3:6] *= 2.0  # angles up to a few rad: both signs of dw
    return VehicleState(t, *x.tolist())


@pytest.mark.parametrize("lever", [None, (0.3, -0.05, 0.1)])
def test_imu_increment_kernel_equals_its_oracle_to_the_bit(lever) -> None:
    rng = np.random.default_rng(5)
    prev_c = prev_py = None
    for k in range(2000):
        s = _state(rng, 0.01 * k)
        if k % 7 == 3:  # no rotation at all: the n = 0 branch
            s = s._replace(phi=0.0, theta=0.0, psi=0.0)
            prev_c = prev_py = increment_python(s, None, lever, None, 0.098, 0.01)[0]
        err = tuple(rng.standard_normal(6).tolist())
        prev_c, out_c = imu_increment.increment(s, prev_c, lever, err, 0.098, 0.01)
        prev_py, out_py = increment_python(s, prev_py, lever, err, 0.098, 0.01)
        assert prev_c == prev_py
        assert out_c == out_py
        assert (out_c is None) == (k == 0)


@pytest.mark.parametrize("addresses", [(0, 3), (5, 1), (-1, 2), (-1, -1)])
def test_imu_increment_record_kernel_equals_its_oracle_to_the_bit(addresses) -> None:
    rng = np.random.default_rng(8)
    acc, gyro = addresses
    lever = (0.3, -0.05, 0.1)
    s0 = _state(rng, 0.0)
    prev_c = prev_py = increment_python(s0, None, lever, None, 0.098, 0.01)[0]
    rows = 40
    rec_c, rec_py = bytearray(RECORD_ROW.size * rows), bytearray(RECORD_ROW.size * rows)
    for k in range(rows):
        s = _state(rng, 0.01 * (k + 1))
        err = tuple(rng.standard_normal(6).tolist())
        sensordata = rng.standard_normal(9)
        args = (lever, err, 0.098, 0.01, sensordata, acc, gyro)
        prev_c, out_c = imu_increment.increment_record(s, prev_c, *args, rec_c, k)
        prev_py, out_py = increment_record_python(s, prev_py, *args, rec_py, k)
        assert (prev_c, out_c) == (prev_py, out_py)
        # The record: the time, the increments, the raw sensors in FRD (NaN where absent).
        row = np.frombuffer(rec_c, dtype=float)[RECORD_WIDTH * k : RECORD_WIDTH * (k + 1)]
        expected_raw = [
            [math.nan] * 3 if i < 0 else [sensordata[i], -sensordata[i + 1], -sensordata[i + 2]]
            for i in (acc, gyro)
        ]
        np.testing.assert_array_equal(
            row, [s.t, *out_py[0], *out_py[1], *expected_raw[0], *expected_raw[1], *out_py[2],
                  *out_py[3]]
        )  # fmt: skip
    assert bytes(rec_c) == bytes(rec_py)
    with pytest.raises(IndexError):
        imu_increment.increment_record(s, prev_c, *args, rec_c, rows)  # past the buffer's end
    with pytest.raises(IndexError):  # sensordata too short for the address
        imu_increment.increment_record(s, prev_c, lever, err, 0.098, 0.01, np.zeros(4), 2, -1,
                                       rec_c, 0)  # fmt: skip


def test_imu_increment_takes_numpy_scalars() -> None:
    s = VehicleState(*np.linspace(0.1, 1.3, 13))  # a 6-DOF state's numpy floats
    prev = increment_python(s, None, None, None, 0.098, 0.01)[0]
    args = (s._replace(x=np.float64(2.0)), prev, None, (0.0,) * 6, 0.098, 0.01)
    assert imu_increment.increment(*args) == increment_python(*args)
    assert all(type(v) is float for v in imu_increment.increment(*args)[0])
    assert not math.isnan(imu_increment.increment(*args)[1][0][0])


def test_an_ekf_mission_on_the_oracles_flies_the_same(monkeypatch) -> None:
    # Bit for bit through the mechanisation and the IMU; to round-off through the updates.
    sc = load_scenario(default_scenario("paper_mission_ekf"))
    sc = dataclasses.replace(sc, timing=dataclasses.replace(sc.timing, time_limit=30.0))
    compiled = run_mission(sc)
    monkeypatch.setattr("navigation.eskf._predict", predict_python)
    monkeypatch.setattr("uuv_mujoco.sensors.imu.increment", increment_python)
    monkeypatch.setattr("uuv_mujoco.sensors.imu.increment_record", increment_record_python)
    monkeypatch.setattr("uuv_mujoco.mission.imu_step.imu_step", imu_step_python)
    monkeypatch.setattr("navigation.eskf_updates.update_scalar", eskf_gain.update_scalar_python)
    monkeypatch.setattr("navigation.eskf_updates.update_vector3", eskf_gain.update_vector3_python)
    monkeypatch.setattr("navigation.eskf.assemble_transition", assemble_transition_python)
    oracle = run_mission(sc)
    for key, value in compiled.navigation.items():
        np.testing.assert_allclose(value, oracle.navigation[key], rtol=1e-9, atol=1e-12,
                                   err_msg=key)  # fmt: skip
    np.testing.assert_allclose(compiled.log.column("x"), oracle.log.column("x"), atol=1e-9)
