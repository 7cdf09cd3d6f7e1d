"""The MuJoCo vehicle against the independent integration of Eq. 7 + Eq. 13."""

from __future__ import annotations

import numpy as np
import pytest

from uuv_mujoco.vehicle.model import VehicleConfig
from uuv_mujoco.vehicle.openloop import run_open_loop
from uuv_mujoco.vehicle.reference import simulate_reference
from uuv_mujoco.vehicle.simulator import Simulator

DURATION = 60.0
KNOTS = np.arange(0.0, DURATION, 0.5)
MANOEUVRES = {
    # theta stays 0: constant thrust, yaw torque varying.
    "horizontal": np.column_stack(
        [np.full_like(KNOTS, 150.0), 0 * KNOTS, 60 * np.sin(0.3 * KNOTS)]
    ),
    # psi stays constant: pitch torque varying.
    "vertical": np.column_stack([np.full_like(KNOTS, 150.0), 3 * np.sin(0.8 * KNOTS), 0 * KNOTS]),
    # Both, |theta| <= 0.10 rad.
    "combined": np.column_stack(
        [np.full_like(KNOTS, 60.0), 2 * np.sin(0.8 * KNOTS), 20 * np.sin(0.3 * KNOTS + 0.5)]
    ),
}


def deviation(name: str, config: VehicleConfig) -> tuple[float, float, np.ndarray]:
    taus = MANOEUVRES[name]
    rows = run_open_loop(KNOTS, taus, duration=DURATION, config=config)
    with Simulator(config) as sim:
        params = sim.params
    _, ref = simulate_reference(params, KNOTS, taus, 0.01, DURATION)
    pos = np.max(np.linalg.norm(rows[:, 1:4] - ref[:, 0:3], axis=1))
    ang = np.max(np.abs(rows[:, 4:6] - ref[:, 3:5]))
    return float(pos), float(ang), ref


@pytest.mark.parametrize("name", ["horizontal", "vertical"])
def test_planar_manoeuvres_match_the_reference(name: str) -> None:
    pos, ang, ref = deviation(name, VehicleConfig())
    assert pos <= 0.01 and ang <= 1e-3
    # The manoeuvre really moves: tens of metres and a real heading/pitch excursion.
    assert np.linalg.norm(np.diff(ref[:, :3], axis=0), axis=1).sum() > 30
    assert np.ptp(ref[:, 3 if name == "vertical" else 4]) > 0.1


def test_combined_manoeuvre_deviation_is_bounded() -> None:
    """Roll-locked rigid-body couplings (p = -r tan theta) that Eq. 13 drops."""
    pos, ang, ref = deviation("combined", VehicleConfig())
    assert np.max(np.abs(ref[:, 3])) <= 0.25
    assert 1e-3 < pos <= 2.0 and ang <= 0.3  # the couplings are real, and bounded


def test_paper_exact_option_matches_the_combined_manoeuvre() -> None:
    pos, ang, _ = deviation("combined", VehicleConfig(dynamics="paper-exact"))
    assert pos <= 0.01 and ang <= 1e-3


def test_halving_the_timestep_shrinks_the_error() -> None:
    errors = [
        deviation("horizontal", VehicleConfig(integrator="Euler", physics_dt=dt))[0]
        for dt in (0.002, 0.001)
    ]
    assert errors[1] < 0.6 * errors[0]
