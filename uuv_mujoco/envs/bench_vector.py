"""``vector_env_bench``: the native vector env against ``AsyncVectorEnv`` of 2, one run.

Both sides take seeded uniform random actions on WaypointTracking-v0, so episodes end
(contact with the seabed, leaving the workspace) and the automatic resets (open water: the
last episode's model retargeted, scene_reuse.py, on both sides) are part of both figures.
The runners alternate in rounds and each figure is the median over the rounds, so machine
load affects both sides alike.
"""

from __future__ import annotations

import os
import statistics
from collections.abc import Callable
from typing import Any

ENV_ID = "uuv_mujoco/WaypointTracking-v0"


def _native(num_envs: int, steps: int, frame_skip: int) -> Callable[[], float]:
    import gymnasium

    from . import register_envs
    from .bench import timed_vector_steps

    register_envs()
    vec = gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point",
                             frame_skip=frame_skip)  # fmt: skip
    return timed_vector_steps(vec, num_envs, steps)


def _async(num_envs: int, steps: int, frame_skip: int) -> Callable[[], float]:
    import gymnasium

    from . import register_envs
    from .bench import timed_vector_steps

    register_envs()
    vec = gymnasium.vector.AsyncVectorEnv(
        [lambda: gymnasium.make(ENV_ID, frame_skip=frame_skip)] * num_envs
    )
    return timed_vector_steps(vec, num_envs, steps)


def vector_env_bench(
    num_envs: int = 64, steps: int = 200, frame_skip: int = 10, rounds: int = 3
) -> dict[str, Any]:
    """Total env steps per second of the native vector env (``num_envs`` sub-envs, ``steps``
    vector steps per round) and of ``AsyncVectorEnv`` of 2 single envs (``steps * num_envs
    / 2`` steps each per round, so both sides run about as long).

    Returns ``vector_env_steps_per_s``, ``vector_env_vs_async_speedup`` (the native rate over
    the async one, the median of the per-round ratios), ``async2_env_steps_per_s``, the
    settings, and the load average when it started.
    """
    for name, value in (("num_envs", num_envs), ("steps", steps), ("frame_skip", frame_skip),
                        ("rounds", rounds)):  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name}: needs an integer >= 1, got {value!r}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    native = _native(num_envs, steps, frame_skip)
    async2 = _async(2, max(1, steps * num_envs // 2), frame_skip)
    rates: dict[str, list[float]] = {"native": [], "async2": []}
    try:
        for _ in range(rounds):
            rates["native"].append(native())
            rates["async2"].append(async2())
    finally:
        native.close()  # type: ignore[attr-defined]
        async2.close()  # type: ignore[attr-defined]
    ratios = [a / b for a, b in zip(rates["native"], rates["async2"], strict=True)]
    return {
        "vector_env_steps_per_s": statistics.median(rates["native"]),
        "vector_env_vs_async_speedup": statistics.median(ratios),
        "async2_env_steps_per_s": statistics.median(rates["async2"]),
        "vector_env_num_envs": num_envs,
        "vector_env_frame_skip": frame_skip,
        "vector_env_bench_load_average": load,
        "vector_env_bench_cpus": os.cpu_count(),
    }
