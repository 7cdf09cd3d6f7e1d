"""The native vector env (uuv_mujoco/envs/vector.py) against Gymnasium's own SyncVectorEnv of
single environments (``gymnasium.make(id)``, TimeLimit included): each sub-environment is a
single env fed the same seed sequence and actions, and Gymnasium's code does the autoresets
and merges the infos, so the reference shares nothing with the code under test but the
single environment itself.

Gymnasium 1.4 has no checker for vector envs (``check_env`` takes single envs only), so the
vector API is checked here: the spaces are ``batch_space`` of the single env's (float32 Box),
``single_*_space`` are set, reset/step return arrays of the batched shapes and dtypes inside
the spaces, new arrays every call, ``metadata["autoreset_mode"]``, and make_vec's spec.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space
from numpy.testing import assert_array_equal

import uuv_mujoco.envs  # noqa: F401  (registers the ids)
from uuv_mujoco.envs.vector import UUVVectorEnv

WAYPOINT, OBSTACLE = "uuv_mujoco/WaypointTracking-v0", "uuv_mujoco/ObstacleMission-v0"
N = 3
# Short episodes, so that 500 steps see many autoresets, and tight workspaces, so that random
# actions end some early (seabed, obstacles, leaving the workspace); a cheaper RRT* plan.
LIMITS = {WAYPOINT: 150, OBSTACLE: 150}
KWARGS = {
    WAYPOINT: {"margin": 2.0, "margin_depth": 1.5},
    OBSTACLE: {"planner_iterations": 300, "size": (40, 20, 10), "start_speed": 1.0},
}


def _native(env_id: str, mode: AutoresetMode, **kw) -> UUVVectorEnv:
    vec = gym.make_vec(env_id, num_envs=N, vectorization_mode="vector_entry_point",
                       max_episode_steps=LIMITS[env_id], autoreset_mode=mode,
                       **KWARGS[env_id], **kw)  # fmt: skip
    assert isinstance(vec, UUVVectorEnv)
    return vec


def _reference(env_id: str, mode: AutoresetMode, **kw) -> SyncVectorEnv:
    def make() -> gym.Env:
        return gym.make(env_id, max_episode_steps=LIMITS[env_id], **KWARGS[env_id], **kw)

    return SyncVectorEnv([make] * N, autoreset_mode=mode)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", [WAYPOINT, OBSTACLE])
def test_each_sub_env_is_the_single_env(env_id: str, mode: AutoresetMode) -> None:
    vec, ref = _native(env_id, mode), _reference(env_id, mode)
    try:
        assert vec.metadata["autoreset_mode"] is mode
        obs, info = vec.reset(seed=11)
        ref_obs, ref_info = ref.reset(seed=11)  # sub-env i gets 11 + i in both
        assert_array_equal(obs, ref_obs)
        assert data_equivalence(info, ref_info, exact=True)
        rng = np.random.default_rng(3)
        ends = {"terminated": 0, "truncated": 0}
        for k in range(500):
            actions = rng.uniform(-1.0, 1.0, (N, 2))
            got, want = vec.step(actions), ref.step(actions)
            for name, a, b in zip(
                ("obs", "reward", "terminated", "truncated"), got, want, strict=False
            ):
                assert a.dtype == b.dtype, (k, name)
                assert_array_equal(a, b, err_msg=f"step {k}: {name}")
            assert data_equivalence(got[4], want[4], exact=True), f"step {k}: info"
            ends["terminated"] += int(got[2].sum())
            ends["truncated"] += int(got[3].sum())
        # Several autoresets of both kinds happened, so they were compared too.
        assert ends["truncated"] >= 2 and ends["terminated"] >= 3, ends
    finally:
        vec.close()
        ref.close()


def test_a_diverging_sub_env_ends_alone() -> None:
    mode = AutoresetMode.NEXT_STEP
    vec, ref = _native(WAYPOINT, mode), _reference(WAYPOINT, mode)
    try:
        vec.reset(seed=4)
        ref.reset(seed=4)
        # The same absurd push on sub-env 1 in both: its physics blows up in the first step.
        vec.envs[1].world.sim.set_external_force((1e200, 0.0, 0.0))
        ref.envs[1].unwrapped.world.sim.set_external_force((1e200, 0.0, 0.0))
        actions = np.full((N, 2), 0.1)
        got, want = vec.step(actions), ref.step(actions)
        assert got[2].tolist() == [False, True, False]
        assert got[4]["ending"][1] == "diverged"
        assert "simulation diverged" in got[4]["ending_detail"][1]
        for a, b in zip(got[:4], want[:4], strict=True):
            assert_array_equal(a, b)
        assert data_equivalence(got[4], want[4], exact=True)
        for _ in range(5):  # the others fly on; sub-env 1 is reset by the next step
            got, want = vec.step(actions), ref.step(actions)
            assert_array_equal(got[0], want[0])
            assert not got[2].any()
    finally:
        vec.close()
        ref.close()


def test_vector_api_spaces_and_shapes() -> None:
    vec = _native(WAYPOINT, AutoresetMode.NEXT_STEP)
    single = gym.make(WAYPOINT)
    try:
        assert vec.single_observation_space == single.observation_space
        assert vec.single_action_space == single.action_space
        assert vec.observation_space == batch_space(single.observation_space, N)
        assert vec.action_space == batch_space(single.action_space, N)
        assert vec.observation_space.dtype == np.float32 == vec.single_observation_space.dtype
        assert vec.num_envs == N and vec.spec is not None and vec.spec.id == WAYPOINT
        obs, info = vec.reset(seed=0)
        assert obs.shape == (N, 17) and obs.dtype == np.float32
        assert vec.observation_space.contains(obs) and isinstance(info, dict)
        vec.action_space.seed(0)
        out = vec.step(vec.action_space.sample())
        obs2, rew, term, trunc, info = out
        assert vec.observation_space.contains(obs2) and obs2 is not obs
        assert rew.shape == (N,) and rew.dtype == np.float64
        assert term.shape == trunc.shape == (N,) and term.dtype == trunc.dtype == np.bool_
        assert info["t"].shape == (N,) and info["_t"].all()
        assert vec.step(vec.action_space.sample())[0] is not obs2  # never handed out twice
        assert len(vec.np_random_seed) == N
    finally:
        vec.close()
        single.close()


def test_same_seed_same_run_and_reset_mask() -> None:
    runs = []
    for seed in (7, 7, 8):
        vec = _native(WAYPOINT, AutoresetMode.NEXT_STEP)
        rng = np.random.default_rng(0)
        obs = [vec.reset(seed=seed)[0]]
        for _ in range(120):
            obs.append(vec.step(rng.uniform(-1, 1, (N, 2)))[0])
        runs.append(np.array(obs))
        if seed == 8:  # reset_mask: only sub-env 2 starts again, with its own seed
            before = obs[-1]
            mask = np.array([False, False, True])
            again, info = vec.reset(seed=[None, None, 9], options={"reset_mask": mask})
            assert_array_equal(again[:2], before[:2])
            single = gym.make(WAYPOINT, **KWARGS[WAYPOINT])
            assert_array_equal(again[2], single.reset(seed=9)[0])
            assert info["_t"].tolist() == [False, False, True]
            single.close()
        vec.close()
    assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_bad_arguments_are_refused_by_name() -> None:
    for kwargs, name in (
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": 2, "autoreset_mode": "disabled"}, "autoreset_mode"),
        ({"num_envs": 2, "autoreset_mode": "sometimes"}, "autoreset_mode"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps"),
        ({"num_envs": 2, "nthread": 0}, "nthread"),
        ({"num_envs": 2, "frame_skip": 0}, "frame_skip"),
    ):
        with pytest.raises(ValueError, match=name):
            gym.make_vec(WAYPOINT, vectorization_mode="vector_entry_point", **kwargs)
    vec = gym.make_vec(WAYPOINT, num_envs=2, vectorization_mode="vector_entry_point")
    try:
        with pytest.raises(RuntimeError, match="reset"):
            vec.step(np.zeros((2, 2)))
        with pytest.raises(ValueError, match="seed"):
            vec.reset(seed=[1, 2, 3])
        with pytest.raises(ValueError, match="reset_mask"):
            vec.reset(options={"reset_mask": [True, False]})
        with pytest.raises(ValueError, match="unknown key"):
            vec.reset(options={"no_such_option": 1})
        vec.reset(seed=0)
        for bad in (np.zeros((2, 3)), np.zeros(2), np.full((2, 2), np.nan)):
            with pytest.raises(ValueError, match="actions"):
                vec.step(bad)
    finally:
        vec.close()
