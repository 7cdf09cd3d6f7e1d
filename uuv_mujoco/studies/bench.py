"""`uuv-sim bench`: throughput figures measured side by side in one run.

Real-time factors are simulated seconds per wall second. Runners alternate in rounds and
the median of the rounds is reported, so machine load affects every side alike; each
ratio's two sides come from the same rounds. The physics figures are in ``bench_physics``.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from .bench_physics import (
    bare_model,
    raw_loop,
    remus_vehicle_bench,
    rollout_bench,
    side_by_side,
    vehicle_bench,
)


def mission_bench(rounds: int = 3) -> dict[str, float]:
    """The closed-loop paper mission against bare mj_step (RK4, contact-free), side by side;
    plus the wall time of the main job: plan, fly, and write the run without plots."""
    from ..mission import Flight, plan_route, run_mission
    from ..mission.run_dir import write_run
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

    bare = raw_loop(bare_model("RK4", 0.01), 20.0, [])
    rates = side_by_side({"bare": bare, "mission": fly}, rounds)
    flight.sim.close()
    scaling = _long_mission_scaling(sc, plan)
    walls, with_mcap = [], []
    write_mcap = _mcap_writer()
    for _ in range(2 * rounds - 1):  # the median of an odd count, more than the rounds
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            result = run_mission(load_scenario(default_scenario()))
            write_run(Path(out), result, plots=False)
            walls.append(time.perf_counter() - t0)
            if write_mcap is not None:  # run.mcap, as `uuv-sim run` writes it after the rest
                write_mcap(Path(out), result)
                with_mcap.append(time.perf_counter() - t0)
    wall = statistics.median(walls)
    mcap = {}
    if with_mcap:  # the same runs with and without the MCAP (written from the logged arrays)
        extra = [w - v for w, v in zip(with_mcap, walls, strict=True)]
        mcap = {"mcap_write_ratio": statistics.median(with_mcap) / wall,
                "mcap_write_s": statistics.median(extra)}  # fmt: skip
    return {
        "mission_steps_per_s": rates["mission"] / flight.dt,
        "mission_realtime_factor": rates["mission"],
        "mission_bare_realtime_factor": rates["bare"],
        "ratio_mission_to_bare": rates["mission"] / rates["bare"],
        "paper_mission_wall_s": wall,
        "paper_mission_wall_s_min": min(walls),
        "paper_mission_sim_s": steps[0] * flight.dt,
        **mcap,
        **scaling,
    }


def _mcap_writer() -> Callable[[Path, object], object] | None:
    """run.mcap's writer, or None without the export extra (then no mcap_write_ratio)."""
    from ..export import foxglove_available

    if not foxglove_available():
        return None
    from ..export.mcap_writer import write_run_mcap

    return write_run_mcap  # type: ignore[return-value]


def ekf_bench(rounds: int = 3) -> dict[str, float]:
    """The paper mission's wall time (plan, fly, write without plots) on the truth and on the
    EKF (paper_mission_ekf: tactical IMU, DVL, depth, heading), alternating, medians."""
    from ..mission import run_mission
    from ..mission.run_dir import write_run
    from ..paths import default_scenario
    from ..scenario import load_scenario

    walls: dict[str, list[float]] = {"truth": [], "ekf": []}
    names = {"truth": "paper_mission", "ekf": "paper_mission_ekf"}
    for _ in range(rounds):
        for key, name in names.items():
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                write_run(Path(out), run_mission(load_scenario(default_scenario(name))),
                          plots=False)  # fmt: skip
                walls[key].append(time.perf_counter() - t0)
    truth, ekf = (statistics.median(walls[k]) for k in ("truth", "ekf"))
    return {"ekf_mission_wall_s": ekf, "truth_mission_wall_s": truth,
            "ekf_mission_wall_ratio": ekf / truth}  # fmt: skip


def remus_bench(rounds: int = 3) -> dict[str, float]:
    """The REMUS 100's paper mission (remus100_paper: scaled x3, fins, FLC) wall time: plan,
    fly and write the run without plots, as paper_mission_wall_s; the median of the rounds."""
    from ..mission import run_mission
    from ..mission.run_dir import write_run
    from ..paths import default_scenario
    from ..scenario import load_scenario

    walls, sim = [], 0.0
    for _ in range(rounds):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            result = run_mission(load_scenario(default_scenario("remus100_paper")))
            write_run(Path(out), result, plots=False)
            walls.append(time.perf_counter() - t0)
            sim = float(result.metrics["mission_time"])
    return {"remus_mission_wall_s": statistics.median(walls), "remus_mission_sim_s": sim}


def batch_bench(steps: int = 300, rounds: int = 5) -> dict[str, float]:
    """64 vehicles through the batched simulator on 2 threads, closed loop (states, LOS, FLCs
    and surge over arrays every control period), against open-loop ``mujoco.rollout`` of the
    same model, states and thread count, side by side (``bench_batch``)."""
    from .bench_batch import batch_physics_steps_per_s

    r = batch_physics_steps_per_s(n_vehicles=64, steps=steps, rounds=rounds, nthread=2)
    return {
        "batch_physics_steps_per_s": float(r["closed_loop_steps_per_s"]),
        "batch_fraction_of_rollout": float(r["closed_loop_fraction"]),
        "batch_open_loop_steps_per_s": float(r["batch_steps_per_s"]),
        "batch_rollout_steps_per_s": float(r["rollout_steps_per_s"]),
    }


def _long_mission_scaling(sc, plan, rounds: int = 2) -> dict[str, float]:
    """The paper route flown once, and ten times over (there and back), interleaved."""
    import dataclasses

    import numpy as np

    from ..mission import Flight

    back = plan.waypoints[::-1][1:]
    legs = [plan.waypoints] + [back if i % 2 == 0 else plan.waypoints[1:] for i in range(9)]
    long_plan = dataclasses.replace(plan, waypoints=np.vstack(legs))
    # The U-turns at the route's ends swing out: a wider workspace keeps them in it.
    grow = np.array([20.0, 20.0, 0.0])
    ws = dataclasses.replace(
        sc.workspace, bounds_min=sc.workspace.bounds_min - grow,
        bounds_max=sc.workspace.bounds_max + grow,
    )  # fmt: skip
    long_sc = dataclasses.replace(
        sc,
        workspace=ws,
        timing=dataclasses.replace(sc.timing, time_limit=11 * sc.timing.time_limit),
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
        "long_mission_ending": flights["long"].outcome,
    }


def full_bench(quick: bool = False) -> dict[str, object]:
    from control.fuzzy import benchmark_eval_us

    figures: dict[str, object] = vehicle_bench(
        seconds=5.0 if quick else 20.0, rounds=3 if quick else 5
    )
    figures.update(remus_vehicle_bench(seconds=5.0 if quick else 20.0, rounds=3 if quick else 5))
    figures.update(rollout_bench(steps=1000 if quick else 5000, rounds=3 if quick else 7))
    figures["flc_eval_us"] = benchmark_eval_us(20_000 if quick else 200_000)
    figures.update(batch_bench(steps=100 if quick else 300, rounds=3 if quick else 5))
    figures.update(mission_bench(rounds=2 if quick else 3))
    figures.update(ekf_bench(rounds=3 if quick else 5))
    figures.update(remus_bench(rounds=1 if quick else 3))
    from ..campaigns.bench import sweep_bench

    figures.update(sweep_bench(runs=16, rounds=1 if quick else 2))
    from ..campaigns.bench_batch import batch_campaign_speedup

    # The whole bundled campaign (60 runs), as the bar names it; --quick: its first 16.
    batched = batch_campaign_speedup(runs=16 if quick else None, rounds=1 if quick else 2,
                                     parts=False)  # fmt: skip
    figures.update({k: v for k, v in batched.items() if k.startswith("batch_campaign_")})
    try:
        from ..envs.bench import env_bench
    except ModuleNotFoundError:  # gymnasium is an extra
        return figures
    figures.update(env_bench(steps=500 if quick else 2000, rounds=3 if quick else 5))
    from ..envs.bench_vector import vector_env_bench

    vector = vector_env_bench(num_envs=64, steps=100 if quick else 200, rounds=3)
    figures.update({k: vector[k] for k in ("vector_env_steps_per_s",
                                           "vector_env_vs_async_speedup")})  # fmt: skip
    return figures
