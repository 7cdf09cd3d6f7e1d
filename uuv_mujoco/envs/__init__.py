"""Gymnasium environments of the paper's UUV (needs ``pip install uuv-mujoco[envs]``).

import gymnasium as gym
import uuv_mujoco.envs  # registers the ids (Gymnasium 1.x's convention; or gym.register_envs)

env = gym.make("uuv_mujoco/WaypointTracking-v0")
env = gym.make("uuv_mujoco.envs:uuv_mujoco/WaypointTracking-v0")  # no import needed

Ids: ``uuv_mujoco/WaypointTracking-v0`` (a random 3D route in open water) and
``uuv_mujoco/ObstacleMission-v0`` (an RRT* route through a random obstacle field, or a
scenario file). Baselines acting through the action space: ``FLCPolicy``, ``PDPolicy``,
``RandomPolicy``; ``evaluate`` runs one over seeded episodes (``uuv-sim env-eval``).
Gymnasium is imported only by the environment modules, so ``uuv-sim`` and the rest of the
package work without it.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .base import UUVEnv
    from .bench import env_bench
    from .evaluation import evaluate
    from .observation import OBSERVATION, RewardWeights
    from .obstacle import ObstacleMissionEnv
    from .policies import FLCPolicy, PDPolicy, RandomPolicy
    from .waypoint import WaypointTrackingEnv

__all__ = ["ENV_IDS", "OBSERVATION", "FLCPolicy", "ObstacleMissionEnv", "PDPolicy",
           "RandomPolicy", "RewardWeights", "UUVEnv", "WaypointTrackingEnv", "env_bench",
           "evaluate", "register_envs"]  # fmt: skip


_LAZY = {
    "UUVEnv": "base",
    "env_bench": "bench",
    "evaluate": "evaluation",
    "ObstacleMissionEnv": "obstacle",
    "OBSERVATION": "observation",
    "RewardWeights": "observation",
    "FLCPolicy": "policies",
    "PDPolicy": "policies",
    "RandomPolicy": "policies",
    "WaypointTrackingEnv": "waypoint",
    "UUVVectorEnv": "vector",
    "vector_env_bench": "bench_vector",
}


# id -> (entry point, max_episode_steps): 200 s and 300 s at the default frame_skip of 10.
ENV_IDS: dict[str, tuple[str, int]] = {
    "uuv_mujoco/WaypointTracking-v0": ("uuv_mujoco.envs.waypoint:WaypointTrackingEnv", 2000),
    "uuv_mujoco/ObstacleMission-v0": ("uuv_mujoco.envs.obstacle:ObstacleMissionEnv", 3000),
}
# id -> the native vector env (gymnasium.make_vec(id, vectorization_mode="vector_entry_point")).
VECTOR_ENTRY_POINTS: dict[str, str] = {
    "uuv_mujoco/WaypointTracking-v0": "uuv_mujoco.envs.vector:WaypointTrackingVectorEnv",
    "uuv_mujoco/ObstacleMission-v0": "uuv_mujoco.envs.vector:ObstacleMissionVectorEnv",
}


def register(gymnasium: ModuleType) -> None:
    """Register the ids with ``gymnasium``; again changes nothing (and warns of nothing)."""
    for env_id, (entry_point, steps) in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=steps,
                               vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id))  # fmt: skip


def register_envs() -> None:
    """Register the ids with Gymnasium (done at import); calling it again changes nothing."""
    import gymnasium

    register(gymnasium)


def _register_if_installed() -> None:
    try:
        register_envs()
    except ModuleNotFoundError as exc:
        if exc.name != "gymnasium":
            raise


_register_if_installed()


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(name)
