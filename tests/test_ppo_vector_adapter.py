"""examples/train_ppo_vector.py's ``NativeVecEnv`` (a SAME_STEP Gymnasium vector env as an SB3
``VecEnv``) against SB3's own ``DummyVecEnv`` of ``gymnasium.make(id)`` envs: SB3's code does
the autoresets and writes ``terminal_observation`` / ``TimeLimit.truncated`` there, so the
reference shares nothing with the adapter but the single environment."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from numpy.testing import assert_array_equal

pytest.importorskip("stable_baselines3")
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import DummyVecEnv

import uuv_mujoco.envs  # noqa: F401  (registers the ids)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ENV_ID = "uuv_mujoco/WaypointTracking-v0"
N, LIMIT = 3, 150
# Short episodes and a tight workspace: random actions end episodes both ways.
KWARGS = {"margin": 2.0, "margin_depth": 1.5}


@pytest.fixture(scope="module")
def example():
    sys.path.insert(0, str(EXAMPLES))  # the example imports train_ppo.py beside it
    path = EXAMPLES / "train_ppo_vector.py"
    spec = importlib.util.spec_from_file_location("train_ppo_vector", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    sys.path.remove(str(EXAMPLES))


def _native(example, mode: AutoresetMode = AutoresetMode.SAME_STEP):
    vec = gym.make_vec(ENV_ID, num_envs=N, vectorization_mode="vector_entry_point",
                       max_episode_steps=LIMIT, autoreset_mode=mode, **KWARGS)  # fmt: skip
    return example.NativeVecEnv(vec)


def _assert_info_equal(got: dict, want: dict, where: str) -> None:
    assert set(got) == set(want), where
    for key, value in want.items():
        assert_array_equal(got[key], value, err_msg=f"{where}: {key}")


def test_the_adapter_steps_as_dummy_vec_env(example) -> None:
    vec = _native(example)
    ref = DummyVecEnv([lambda: gym.make(ENV_ID, max_episode_steps=LIMIT, **KWARGS)] * N)
    try:
        vec.seed(11)  # sub-env i gets 11 + i in both
        ref.seed(11)
        assert_array_equal(vec.reset(), ref.reset())
        for i in range(N):
            _assert_info_equal(vec.reset_infos[i], ref.reset_infos[i], f"reset {i}")
        rng = np.random.default_rng(3)
        ends = {"terminated": 0, "truncated": 0}
        for k in range(400):
            actions = rng.uniform(-1.0, 1.0, (N, 2)).astype(np.float32)
            vec.step_async(actions)
            ref.step_async(actions)
            obs, rew, done, infos = vec.step_wait()
            r_obs, r_rew, r_done, r_infos = ref.step_wait()
            for name, a, b in (("obs", obs, r_obs), ("reward", rew, r_rew), ("done", done, r_done)):
                assert a.dtype == b.dtype, (k, name)
                assert_array_equal(a, b, err_msg=f"step {k}: {name}")
            for i in range(N):
                _assert_info_equal(infos[i], r_infos[i], f"step {k} env {i}")
                if done[i]:  # the new episode's reset info, kept apart as SB3 does
                    _assert_info_equal(vec.reset_infos[i], ref.reset_infos[i], f"reset {k} {i}")
                    key = "truncated" if infos[i]["TimeLimit.truncated"] else "terminated"
                    ends[key] += 1
        # Both kinds of episode end happened, so terminal observations were compared too.
        assert ends["truncated"] >= 2 and ends["terminated"] >= 3, ends
    finally:
        vec.close()
        ref.close()


def test_split_infos_keeps_only_the_masked_entries(example) -> None:
    infos = {"a": np.array([1.0, 2.0, 3.0]), "_a": np.array([True, False, True]),
             "final_info": {"b": np.array([0, 7, 0]), "_b": np.array([False, True, False])},
             "_final_info": np.array([False, True, False])}  # fmt: skip
    assert example.split_infos(infos, 3) == [{"a": 1.0}, {"final_info": {"b": 7}}, {"a": 3.0}]


def test_next_step_autoreset_is_refused(example) -> None:
    with pytest.raises(ValueError, match="venv: needs autoreset_mode"):
        _native(example, AutoresetMode.NEXT_STEP)
