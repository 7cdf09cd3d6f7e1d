"""Open-water episodes on the last episode's compiled model (envs/scene_reuse.py).

The references are MuJoCo's compiler and the uncached environment: after each reset of an env
that reuses its model, every MjModel field equals that of a fresh ``World`` compiled for the
same scenario, and MjData after the reset equals the fresh one's; episodes flown with random
actions (seabed contacts, leaving the workspace, a current) equal those of an environment
whose reuse is switched off, bit for bit. Configurations that need a compile still get one.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from numpy.testing import assert_array_equal

import uuv_mujoco.envs  # noqa: F401  (registers the ids)
from uuv_mujoco.envs import base
from uuv_mujoco.envs.world import World

WAYPOINT = "uuv_mujoco/WaypointTracking-v0"


def _arrays(obj: Any, prefix: str = "") -> dict[str, np.ndarray]:
    """Every numeric array or number of an MjModel/MjData (and its opt, stat, vis parts)."""
    out: dict[str, np.ndarray] = {}
    for name in dir(obj):
        if name.startswith("_") or name in ("buffer", "arena", "plugin_data"):  # addresses
            continue
        try:
            value = getattr(obj, name)
        except Exception:  # properties MuJoCo refuses to give (e.g. deprecated ones)
            continue
        if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
            out[prefix + name] = value.copy()
        elif isinstance(value, int | float) and not isinstance(value, bool) and prefix:
            out[prefix + name] = np.array(value)
        elif (name in ("opt", "stat", "vis") or prefix.startswith("vis.")) and not (
            callable(value) or isinstance(value, str | bytes)
        ):
            out.update(_arrays(value, f"{prefix}{name}."))
    return out


def _assert_same(got: dict[str, np.ndarray], want: dict[str, np.ndarray], what: str) -> None:
    assert got.keys() == want.keys(), what
    for key, value in want.items():
        assert value.shape == got[key].shape, f"{what}: {key}"
        bits = got[key].reshape(-1).view(np.uint8), value.reshape(-1).view(np.uint8)
        assert_array_equal(*bits, f"{what}: {key}")


def test_a_reused_model_and_its_data_equal_a_fresh_compile() -> None:
    env = gym.make(WAYPOINT, current_speed=0.4).unwrapped
    fields = _arrays(mujoco.MjModel.from_xml_string("<mujoco/>"))
    assert {"geom_pos", "geom_size", "bvh_aabb", "stat.center", "stat.extent"} <= set(fields)
    sims = set()
    try:
        for seed in range(12):
            env.reset(seed=seed)
            world = env.world
            sims.add(id(world.sim))
            fresh = World(world.scenario, world.points, world.sim.config)
            s, u = env._state, world.scenario.vehicle.initial.u
            # The episode's own start on the fresh one, as UUVEnv._start and _set_current do.
            fresh.sim.reset((s.x, s.y, s.z), theta=s.theta, psi=s.psi,
                            body_velocity=(u, 0, 0, 0, 0, 0))  # fmt: skip
            fresh.sim.set_current(world.sim.current_ned)
            _assert_same(_arrays(world.sim.model), _arrays(fresh.sim.model), f"model {seed}")
            _assert_same(_arrays(world.sim.data), _arrays(fresh.sim.data), f"data {seed}")
            fresh.close()
    finally:
        env.close()
    assert len(sims) == 1  # every episode after the first reused the model


def _episodes(env: gym.Env, seed: int, episodes: int) -> list[tuple]:
    rng = np.random.default_rng(seed)
    out = []
    obs, info = env.reset(seed=seed)
    out.append((obs, info))
    for _ in range(episodes):
        done = False
        while not done:
            obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
            out.append((obs, reward, term, trunc, info))
            done = term or trunc
        out.append(env.reset())
    return out


@pytest.mark.parametrize("kwargs", [{"margin": 2.0, "margin_depth": 1.5},
                                    {"current_speed": (0.2, 0.6), "margin": 4.0}])  # fmt: skip
def test_episodes_equal_those_of_the_compiling_env(
    kwargs: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    env = gym.make(WAYPOINT, max_episode_steps=120, **kwargs)
    got = _episodes(env, 5, 8)
    sim = env.unwrapped.world.sim
    env.close()
    monkeypatch.setattr(base, "reuse_open_water", lambda *a: None)  # the compile every reset
    ref = gym.make(WAYPOINT, max_episode_steps=120, **kwargs)
    want = _episodes(ref, 5, 8)
    assert ref.unwrapped.world.sim is not sim
    ref.close()
    assert len(got) == len(want)
    endings = {w[-1]["ending"] for w in want if len(w) == 5}
    assert {"contact", "left_workspace"} & endings or "current_speed" in kwargs, endings
    for k, (a, b) in enumerate(zip(got, want, strict=True)):
        assert data_equivalence(a, b, exact=True), f"record {k}"


def test_other_scenes_and_configurations_still_compile() -> None:
    env = gym.make(WAYPOINT, coefficient_range=0.3).unwrapped  # new hydro numerics each time
    env.reset(seed=0)
    first = env.world.sim
    env.reset(seed=1)
    assert env.world.sim is not first
    env.close()
    obst = gym.make("uuv_mujoco/ObstacleMission-v0", planner_iterations=300).unwrapped
    obst.reset(seed=0)
    first = obst.world.sim
    obst.reset(seed=1)  # another obstacle field
    assert obst.world.sim is not first
    obst.close()
