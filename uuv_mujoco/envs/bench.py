"""``env_bench``: environment throughput, one env and AsyncVectorEnv of 1 and 2, side by side.

The runners alternate in rounds (single, async 1, async 2, single, ...) and each figure is the
median over the rounds, so machine load affects every side alike. Actions are seeded uniform
random ones, so episodes end (contact, workspace) and the automatic resets, each of which
composes and compiles a new scene, are part of the figures as they are of training.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from typing import Any

ENV_ID = "uuv_mujoco/WaypointTracking-v0"


def _single(env_id: str, steps: int) -> Callable[[], float]:
    from .evaluation import make_env

    env = make_env(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)

    def run() -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - t0)

    run.close = env.close  # type: ignore[attr-defined]
    run.dt = env.unwrapped.dt  # type: ignore[attr-defined]
    return run


def _vector(env_id: str, n: int, steps: int) -> Callable[[], float]:
    import gymnasium

    from .evaluation import make_env

    make_env(env_id).close()  # a bad id fails here, in this process, in one line
    vec = gymnasium.vector.AsyncVectorEnv([lambda: gymnasium.make(env_id)] * n)
    return timed_vector_steps(vec, n, steps)


def timed_vector_steps(vec: Any, n: int, steps: int) -> Callable[[], float]:
    """A runner: ``steps`` seeded random-action steps of the vector env ``vec`` (``n``
    sub-environments), returning env steps per second; ``run.close`` closes ``vec``."""
    vec.action_space.seed(0)
    vec.reset(seed=0)

    def run() -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            vec.step(vec.action_space.sample())  # NEXT_STEP autoreset inside
        return n * steps / (time.perf_counter() - t0)

    run.close = vec.close  # type: ignore[attr-defined]
    return run


def env_bench(steps: int = 2000, rounds: int = 5, env_id: str = ENV_ID) -> dict[str, Any]:
    """Env steps per second of ``env_id`` at its default frame_skip, and the AsyncVectorEnv
    speed-up of 2 environments over 1 (total env steps per second, 2 against 1).

    Returns ``env_steps_per_s`` (one env in this process, TimeLimit and checker wrappers as
    ``gymnasium.make`` gives), ``vector_env_speedup_2`` (async 2 / async 1),
    ``vector_env_speedup_2_vs_single`` (async 2 / the in-process env), the async rates, the
    simulated seconds per env step, and the load average when it started.
    """
    runners = {
        "single": _single(env_id, steps),
        "async1": _vector(env_id, 1, steps),
        "async2": _vector(env_id, 2, steps),
    }
    rates: dict[str, list[float]] = {k: [] for k in runners}
    ratios: list[float] = []
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    try:
        for _ in range(rounds):
            for name, run in runners.items():
                rates[name].append(run())
            ratios.append(rates["async2"][-1] / rates["async1"][-1])
    finally:
        for run in runners.values():
            run.close()  # type: ignore[attr-defined]
    med = {k: statistics.median(v) for k, v in rates.items()}
    return {
        "env_steps_per_s": med["single"],
        "env_sim_s_per_step": runners["single"].dt,  # type: ignore[attr-defined]
        "async1_env_steps_per_s": med["async1"],
        "async2_env_steps_per_s": med["async2"],
        "vector_env_speedup_2": statistics.median(ratios),
        "vector_env_speedup_2_vs_single": med["async2"] / med["single"],
        "env_bench_load_average": load,
        "env_bench_cpus": os.cpu_count(),
    }
