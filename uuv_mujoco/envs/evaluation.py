"""Run a baseline policy over seeded episodes: mean return, success rate, cross-track RMS."""

from __future__ import annotations

import math
import time
from collections import Counter
from typing import Any

from ..errors import UserInputError


def make_env(env_id: str, **kwargs: Any):
    """``gymnasium.make`` with a one-line ``UserInputError`` for an id nobody registered."""
    try:
        import gymnasium
    except ModuleNotFoundError:
        raise UserInputError(
            "environments need gymnasium: pip install 'uuv-mujoco[envs]'"
        ) from None
    from . import ENV_IDS, register_envs

    register_envs()
    try:
        return gymnasium.make(env_id, **kwargs)
    except gymnasium.error.Error as exc:
        known = ", ".join(ENV_IDS)
        msg = " ".join(str(exc).split())
        raise UserInputError(f"unknown environment {env_id!r} ({msg}; ours: {known})") from None


def make_policy(name: str, env: Any, seed: int = 0):
    from .policies import POLICIES, RandomPolicy

    if name not in POLICIES:
        raise UserInputError(f"unknown policy {name!r} (known: {', '.join(POLICIES)})")
    return RandomPolicy(env, seed) if POLICIES[name] is RandomPolicy else POLICIES[name](env)


def run_episode(env: Any, policy: Any, seed: int) -> dict[str, Any]:
    """One episode from ``reset(seed=seed)``; the cross-track RMS is over every env step."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    total, squares, n = 0.0, info["cross_track"] ** 2, 1
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += float(reward)
        squares += info["cross_track"] ** 2
        n += 1
        if terminated or truncated:
            break
    return {
        "seed": seed,
        "return": total,
        "success": bool(info["success"]),
        "ending": info["ending"] or ("time_limit" if truncated else "stopped"),
        "cross_track_rms": math.sqrt(squares / n),
        "steps": n - 1,
        "sim_time_s": float(info["t"]),
    }


def evaluate(
    env_id: str, policy: str = "flc", episodes: int = 5, seed: int = 0, **env_kwargs: Any
) -> dict[str, Any]:
    """``policy`` ("flc", "pd" or "random") on ``episodes`` episodes seeded seed, seed + 1, ..."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise UserInputError(f"episodes: needs an integer >= 1, got {episodes!r}")
    env = make_env(env_id, **env_kwargs)
    try:
        agent = make_policy(policy, env, seed)
        t0 = time.perf_counter()
        runs = [run_episode(env, agent, seed + i) for i in range(episodes)]
        wall = time.perf_counter() - t0
    finally:
        env.close()
    returns = [r["return"] for r in runs]
    mean = sum(returns) / len(runs)
    return {
        "env": env_id,
        "policy": policy,
        "episodes": episodes,
        "seed": seed,
        "mean_return": mean,
        "std_return": math.sqrt(sum((x - mean) ** 2 for x in returns) / len(runs)),
        "success_rate": sum(r["success"] for r in runs) / len(runs),
        "cross_track_rms_mean": sum(r["cross_track_rms"] for r in runs) / len(runs),
        "endings": dict(Counter(r["ending"] for r in runs)),
        "env_steps": sum(r["steps"] for r in runs),
        "wall_s": wall,
        "runs": runs,
    }
