"""The REMUS 100 in MuJoCo (models/remus100, the uuv.fossen plugin) against PVS and fossen.py.

The trajectories in tests/fixtures/remus100_pvs are PythonVehicleSimulator's own; the force
checks compare the plugin with the numpy model's force terms (uuv_mujoco/vehicle/fossen.py)
and with hand formulas, never with a stored result of the plugin.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from uuv_mujoco import frames
from uuv_mujoco.cli import main
from uuv_mujoco.vehicle import plugin
from uuv_mujoco.vehicle import remus100 as mj_remus
from uuv_mujoco.vehicle.fossen import FossenVehicle, remus100, replaced
from uuv_mujoco.vehicle.fossen_openloop import read_inputs, run_open_loop

FIXTURES = Path(__file__).parent / "fixtures" / "remus100_pvs"
T6 = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])  # FRD <-> FLU, forces and moments alike


def _pvs(name: str) -> dict[str, np.ndarray]:
    path = FIXTURES / f"{name}.csv"
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {h: data[:, k] for k, h in enumerate(header)}


def _cli_run(tmp_path: Path, name: str) -> dict[str, np.ndarray]:
    out = tmp_path / name
    inputs = FIXTURES / f"{name}_inputs.csv"
    argv = ["open-loop", str(inputs), "--vehicle", "remus100", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    path = out / "trajectory.csv"
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {h: data[:, k] for k, h in enumerate(header)}


def _errors(ours: dict, pvs: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position error (m), PVS's distance travelled so far (m), attitude error (deg)."""
    p_ours = np.column_stack([ours[k] for k in "xyz"])
    p_pvs = np.column_stack([pvs[k] for k in "xyz"])
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p_pvs, axis=0), axis=1))])
    att = np.column_stack([ours[k] - pvs[k] for k in ("phi", "theta", "psi")])
    att_err = np.degrees(np.abs((att + np.pi) % (2 * np.pi) - np.pi))
    return np.linalg.norm(p_ours - p_pvs, axis=1), dist, att_err


@pytest.mark.parametrize("name", ["zigzag", "turning_circle"])
def test_manoeuvres_match_pvs_within_half_a_percent_and_half_a_degree(
    tmp_path: Path, name: str
) -> None:
    pvs, ours = _pvs(name), _cli_run(tmp_path, name)
    np.testing.assert_allclose(ours["t"], pvs["t"], atol=1e-9)
    assert ours["t"][-1] == pytest.approx(120.0)
    pos_err, dist, att_err = _errors(ours, pvs)
    assert dist[-1] > 100.0
    assert np.all(pos_err <= 0.005 * dist + 1e-3), np.max(pos_err / np.maximum(dist, 1.0))
    assert att_err.max() <= 0.5, att_err.max(axis=0)
    for col in ("rudder_deg", "stern_deg"):  # the MuJoCo filter lags as PVS's servo does
        np.testing.assert_allclose(ours[col], pvs[col], atol=0.05)
    np.testing.assert_allclose(ours["rpm"], pvs["rpm"], rtol=1e-3, atol=0.5)


def test_the_physics_step_is_not_the_difference() -> None:
    # Halving MuJoCo's RK4 step moves the zig-zag by far less than its 3.5 mm from PVS.
    t, commands = read_inputs(FIXTURES / "zigzag_inputs.csv")
    coarse = mj_remus.run_open_loop(t, commands, timestep=0.01)
    fine = mj_remus.run_open_loop(t, commands, timestep=0.005)
    assert np.abs(coarse[:, 1:4] - fine[:, 1:4]).max() < 1e-5
    assert np.degrees(np.abs(coarse[:, 4:7] - fine[:, 4:7]).max()) < 1e-4


def test_steady_speed_at_1525_rpm_within_one_percent_of_pvs(tmp_path: Path) -> None:
    pvs, ours = _pvs("straight_1525"), _cli_run(tmp_path, "straight_1525")
    speed = {k: np.linalg.norm(np.column_stack([r["u"], r["v"], r["w"]]), axis=1)
             for k, r in (("pvs", pvs), ("ours", ours))}  # fmt: skip
    for s in speed.values():  # both have settled
        assert abs(s[-1] - s[-101]) < 1e-3 * s[-1]
    assert abs(speed["ours"][-1] - speed["pvs"][-1]) <= 0.01 * speed["pvs"][-1]


@pytest.mark.parametrize("gravity", [9.81, 3.71])
def test_it_floats_level_at_rest_in_plain_mujoco(gravity: float) -> None:
    # Plain mj_step on the scene (MuJoCo's default gravity 9.81), and on Mars: B follows g.
    plugin.load()
    spec = mujoco.MjSpec.from_file(str(mj_remus.remus100_xml(scene=True)))
    spec.option.gravity = [0.0, 0.0, -gravity]
    model = spec.compile()
    assert gravity != 9.81 or np.array_equal(mj_remus.load_remus100().opt.gravity, [0, 0, -9.81])
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    z0 = data.qpos[2]
    for _ in range(round(60.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert abs(data.qpos[2] - z0) < 1e-3
    assert np.abs(data.qpos[:2]).max() < 1e-3 and abs(data.qpos[3]) > 1 - 1e-9  # level


def test_two_attached_vehicles_find_their_own_coefficients_and_actuators() -> None:
    plugin.load()
    world = mujoco.MjSpec()
    world.option.timestep, world.option.integrator = 0.01, mujoco.mjtIntegrator.mjINT_RK4
    for k, prefix in enumerate(["a-", "b-"]):
        vehicle = mujoco.MjSpec.from_file(str(mj_remus.remus100_xml(scene=False)))
        world.worldbody.add_frame(pos=[0, 3 * k, -5]).attach_body(vehicle.body("hull"), prefix, "")
    model = world.compile()
    data = mujoco.MjData(model)
    data.ctrl[model.actuator("a-propeller").id] = 1200
    data.ctrl[model.actuator("a-rudder").id] = 0.1
    mujoco.mj_step(model, data, 500)
    alone = mj_remus.load_remus100(scene=False)
    lone = mujoco.MjData(alone)
    lone.qpos[2] = -5
    lone.ctrl[:] = [0.1, 0.0, 1200]
    mujoco.mj_step(alone, lone, 500)
    np.testing.assert_allclose(data.qpos[:7], lone.qpos, atol=1e-12)
    assert np.array_equal(data.qpos[7:14], [0, 3, -5, 1, 0, 0, 0])  # b: no command, no motion


# -- the plugin's forces against fossen.py --


def _spec() -> mujoco.MjSpec:
    plugin.load()
    return mujoco.MjSpec.from_file(str(mj_remus.remus100_xml(scene=False)))


def _random_states(rng: np.random.Generator, n: int):
    for _ in range(n):
        eta = np.concatenate([rng.uniform(-20, 20, 3), rng.uniform([-3, -1.3, -3], [3, 1.3, 3])])
        nu = np.concatenate([rng.normal(0, 1.5, 3), rng.normal(0, 0.6, 3)])
        acts = np.array([*rng.uniform(-0.26, 0.26, 2), rng.uniform(-1525, 1525)])
        yield eta, nu, acts


def _body_wrench(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The hull's qfrc_passive as a wrench about the CO in body FRD."""
    R = frames.matrix_from_quat(data.qpos[3:7])
    return T6 * np.concatenate([R.T @ data.qfrc_passive[:3], data.qfrc_passive[3:6]])


def _nu_dot(data: mujoco.MjData) -> np.ndarray:
    """d/dt of nu (FRD) from MuJoCo's qacc: the free joint's linear part is in world axes."""
    R = frames.matrix_from_quat(data.qpos[3:7])
    v, om = R.T @ data.qvel[:3], data.qvel[3:6]
    return T6 * np.concatenate([R.T @ data.qacc[:3] - np.cross(om, v), data.qacc[3:6]])


def test_plugin_force_terms_equal_the_python_oracle_to_1e12() -> None:
    # No added mass, so qfrc_passive is the force terms alone; a CB off the CO for a moment.
    r_cb = (0.01, -0.004, -0.006)
    spec = _spec()
    spec.numeric("fossen_added_mass").data = [0.0] * 36
    spec.numeric("fossen_lumped_inertia").data = [0.0] * 3
    spec.numeric("fossen_r_cb").data = list(r_cb)
    params = remus100(added_mass=((0.0,) * 6,) * 6, r_cb=r_cb)
    spec.body("hull").inertia = list(params.inertia_cg)
    model = spec.compile()
    data = mujoco.MjData(model)
    vehicle = FossenVehicle(params)
    worst = 0.0
    for eta, nu, acts in _random_states(np.random.default_rng(3), 200):
        mj_remus.put_state(model, data, eta, nu, acts)
        mujoco.mj_forward(model, data)
        tau = vehicle.hull_lift_drag(nu) + vehicle.crossflow(nu) + vehicle.damping(nu)
        for fin, delta in zip(params.fins, acts[:2], strict=True):
            tau = tau + vehicle.fin_force(fin, float(delta), nu)
        tau = tau + vehicle.propeller_force(float(acts[2]), nu)
        # Buoyancy B = rho V g against NED down, at the CB (by hand).
        down = frames.rotation_ned_from_euler(*eta[3:]).T[:, 2]
        f_b = -params.rho * params.volume * 9.81 * down
        tau = tau + np.concatenate([f_b, np.cross(r_cb, f_b)])
        err = np.abs(_body_wrench(model, data) - tau).max()
        worst = max(worst, err / (1.0 + np.abs(tau).max()))
    assert worst < 1e-12, worst


def remus_variant(name: str):
    """(MjModel, FossenParams): the REMUS 100 as PVS has it ("remus100"), or with a dense
    M_A, the translational part partly armature and no dropped C_A terms, so every
    added-mass path (iso, lumped, the solved remainder) is exercised."""
    spec, params = _spec(), remus100()
    if name != "remus100":
        rng = np.random.default_rng(5)
        b = rng.normal(size=(6, 6)) * np.sqrt([0.5, 10, 10, 0.01, 1, 1])
        added = b @ b.T + np.diag(np.diag(params.added_mass))
        lumped = [0.5, 1.0, 1.2]
        spec.numeric("fossen_added_mass").data = added.ravel().tolist()
        spec.numeric("fossen_lumped_inertia").data = lumped
        spec.delete(spec.numeric("fossen_added_coriolis_dropped"))
        spec.body("hull").inertia = (np.array(params.inertia_cg) + lumped).tolist()
        spec.joint("root").armature = 0.3  # translational iso, rotational carried too
        params = remus100(added_mass=tuple(map(tuple, added)), dropped_added_coriolis=())
    return spec.compile(), params


@pytest.mark.parametrize("variant", ["remus100", "full added mass, armature"])
def test_mujoco_accelerations_equal_fossens_equations(variant: str) -> None:
    # The whole right-hand side: MuJoCo's rigid body + the plugin (added mass solved, C_A with
    # PVS's dropped terms) against M^-1 (tau - C nu - g) of fossen.py, as forces M dnu.
    model, params = remus_variant(variant)
    data = mujoco.MjData(model)
    vehicle = FossenVehicle(params)
    total = vehicle.m_rb + vehicle.m_a
    worst = 0.0
    for eta, nu, acts in _random_states(np.random.default_rng(11), 200):
        mj_remus.put_state(model, data, eta, nu, acts)
        mujoco.mj_forward(model, data)
        rhs = vehicle.forces(eta, nu, acts)
        err = np.abs(total @ _nu_dot(data) - rhs).max()
        worst = max(worst, err / (1.0 + np.abs(rhs).max()))
    assert worst < 1e-12, worst


def test_a_fin_at_zero_flow_gives_nothing_and_twice_the_speed_four_times_the_lift() -> None:
    model = mj_remus.load_remus100(scene=False)
    data = mujoco.MjData(model)
    vehicle = FossenVehicle(remus100())
    total = vehicle.m_rb + vehicle.m_a

    def rudder_force(nu, delta: float) -> np.ndarray:
        # The rudder's force as the hull feels it: M dnu/dt with and without it (qfrc_passive
        # alone would also hold the added mass's reaction to it).
        out = []
        for d in (delta, 0.0):
            mj_remus.put_state(model, data, np.zeros(6), nu, (d, 0.0, 0.0))
            mujoco.mj_forward(model, data)
            out.append(total @ _nu_dot(data))
        return out[0] - out[1]

    assert np.abs(rudder_force(np.zeros(6), 0.2)).max() == 0.0
    nu = np.array([1.1, 0.2, 0.3, 0.0, 0.0, 0.0])
    slow, fast = rudder_force(nu, 0.2), rudder_force(2 * nu, 0.2)
    np.testing.assert_allclose(fast, 4 * slow, rtol=1e-9, atol=1e-12)
    # By hand (PVS's rudder): Y = -0.5 rho (u^2 + v^2) A C_L delta, N = x_r Y at x_r = -0.8.
    y = -0.5 * 1026 * (1.1**2 + 0.2**2) * 0.0133 * 0.5 * 0.2
    assert slow[1] == pytest.approx(y, rel=1e-9) and slow[5] == pytest.approx(-0.8 * y, rel=1e-9)


def test_a_fin_with_negative_area_is_a_clear_error() -> None:
    spec = _spec()
    data = list(spec.numeric("fossen_fin_rudder").data)
    spec.numeric("fossen_fin_rudder").data = [-0.01, *data[1:]]
    with pytest.raises(ValueError, match=r"uuv\.fossen: fin 'rudder': area must be > 0"):
        spec.compile()


def test_the_servos_lag_and_stop_at_their_limits() -> None:
    model = mj_remus.load_remus100(scene=False)
    data = mujoco.MjData(model)
    data.ctrl[:] = [math.radians(30), math.radians(-30), 3000.0]  # past every limit
    mujoco.mj_step(model, data, 6)
    # PVS's lag runs towards the raw command: 30 (1 - e^-0.6) deg after 0.06 s.
    acts = mj_remus.read_state(model, data)[12:]
    assert acts[0] == pytest.approx(math.radians(30) * (1 - math.exp(-0.6)), rel=1e-6)
    mujoco.mj_step(model, data, 1000)
    acts = mj_remus.read_state(model, data)[12:]
    np.testing.assert_allclose(acts, [math.radians(15), math.radians(-15), 1525.0], rtol=1e-12)


def _with_fin_rate(spec: mujoco.MjSpec, max_rate: str) -> mujoco.MjSpec:
    inst = next(p for p in spec.plugins if p.plugin_name == "uuv.servo")
    inst.config = {"max_rate": max_rate}
    return spec


def test_a_rate_limited_servo_runs_as_fossens_does() -> None:
    # 0.5 rad/s: a 10 deg switch then takes 0.7 s instead of the lag's ~0.3 s.
    fins = tuple(replaced(f, max_rate=0.5) for f in remus100().fins)
    t, commands = read_inputs(FIXTURES / "zigzag_inputs.csv")
    t, commands = t[:300], commands[:300]  # 30 s, the first switch at 20 s
    ref = run_open_loop(remus100(fins=fins), t, commands, max_step=0.01)
    ours = mj_remus.run_open_loop(t, commands, model=_with_fin_rate(_spec(), "0.5").compile())
    assert np.abs(np.diff(ours[:, 13])).max() == pytest.approx(math.degrees(0.5 * 0.1))
    np.testing.assert_allclose(ours[:, 13:15], ref[:, 13:15], atol=1e-9)
    assert np.abs(ours[:, 1:4] - ref[:, 1:4]).max() < 1e-6
    with pytest.raises(ValueError, match=r"uuv\.servo: max_rate='fast', expected a number > 0"):
        _with_fin_rate(_spec(), "fast").compile()


def test_the_mjcf_holds_fossens_remus100() -> None:
    # The model card's numbers are remus100()'s (which cites PVS line by line).
    p, model = remus100(), mj_remus.load_remus100(scene=False)
    num = {model.numeric(i).name: model.numeric(i).data for i in range(model.nnumeric)}
    hull = model.body("hull")
    assert hull.mass[0] == p.mass
    np.testing.assert_array_equal(hull.inertia, np.add(p.inertia_cg, np.diag(p.added_mass)[3:]))
    np.testing.assert_array_equal(hull.ipos, frames.ned_to_mj(np.array(p.r_cg)))
    np.testing.assert_array_equal(num["fossen_added_mass"], np.ravel(p.added_mass))
    np.testing.assert_array_equal(num["fossen_damping_linear"], p.linear_damping)
    assert num["fossen_rho"][0] * num["fossen_volume"][0] == pytest.approx(p.mass, rel=1e-15)
    np.testing.assert_array_equal(
        num["fossen_hull"],
        [p.hull_length, p.hull_diameter, p.hull_area, p.hull_cd0, p.hull_oswald],
    )
    assert num["fossen_crossflow"][0] == p.crossflow_cd_sway
    pr = p.propeller
    np.testing.assert_array_equal(num["fossen_propeller"], [
        pr.diameter, pr.kt_0, pr.kt_at_j_max, pr.kq_0, pr.kq_at_j_max, pr.j_max,
        pr.wake_fraction, pr.thrust_deduction, pr.roll_torque_factor])  # fmt: skip
    for fin in p.fins:
        act = model.actuator(fin.name)
        assert act.dynprm[0] == fin.time_constant and act.actrange[1] == fin.max_angle
        np.testing.assert_array_equal(num[f"fossen_fin_{fin.name}"][:12], [
            fin.area, fin.lift_slope, fin.drag_per_rad2,
            *fin.position, *fin.lift_axis, *fin.span_axis])  # fmt: skip


# -- the command line --


def test_a_bad_header_names_the_file_and_column_and_exits_2(tmp_path: Path, capsys) -> None:
    path = tmp_path / "inputs.csv"
    path.write_text("t,rudder_deg,stern,rpm\n0,0,0,1200\n")
    out = tmp_path / "out"
    assert main(["open-loop", str(path), "--vehicle", "remus100", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "inputs.csv: column 3 must be 'stern_deg', got 'stern'" in err
    assert not out.exists()


def test_an_unknown_vehicle_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    path = FIXTURES / "zigzag_inputs.csv"
    assert main(["open-loop", str(path), "--vehicle", "remus", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--vehicle must be uuv or remus100" in err


def test_the_comparison_can_fail_on_a_five_percent_change() -> None:
    # PVS's cross-flow over 21 strips of L/20; the drag of 20 strips must miss the tolerance.
    spec = _spec()
    cross = list(spec.numeric("fossen_crossflow").data)
    spec.numeric("fossen_crossflow").data = [cross[0] * 20 / 21, *cross[1:]]
    t, commands = read_inputs(FIXTURES / "turning_circle_inputs.csv")
    rows = mj_remus.run_open_loop(t, commands, model=spec.compile())
    ours = {k: rows[:, i] for i, k in enumerate(mj_remus.TRAJECTORY_COLUMNS)}
    pos_err, dist, att_err = _errors(ours, _pvs("turning_circle"))
    assert att_err.max() > 0.5 and np.any(pos_err > 0.005 * dist + 1e-3)
