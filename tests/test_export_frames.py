"""NED/FRD -> ENU/FLU (ROS REP 103/105, Foxglove) in uuv_mujoco.frames, on known poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uuv_mujoco import frames

DEG = math.pi / 180


def test_ned_heading_90_is_enu_yaw_0() -> None:
    # Heading east (NED psi = 90 deg) is ENU yaw 0: the identity attitude.
    q = frames.quat_enu_flu_from_euler(0.0, 0.0, 90 * DEG)
    assert np.allclose(q, [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    # Heading north is ENU yaw +90 deg (about up); heading west is yaw 180 deg.
    s = math.sqrt(0.5)
    assert np.allclose(frames.quat_enu_flu_from_euler(0.0, 0.0, 0.0), [s, 0, 0, s])
    assert np.allclose(np.abs(frames.quat_enu_flu_from_euler(0.0, 0.0, -90 * DEG)), [0, 0, 0, 1])


def test_nose_up_is_negative_enu_pitch_and_starboard_roll_is_positive() -> None:
    # Heading east, nose up 10 deg: FLU pitch is about +y (left), so nose up is -10 deg.
    q = frames.quat_enu_flu_from_euler(0.0, 10 * DEG, 90 * DEG)
    assert np.allclose(q, [math.cos(-5 * DEG), 0, math.sin(-5 * DEG), 0])
    forward = frames.matrix_from_quat(q) @ [1.0, 0.0, 0.0]
    assert forward[2] > 0  # the nose points up
    # Heading east, rolled 20 deg to starboard (right side down): FLU roll is +20 deg
    # about forward, and the left (port) side comes up.
    q = frames.quat_enu_flu_from_euler(20 * DEG, 0.0, 90 * DEG)
    left = frames.matrix_from_quat(q) @ [0.0, 1.0, 0.0]
    assert left[2] == pytest.approx(math.sin(20 * DEG))


def test_positions_and_body_vectors() -> None:
    assert frames.ned_to_enu([10.0, 2.0, 5.0]).tolist() == [2.0, 10.0, -5.0]
    assert frames.enu_to_ned(frames.ned_to_enu([10.0, 2.0, 5.0])).tolist() == [10.0, 2.0, 5.0]
    assert frames.frd_to_flu([1.0, 0.5, 0.2]).tolist() == [1.0, -0.5, -0.2]
    pts = np.arange(12.0).reshape(4, 3)
    assert np.array_equal(frames.ned_to_enu(pts)[:, 0], pts[:, 1])


def test_the_vectorised_quaternion_is_the_rotation_of_a_r_b() -> None:
    # Against the matrix route A R_nb B and a body vector carried both ways.
    rng = np.random.default_rng(3)
    angles = rng.uniform([-0.6, -0.6, -math.pi], [0.6, 0.6, math.pi], size=(50, 3))
    qs = frames.quat_enu_flu_from_euler(angles[:, 0], angles[:, 1], angles[:, 2])
    assert qs.shape == (50, 4) and np.all(qs[:, 0] >= 0)
    for (phi, theta, psi), q in zip(angles, qs, strict=True):
        R_nb = frames.rotation_ned_from_euler(phi, theta, psi)
        R = frames.rotation_enu_flu_from_ned(R_nb)
        assert np.allclose(frames.matrix_from_quat(q), R, atol=1e-12)
        v_frd = rng.normal(size=3)
        assert np.allclose(R @ frames.frd_to_flu(v_frd), frames.ned_to_enu(R_nb @ v_frd))
