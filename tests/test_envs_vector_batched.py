"""The vector env's batched observation path (envs/vector_observe.py) and its scalar fallback.

As in test_envs_vector.py the reference is Gymnasium's SyncVectorEnv of single environments:
here for the set-ups that test does not fly, the surge in the action (a mean over three
squares in the effort term), other reward weights, a current, and the set-ups the batch leaves
to the scalar ``_observe`` (a navigation filter, integer weights that change the info dtypes).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from numpy.testing import assert_array_equal

import uuv_mujoco.envs  # noqa: F401  (registers the ids)

WAYPOINT = "uuv_mujoco/WaypointTracking-v0"
N, STEPS, LIMIT = 3, 450, 150
TIGHT = {"margin": 2.0, "margin_depth": 1.5}


def _compare(kwargs: dict[str, Any], batched: bool, mode: AutoresetMode) -> dict[str, int]:
    vec = gym.make_vec(WAYPOINT, num_envs=N, vectorization_mode="vector_entry_point",
                       max_episode_steps=LIMIT, autoreset_mode=mode, **kwargs)  # fmt: skip
    ref = SyncVectorEnv(
        [lambda: gym.make(WAYPOINT, max_episode_steps=LIMIT, **kwargs)] * N, autoreset_mode=mode
    )
    ends = {"terminated": 0, "truncated": 0}
    try:
        assert (vec.unwrapped._observer is not None) == batched
        got, want = vec.reset(seed=11), ref.reset(seed=11)
        assert_array_equal(got[0], want[0])
        assert data_equivalence(got[1], want[1], exact=True)
        rng = np.random.default_rng(3)
        for k in range(STEPS):
            actions = rng.uniform(-1.0, 1.0, vec.action_space.shape)
            got, want = vec.step(actions), ref.step(actions)
            for a, b in zip(got[:4], want[:4], strict=True):
                assert a.dtype == b.dtype, k
                assert_array_equal(a, b, err_msg=f"step {k}")
            assert data_equivalence(got[4], want[4], exact=True), f"step {k}: info"
            ends["terminated"] += int(got[2].sum())
            ends["truncated"] += int(got[3].sum())
    finally:
        vec.close()
        ref.close()
    return ends


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_surge_in_the_action_and_other_weights_are_batched(mode: AutoresetMode) -> None:
    weights = {"progress": 2.0, "cross_track": 0.3, "cross_track_cap": 3, "effort": 0.2,
               "goal": 5.0, "failure": 1.5}  # fmt: skip
    kwargs = {**TIGHT, "control_surge": True, "reward_weights": weights,
              "current_speed": (0.1, 0.5)}  # fmt: skip
    ends = _compare(kwargs, batched=True, mode=mode)
    assert ends["terminated"] >= 2 and ends["truncated"] >= 1, ends


def test_a_navigation_filter_falls_back_to_the_scalar_observe() -> None:
    ends = _compare({**TIGHT, "observe": "estimate"}, batched=False, mode=AutoresetMode.SAME_STEP)
    assert sum(ends.values()) >= 2, ends


def test_integer_terminal_weights_fall_back_to_the_scalar_observe() -> None:
    # An int goal/failure makes the scalar info's reward_terminal an int where it is paid, so
    # the merged dtype depends on which sub-env paid first: the scalar loop keeps that.
    kwargs = {**TIGHT, "reward_weights": {"goal": 10, "failure": 10}}
    ends = _compare(kwargs, batched=False, mode=AutoresetMode.NEXT_STEP)
    assert ends["terminated"] >= 2, ends
