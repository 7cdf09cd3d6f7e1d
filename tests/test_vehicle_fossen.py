"""The Fossen-form vehicle against PythonVehicleSimulator's REMUS 100 and against physics.

The trajectories in tests/fixtures/remus100_pvs were made by PVS's own code (see the README
there); the invariants compare with hand formulas and conservation laws, never with a
stored result of this code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco.vehicle.fossen import (
    Fin,
    FossenVehicle,
    coriolis_matrix,
    remus100,
    replaced,
)
from uuv_mujoco.vehicle.fossen_openloop import (
    TRAJECTORY_COLUMNS,
    read_inputs,
    rk4_step,
    run_open_loop,
)

FIXTURES = Path(__file__).parent / "fixtures" / "remus100_pvs"
STEP = 0.02  # RK4 step; halving it moves the zig-zag by < 1e-6 m and < 1e-5 deg


def _fixture(name: str) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    data = np.loadtxt(FIXTURES / f"{name}.csv", delimiter=",", skiprows=1)
    header = (FIXTURES / f"{name}.csv").read_text().splitlines()[0].split(",")
    return data, {h: data[:, k] for k, h in enumerate(header)}


def _ours(name: str, params=None) -> dict[str, np.ndarray]:
    t, commands = read_inputs(FIXTURES / f"{name}_inputs.csv")
    out = run_open_loop(params or remus100(), t, commands, max_step=STEP)
    return {h: out[:, k] for k, h in enumerate(TRAJECTORY_COLUMNS)}


def _errors(ours: dict, pvs: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position error (m), PVS's distance travelled so far (m), attitude error (deg)."""
    n = len(ours["t"])
    p_ours = np.column_stack([ours[k] for k in "xyz"])
    p_pvs = np.column_stack([pvs[k][:n] for k in "xyz"])
    steps = np.linalg.norm(np.diff(p_pvs, axis=0), axis=1)
    dist = np.concatenate([[0.0], np.cumsum(steps)])
    att = [ours[k] - pvs[k][:n] for k in ("phi", "theta", "psi")]
    att_err = np.degrees(np.abs((np.column_stack(att) + np.pi) % (2 * np.pi) - np.pi))
    return np.linalg.norm(p_ours - p_pvs, axis=1), dist, att_err


@pytest.mark.parametrize("name", ["zigzag", "turning_circle"])
def test_manoeuvres_match_pvs_within_half_a_percent_and_half_a_degree(name: str) -> None:
    _, pvs = _fixture(name)
    ours = _ours(name)
    np.testing.assert_allclose(ours["t"], pvs["t"], atol=1e-9)
    pos_err, dist, att_err = _errors(ours, pvs)
    assert dist[-1] > 100.0  # the runs go somewhere: 120 s at about 1.9 m/s
    # At every output time, not only at the end (1 mm slack for the first metres).
    assert np.all(pos_err <= 0.005 * dist + 1e-3), np.max(pos_err / np.maximum(dist, 1.0))
    assert att_err.max() <= 0.5, att_err.max(axis=0)
    # The actuators lag the same way (PVS integrates them with its own Euler step).
    for col in ("rudder_deg", "stern_deg"):
        np.testing.assert_allclose(ours[col], pvs[col], atol=0.05)
    np.testing.assert_allclose(ours["rpm"], pvs["rpm"], rtol=1e-3, atol=0.5)


def test_the_comparison_can_fail_on_a_five_percent_change() -> None:
    # PVS sums its cross-flow over 21 strips of L/20 (5 % more hull than L); the same run
    # with the drag of 20 strips must miss the tolerance, or the check sees nothing.
    _, pvs = _fixture("turning_circle")
    cd_20_strips = remus100().crossflow_cd_sway * 20 / 21
    ours = _ours("turning_circle", remus100(crossflow_cd_sway=cd_20_strips))
    pos_err, dist, att_err = _errors(ours, pvs)
    assert att_err.max() > 0.5 and np.any(pos_err > 0.005 * dist + 1e-3)


def test_steady_speed_at_1525_rpm_within_one_percent_of_pvs() -> None:
    _, pvs = _fixture("straight_1525")
    ours = _ours("straight_1525")
    speed_pvs = np.hypot(np.hypot(pvs["u"], pvs["v"]), pvs["w"])
    speed_ours = np.hypot(np.hypot(ours["u"], ours["v"]), ours["w"])
    # Both have settled: the last 10 s change the speed by < 0.1 %.
    for s in (speed_pvs, speed_ours):
        assert abs(s[-1] - s[-101]) < 1e-3 * s[-1]
    assert abs(speed_ours[-1] - speed_pvs[-1]) <= 0.01 * speed_pvs[-1]
    # PVS's docstring promises about 2.5 m/s at 1525 rpm.
    assert 2.3 < speed_pvs[-1] < 2.7


# -- invariants --


def _state(eta=(0.0,) * 6, nu=(0.0,) * 6) -> np.ndarray:
    return np.concatenate([eta, nu, np.zeros(3)])


def test_at_rest_upright_with_zero_inputs_nothing_moves() -> None:
    vehicle = FossenVehicle(remus100())
    x = _state()
    assert np.array_equal(vehicle.derivative(x, np.zeros(3)), np.zeros(15))
    for _ in range(100):
        x = rk4_step(vehicle, x, np.zeros(3), 0.05)
    assert np.abs(x).max() < 1e-12


def test_at_rest_tilted_only_the_restoring_moment_acts() -> None:
    params = remus100()
    vehicle = FossenVehicle(params)
    phi, theta = 0.3, -0.2
    d = vehicle.derivative(_state(eta=(1.0, 2.0, 3.0, phi, theta, 0.7)), np.zeros(3))
    assert np.abs(d[:6]).max() == 0.0  # at rest: no kinematic rates
    # Weight W at the CG z_g below the CO, buoyancy B = W at the CO (neutral trim):
    # r_g x W (NED down in body axes) by hand.
    w, zg = params.mass * params.gravity, params.r_cg[2]
    assert math.isclose(params.buoyancy, 1026 * params.volume * 9.81)
    roll, pitch = -w * zg * math.cos(theta) * math.sin(phi), -w * zg * math.sin(theta)
    expected = [0.0, 0.0, 0.0, roll, pitch, 0.0]
    total_mass = vehicle.m_rb + vehicle.m_a
    np.testing.assert_allclose(total_mass @ d[6:12], expected, atol=1e-12)


def _unforced_run(params, seconds: float, h: float = 0.01) -> list[float]:
    vehicle = FossenVehicle(params)
    x = _state(eta=(0.0, 0.0, 0.0, 0.4, -0.3, 0.2), nu=(1.2, -0.3, 0.25, 0.5, -0.4, 0.3))
    energies = [vehicle.energy(x)]
    for _ in range(round(seconds / h)):
        x = rk4_step(vehicle, x, np.zeros(3), h)
        energies.append(vehicle.energy(x))
    return energies


def test_the_unforced_damped_vehicle_loses_energy() -> None:
    energy = np.array(_unforced_run(remus100(), 20.0))
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])
    # It settles towards its minimum (-W z_g: upright at rest), well below the start.
    e_min = -remus100().weight * 0.02
    assert energy[-1] - e_min < 0.05 * (energy[0] - e_min)


def test_without_dissipation_energy_is_conserved() -> None:
    # No damping, no drag; the hull's lift stays (it does no work): C_RB, C_A and g(eta)
    # must then conserve 0.5 nu^T M nu + potential.
    params = remus100(linear_damping=(0.0,) * 6, hull_cd0=0.0, hull_oswald=1e12,
                      crossflow_cd_sway=0.0)  # fmt: skip
    energy = np.array(_unforced_run(params, 10.0, h=0.005))
    assert np.abs(energy - energy[0]).max() < 1e-7 * abs(energy[0])


def test_the_coriolis_terms_do_no_work() -> None:
    rng = np.random.default_rng(7)
    remus = FossenVehicle(remus100())
    full = FossenVehicle(remus100(dropped_added_coriolis=()))
    for _ in range(100):
        nu = rng.normal(size=6) * 2.0
        a = rng.normal(size=(6, 6))
        for c in (remus.coriolis_added(nu), full.coriolis_added(nu),
                  coriolis_matrix(remus.m_rb, nu), coriolis_matrix(a + a.T, nu)):  # fmt: skip
            assert abs(nu @ c @ nu) < 1e-9 * (1.0 + np.abs(c).max())
    # Nor is it trivially zero: the full C_A has the Munk moment (A_33 - A_11) u w in pitch.
    m_a = np.diag(full.m_a)
    nu = np.array([1.5, 0.0, 0.2, 0.0, 0.0, 0.0])
    assert math.isclose(-(full.coriolis_added(nu) @ nu)[4], (m_a[2] - m_a[0]) * 1.5 * 0.2)
    assert (remus.coriolis_added(nu) @ nu)[4] == 0.0  # PVS drops it


def _fin(**changes) -> Fin:
    return replaced(remus100().fins[0], **changes)


def test_fin_lift_is_zero_without_flow_and_quadruples_at_twice_the_speed() -> None:
    vehicle = FossenVehicle(remus100(fins=(_fin(stall_angle=0.3),)))
    fin = vehicle.params.fins[0]
    assert np.array_equal(vehicle.fin_force(fin, 0.2, np.zeros(6)), np.zeros(6))
    nu = np.array([1.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    slow, fast = vehicle.fin_force(fin, 0.2, nu), vehicle.fin_force(fin, 0.2, 2 * nu)
    np.testing.assert_allclose(fast, 4 * slow, rtol=1e-12)
    # Hand formula (PVS's rudder): Y = -0.5 rho (u^2 + v^2) A C_L delta, N = x_r Y.
    y = -0.5 * 1026 * (1.1**2 + 0.2**2) * fin.area * fin.lift_slope * 0.2
    assert math.isclose(slow[1], y) and math.isclose(slow[5], -0.8 * y)
    # Past the stall angle the lift grows no more.
    beyond = vehicle.fin_force(fin, 0.4, nu)
    assert math.isclose(beyond[1], slow[1] * 0.3 / 0.2)


def test_bollard_thrust_by_hand() -> None:
    vehicle = FossenVehicle(remus100())
    n = 1525 / 60
    tau = vehicle.propeller_force(1525.0, np.zeros(6))
    assert math.isclose(tau[0], 0.9 * 1026 * 0.14**4 * 0.4566 * n**2)
    assert math.isclose(tau[3], 0.1 * 1026 * 0.14**5 * 0.0700 * n**2)


def test_actuators_lag_and_stop_at_their_limits() -> None:
    vehicle = FossenVehicle(remus100())
    x = _state()
    for _ in range(300):  # 3 s at a 30 deg command on a 15 deg rudder, T = 0.1 s
        x = rk4_step(vehicle, x, np.array([math.radians(30), 0.0, 0.0]), 0.01)
    assert x[12] == pytest.approx(math.radians(15), abs=1e-12)
    # PVS's lag is on the unclipped command: the limit is reached in T ln 2 = 0.069 s.
    x = _state()
    for _ in range(6):
        x = rk4_step(vehicle, x, np.array([math.radians(30), 0.0, 0.0]), 0.01)
    assert x[12] == pytest.approx(math.radians(30) * (1 - math.exp(-0.6)), rel=1e-6)


# -- bad input --


def test_a_negative_fin_area_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="fin 'rudder': area must be > 0"):
        _fin(area=-0.01)


def test_an_unknown_parameter_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="unknown parameter 'fin_area'"):
        remus100(fin_area=0.1)
    with pytest.raises(ValueError, match="unknown parameter 'chord'"):
        _fin(chord=0.1)


def test_an_inputs_file_with_a_bad_header_names_the_file_and_column(tmp_path: Path) -> None:
    path = tmp_path / "inputs.csv"
    path.write_text("t,rudder_deg,stern,rpm\n0,0,0,1200\n")
    with pytest.raises(ValueError, match=r"inputs\.csv: column 3 must be 'stern_deg', got 'stern'"):
        read_inputs(path)
    path.write_text("t,rudder_deg,stern_deg\n0,0,0\n")
    with pytest.raises(ValueError, match=r"inputs\.csv: column 4 must be 'rpm', got None"):
        read_inputs(path)


def test_inputs_hold_between_rows_and_are_zero_before_the_first(tmp_path: Path) -> None:
    path = tmp_path / "inputs.csv"
    path.write_text("t,rudder_deg,stern_deg,rpm\n1.0,0,0,1200\n2.0,0,0,0\n")
    t, commands = read_inputs(path)
    out = run_open_loop(remus100(), t, commands, max_step=0.01)
    np.testing.assert_allclose(out[:, 0], [1.0, 2.0])
    assert out[0, 15] == 0.0  # rpm still zero at t = 1 s: nothing was commanded before
    assert out[1, 15] == pytest.approx(1200 * (1 - math.exp(-1.0)), rel=1e-6)
