"""`uuv-sim bench`: throughput figures measured side by side in one run.

Each figure is simulated seconds per wall second (a real-time factor). Bare and vehicle
runs alternate in rounds on the same compiled model, and the median of the rounds is
reported, so machine load affects both sides alike.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import mujoco

from ..vehicle.model import VehicleConfig
from ..vehicle.simulator import Simulator

BARE_DT = 0.002


def _rate(fn: Callable[[], float]) -> float:
    t0 = time.perf_counter()
    simulated = fn()
    return simulated / (time.perf_counter() - t0)


def bare_runner(model: mujoco.MjModel, seconds: float) -> Callable[[], float]:
    """Bare mj_step, Euler, dt 0.002, no custom forces, on a copy of ``model``."""
    bare = _copy_model(model)
    bare.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    bare.opt.timestep = BARE_DT
    data = mujoco.MjData(bare)
    n = round(seconds / BARE_DT)

    def run() -> float:
        mujoco.mj_resetData(bare, data)
        data.qpos[2] = 5.0 if bare.nq == 5 else -5.0
        for _ in range(n):
            mujoco.mj_step(bare, data)
        return n * BARE_DT

    return run


def _copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    import copy

    return copy.deepcopy(model)


def vehicle_runner(sim: Simulator, seconds: float) -> Callable[[], float]:
    n = round(seconds / sim.control_dt)

    def run() -> float:
        sim.reset((0.0, 0.0, 5.0))
        for _ in range(n):
            sim.step(200.0, 5.0, 10.0)
        return n * sim.control_dt

    return run


def side_by_side(runners: dict[str, Callable[[], float]], rounds: int = 5) -> dict[str, float]:
    """Median real-time factor of each runner, interleaved round by round."""
    rates: dict[str, list[float]] = {k: [] for k in runners}
    for _ in range(rounds):
        for name, fn in runners.items():
            rates[name].append(_rate(fn))
    return {k: statistics.median(v) for k, v in rates.items()}


def vehicle_bench(seconds: float = 20.0, rounds: int = 5) -> dict[str, object]:
    config = VehicleConfig()
    with Simulator(config, control_dt=0.01) as sim:
        rates = side_by_side(
            {"bare": bare_runner(sim.model, seconds), "vehicle": vehicle_runner(sim, seconds)},
            rounds,
        )
    return {
        "bare_realtime_factor": rates["bare"],
        "vehicle_realtime_factor": rates["vehicle"],
        "ratio_vehicle_to_bare": rates["vehicle"] / rates["bare"],
        "vehicle_settings": {
            "integrator": config.integrator,
            "dt": config.physics_dt,
            "control_dt": 0.01,
            "forces": "every integrator stage (mjcb_passive)",
        },
    }


def mission_bench(rounds: int = 3) -> dict[str, float]:
    """The closed-loop paper mission against bare mj_step, side by side; plus its wall time."""
    from ..mission import Flight, plan_route, run_mission
    from ..paths import default_scenario
    from ..scenario import load_scenario

    sc = load_scenario(default_scenario())
    plan = plan_route(sc)
    flight = Flight(sc, plan)
    steps = [0]

    def fly() -> float:
        flight.reset()
        n = 0
        while flight.step():
            n += 1
        steps[0] = n
        return n * flight.dt

    rates = side_by_side({"bare": bare_runner(flight.sim.model, 20.0), "mission": fly}, rounds)
    flight.sim.close()
    scaling = _long_mission_scaling(sc, plan)
    t0 = time.perf_counter()
    run_mission(sc)
    wall = time.perf_counter() - t0
    return {
        "mission_steps_per_s": rates["mission"] / flight.dt,
        "mission_realtime_factor": rates["mission"],
        "mission_bare_realtime_factor": rates["bare"],
        "ratio_mission_to_bare": rates["mission"] / rates["bare"],
        "paper_mission_wall_s": wall,
        "paper_mission_sim_s": steps[0] * flight.dt,
        **scaling,
    }


def _long_mission_scaling(sc, plan, rounds: int = 2) -> dict[str, float]:
    """The paper route flown once, and ten times over (there and back), interleaved."""
    import dataclasses

    import numpy as np

    from ..mission import Flight

    back = plan.waypoints[::-1][1:]
    legs = [plan.waypoints] + [back if i % 2 == 0 else plan.waypoints[1:] for i in range(9)]
    long_plan = dataclasses.replace(plan, waypoints=np.vstack(legs))
    long_sc = dataclasses.replace(
        sc, timing=dataclasses.replace(sc.timing, time_limit=11 * sc.timing.time_limit)
    )
    flights = {"short": Flight(sc, plan), "long": Flight(long_sc, long_plan)}
    rows: dict[str, int] = {}

    def runner(name: str) -> Callable[[], float]:
        flight = flights[name]

        def run() -> float:
            flight.reset()
            while flight.step():
                pass
            rows[name] = flight.log.n
            return flight.sim.time

        return run

    rates = side_by_side({k: runner(k) for k in flights}, rounds)
    sim_ratio = flights["long"].sim.time / flights["short"].sim.time
    contacts = sum(e.kind == "contact" for e in flights["long"].events)
    for f in flights.values():
        f.sim.close()
    return {
        "long_mission_sim_ratio": sim_ratio,
        "long_mission_wall_ratio": sim_ratio * rates["short"] / rates["long"],
        "long_mission_log_rows_ratio": rows["long"] / rows["short"],
        "long_mission_contacts": contacts,
    }


def full_bench(quick: bool = False) -> dict[str, object]:
    from control.fuzzy import benchmark_eval_us

    figures: dict[str, object] = vehicle_bench(
        seconds=5.0 if quick else 20.0, rounds=3 if quick else 5
    )
    figures["flc_eval_us"] = benchmark_eval_us(20_000 if quick else 200_000)
    figures.update(mission_bench(rounds=2 if quick else 3))
    return figures
