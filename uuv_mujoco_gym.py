"""uuv-mujoco's Gymnasium ids, registered whenever ``gymnasium`` is imported.

Gymnasium 1.x reads no plugin entry points, so ``gymnasium.make("uuv_mujoco/...")`` would
need ``import uuv_mujoco.envs`` first. Instead ``uuv_mujoco_gym.pth``, installed beside this
module, calls ``install()`` at interpreter start: it imports nothing heavy, and only when
gymnasium is first imported does it register the ids, with string entry points, so
uuv_mujoco itself is imported by ``gymnasium.make``.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.util
import sys
from types import ModuleType
from typing import Any

# id -> (entry point, max_episode_steps): 200 s and 300 s at the default frame_skip of 10.
ENV_IDS: dict[str, tuple[str, int]] = {
    "uuv_mujoco/WaypointTracking-v0": ("uuv_mujoco.envs.waypoint:WaypointTrackingEnv", 2000),
    "uuv_mujoco/ObstacleMission-v0": ("uuv_mujoco.envs.obstacle:ObstacleMissionEnv", 3000),
}


def register(gymnasium: ModuleType) -> None:
    """Register the ids; calling it again changes nothing (and warns of nothing)."""
    for env_id, (entry_point, steps) in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=steps)


class _AfterGymnasiumImport(importlib.abc.MetaPathFinder):
    """Finds gymnasium once, and registers the ids right after its module has run."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        run_module = spec.loader.exec_module

        def run_then_register(module: ModuleType) -> None:
            run_module(module)
            with contextlib.suppress(Exception):  # never break gymnasium's own import
                register(module)

        spec.loader.exec_module = run_then_register  # type: ignore[method-assign]
        return spec


def install() -> None:
    if "gymnasium" in sys.modules:
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _AfterGymnasiumImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasiumImport())
