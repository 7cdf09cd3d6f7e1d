"""Gymnasium environments of the paper's UUV (needs ``pip install uuv-mujoco[envs]``).

import gymnasium as gym
env = gym.make("uuv_mujoco/WaypointTracking-v0")  # the installed uuv_mujoco_gym.pth registers it
# (importing uuv_mujoco.envs registers the ids too, e.g. when running from a source tree)

Ids: ``uuv_mujoco/WaypointTracking-v0`` (a random 3D route in open water) and
``uuv_mujoco/ObstacleMission-v0`` (an RRT* route through a random obstacle field, or a
scenario file). Baselines acting through the action space: ``FLCPolicy``, ``PDPolicy``,
``RandomPolicy``; ``evaluate`` runs one over seeded episodes (``uuv-sim env-eval``).
Gymnasium is imported only by the environment modules, so ``uuv-sim`` and the rest of the
package work without it.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from uuv_mujoco_gym import ENV_IDS, register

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
}


def register_envs() -> None:
    """Register the ids with Gymnasium; calling it again changes nothing (no warning)."""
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
