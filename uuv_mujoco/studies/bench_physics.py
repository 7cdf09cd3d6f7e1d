"""Physics throughput, side by side in one run: the vehicle against bare MuJoCo, the
Simulator wrapper against the raw loop, the Python kernels against the plugin, threads.

Every bare baseline is the same compiled 5-DOF model with the hydrodynamics plugin removed
and the hull held neutrally buoyant by gravity compensation, so it never touches the seabed
(``bare_contacts`` counts the contacts of every bare step: 0). Runners alternate round by
round and the median rate is kept, so machine load weighs on every side alike.
"""

from __future__ import annotations

import copy
import statistics
import time
from collections.abc import Callable

import mujoco
import numpy as np

from ..vehicle.model import HULL_BODY, VehicleConfig, build_vehicle, load_spec
from ..vehicle.simulator import Simulator

TAU = (200.0, 0.0, 10.0)  # surge N, pitch N m, yaw N m: the bare hull spins level, far from all
Runner = Callable[[], float]  # runs once, returns simulated seconds


def side_by_side(runners: dict[str, Runner], rounds: int) -> dict[str, float]:
    """Median real-time factor (simulated s per wall s) of each runner, interleaved."""
    rates: dict[str, list[float]] = {k: [] for k in runners}
    for _ in range(rounds):
        for name, fn in runners.items():
            t0 = time.perf_counter()
            simulated = fn()
            rates[name].append(simulated / (time.perf_counter() - t0))
    return {k: statistics.median(v) for k, v in rates.items()}


def bare_model(integrator: str, dt: float) -> mujoco.MjModel:
    """The vehicle's model without its hydrodynamics, held up by gravity compensation."""
    spec = load_spec()
    spec.body(HULL_BODY).gravcomp = 1.0  # before compiling: MuJoCo counts such bodies then
    config = VehicleConfig(integrator=integrator, physics_dt=dt, backend="python")  # type: ignore[arg-type]
    return build_vehicle(config, spec)[0]


def raw_loop(model: mujoco.MjModel, seconds: float, contacts: list[int]) -> Runner:
    """The loop both sides share: write the three controls, one mj_step, per step."""
    data = mujoco.MjData(model)
    n = round(seconds / model.opt.timestep)
    t1, t5, t6 = TAU

    def run() -> float:
        mujoco.mj_resetData(model, data)
        data.qpos[2] = 5.0  # 5 m deep (the 5-DOF down slide); the seabed is at 20 m
        ctrl, step = data.ctrl, mujoco.mj_step
        touched = 0
        for _ in range(n):
            ctrl[0] = t1
            ctrl[1] = t5
            ctrl[2] = t6
            step(model, data)
            touched += data.ncon
        contacts.append(touched)
        return n * model.opt.timestep

    return run


def simulator_loop(sim: Simulator, seconds: float) -> Runner:
    n = round(seconds / sim.control_dt)

    def run() -> float:
        sim.reset((0.0, 0.0, 5.0))
        step = sim.step
        for _ in range(n):
            step(*TAU)
        return n * sim.control_dt

    return run


def vehicle_bench(seconds: float = 20.0, rounds: int = 5) -> dict[str, object]:
    contacts: list[int] = []
    plugin_sim = Simulator(VehicleConfig())
    python_sim = Simulator(VehicleConfig(backend="python"))
    vehicle_model = copy.deepcopy(plugin_sim.model)
    runners = {
        "bare_euler": raw_loop(bare_model("Euler", 0.002), seconds, contacts),
        "bare_rk4": raw_loop(bare_model("RK4", 0.01), seconds, contacts),
        "vehicle_raw": raw_loop(vehicle_model, seconds, []),
        "simulator": simulator_loop(plugin_sim, seconds),
        "python_backend": simulator_loop(python_sim, seconds),
    }
    r = side_by_side(runners, rounds)
    plugin_sim.close()
    python_sim.close()
    return {
        "bare_contacts": int(sum(contacts)),
        "bare_realtime_factor": r["bare_euler"],
        "bare_same_integrator_realtime_factor": r["bare_rk4"],
        "vehicle_realtime_factor": r["vehicle_raw"],
        "ratio_vehicle_to_bare_same_integrator": r["vehicle_raw"] / r["bare_rk4"],
        "ratio_vehicle_to_bare": r["vehicle_raw"] / r["bare_euler"],
        "simulator_realtime_factor": r["simulator"],
        "simulator_step_ratio": r["simulator"] / r["vehicle_raw"],
        "python_backend_realtime_factor": r["python_backend"],
        "python_backend_ratio": r["python_backend"] / r["simulator"],
        "vehicle_settings": {
            "model": "5-DOF scene, RK4 at dt 0.01, hydrodynamics by the uuv.hydrodynamics plugin",
            "bare": "same model, plugin removed, hull gravity-compensated (contact-free); "
            "RK4 at 0.01 (same integrator) and Euler at 0.002",
            "controls": list(TAU),
            "seconds_per_round": seconds,
            "rounds": rounds,
        },
    }


REMUS_CTRL = (0.1, 0.0, 1200.0)  # rudder rad, stern rad, rpm: a level turn at about 2 m/s


def remus_models() -> tuple[mujoco.MjModel, mujoco.MjModel]:
    """The REMUS 100 (models/remus100/scene.xml: uuv.fossen and uuv.servo, RK4 at 0.01) and
    the same body without either plugin: the fins' servos plain MuJoCo filters (the same
    lag, activations and limits, no rate limit), the hull gravity-compensated, the same
    integrator."""
    from ..vehicle import remus100

    vehicle = remus100.load_remus100(scene=True)
    spec = mujoco.MjSpec.from_file(str(remus100.remus100_xml(scene=True)))
    hull = spec.body(remus100.HULL_BODY)
    hull.plugin.active = False
    hull.gravcomp = 1.0
    for name in remus100.ACTUATORS[:2]:
        act = spec.actuator(name)
        act.plugin.active = False
        gain = list(act.gainprm)
        gain[0] = 0.0  # no force of its own, as under uuv.servo
        act.gainprm = gain
        act.plugin.plugin_name = ""
        act.plugin.name = ""
    for inst in list(spec.plugins):
        spec.delete(inst)
    bare = spec.compile()
    assert bare.nplugin == 0 and bare.na == vehicle.na and bare.nv == vehicle.nv
    assert bare.opt.integrator == vehicle.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    return vehicle, bare


def remus_loop(model: mujoco.MjModel, seconds: float, contacts: list[int]) -> Runner:
    """Write the three commands, one mj_step, per step (as raw_loop), from 5 m deep, both
    sides moving alike from the start (2 m/s ahead, turning at 0.1 rad/s): MuJoCo's
    broadphase costs more for a moving, turning hull than for one at rest."""
    data = mujoco.MjData(model)
    n = round(seconds / model.opt.timestep)
    c0, c1, c2 = REMUS_CTRL

    def run() -> float:
        mujoco.mj_resetData(model, data)
        data.qpos[2] = -5.0  # MuJoCo z up; the seabed is at -20 m
        data.qvel[0] = 2.0  # the free joint: world linear, body angular velocity
        data.qvel[5] = 0.1
        ctrl, step = data.ctrl, mujoco.mj_step
        touched = 0
        for _ in range(n):
            ctrl[0] = c0
            ctrl[1] = c1
            ctrl[2] = c2
            step(model, data)
            touched += data.ncon
        contacts.append(touched)
        return n * model.opt.timestep

    return run


def remus_vehicle_bench(seconds: float = 20.0, rounds: int = 5) -> dict[str, object]:
    """The REMUS with its plugins against the same body without them, RK4 both, side by
    side in one run (the rounds interleaved, the medians kept)."""
    vehicle, bare = remus_models()
    contacts: list[int] = []
    r = side_by_side(
        {
            "bare": remus_loop(bare, seconds, contacts),
            "vehicle": remus_loop(vehicle, seconds, contacts),
        },
        rounds,
    )
    dt = vehicle.opt.timestep
    return {
        "remus_ratio_vehicle_to_bare_same_integrator": r["vehicle"] / r["bare"],
        "remus_vehicle_steps_per_s": r["vehicle"] / dt,
        "remus_bare_steps_per_s": r["bare"] / dt,
        "remus_bench_contacts": int(sum(contacts)),
        "remus_vehicle_settings": {
            "model": "models/remus100/scene.xml, RK4 at dt 0.01, uuv.fossen + uuv.servo",
            "bare": "same body, both plugins removed (fins plain filter actuators), hull "
            "gravity-compensated, same integrator",
            "controls": list(REMUS_CTRL),
            "seconds_per_round": seconds,
            "rounds": rounds,
        },
    }


def rollout_bench(n_vehicles: int = 8, steps: int = 2000, rounds: int = 5) -> dict[str, float]:
    """N vehicles open loop through ``mujoco.rollout``: 2 threads against 1, same work."""
    from mujoco import rollout

    model, _ = build_vehicle(VehicleConfig(dof=6))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    init = np.zeros((n_vehicles, mujoco.mj_stateSize(model, spec)))
    for i in range(n_vehicles):
        mujoco.mj_resetData(model, data)
        data.qpos[2] = -5.0
        data.qvel[0] = 0.1 * i
        mujoco.mj_getState(model, data, init[i], spec)
    t = np.arange(steps) * model.opt.timestep
    control = np.stack(
        [np.stack([300 * np.sin(0.3 * t + i), 20 * np.sin(0.5 * t), 20 * np.cos(0.2 * t)], 1)
         for i in range(n_vehicles)]
    )  # fmt: skip
    pools = {n: (rollout.Rollout(nthread=n), [mujoco.MjData(model) for _ in range(n)])
             for n in (1, 2)}  # fmt: skip

    def runner(n: int) -> Runner:
        pool, datas = pools[n]

        def run() -> float:
            pool.rollout([model] * n_vehicles, datas, init, control)
            return n_vehicles * steps * model.opt.timestep

        return run

    r = side_by_side({"t1": runner(1), "t2": runner(2)}, rounds)
    for pool, _ in pools.values():
        pool.close()
    dt = model.opt.timestep
    return {
        "rollout_vehicles": n_vehicles,
        "rollout_steps_per_s": r["t2"] / dt,
        "rollout_steps_per_s_1_thread": r["t1"] / dt,
        "rollout_threads_speedup": r["t2"] / r["t1"],
    }
