"""The environments' episodes: how they end, the baselines, rendering, env-eval, the bench."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import uuv_mujoco.envs as envs  # noqa: E402
from uuv_mujoco.cli import main  # noqa: E402
from uuv_mujoco.envs.evaluation import evaluate  # noqa: E402
from uuv_mujoco.envs.render import RenderUnavailableError, gl_unavailable_reason  # noqa: E402
from uuv_mujoco.paths import default_scenario  # noqa: E402

WT = "uuv_mujoco/WaypointTracking-v0"
OM = "uuv_mujoco/ObstacleMission-v0"
QUIET = {"start_position_noise": 0.0, "start_heading_noise_deg": 0.0}


def _fly(env, policy, options: dict, seed: int = 0) -> tuple[dict, float, bool, bool, int]:
    obs, _ = env.reset(seed=seed, options=options)
    total, n = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        n += 1
        if terminated or truncated:
            return info, total, terminated, truncated, n


def test_terminated_on_contact_when_the_route_runs_through_an_obstacle() -> None:
    env = gym.make(OM)
    scenario = {
        "workspace": {"x": [-5.0, 40.0], "y": [-10.0, 10.0], "depth": [0.0, 15.0]},
        "route": {"waypoints": [[0.0, 0.0, 6.0], [30.0, 0.0, 6.0]]},  # not planned: straight
        "obstacles": [{"type": "sphere", "name": "rock", "position": [12.0, 0.0, 6.0],
                       "radius": 2.0}],
    }  # fmt: skip
    info, _, terminated, truncated, _ = _fly(
        env, envs.FLCPolicy(env), {"scenario": scenario, **QUIET}
    )
    assert terminated and not truncated
    assert info["ending"] == "contact" and "rock" in info["ending_detail"]
    assert not info["success"] and info["reward_terminal"] == -10.0
    env.close()


def test_terminated_on_leaving_the_workspace() -> None:
    env = gym.make(WT, margin=3.0)
    route = [[0.0, 0.0, 5.0], [20.0, 0.0, 5.0], [20.0, 20.0, 5.0]]
    hold = lambda obs: np.zeros(2, np.float32)  # noqa: E731  # never turns for the corner
    info, _, terminated, _, _ = _fly(env, hold, {"waypoints": route, **QUIET})
    assert terminated and info["ending"] == "left_workspace" and not info["success"]
    env.close()


def test_terminated_with_success_on_reaching_the_goal() -> None:
    env = gym.make(WT)
    info, total, terminated, _, _ = _fly(
        env, envs.FLCPolicy(env), {"waypoints": [[0.0, 0.0, 5.0], [12.0, 0.0, 5.0]], **QUIET}
    )
    assert terminated and info["success"] and info["ending"] == "goal"
    assert info["waypoint_index"] == info["waypoints_total"] == 1
    assert info["reward_terminal"] == 10.0 and total > 10.0  # progress ~12 m on top
    with pytest.raises(RuntimeError, match="call reset"):  # no second goal bonus
        env.step(np.zeros(2, np.float32))
    env.close()


def test_truncated_by_the_time_limit() -> None:
    env = gym.make(WT, max_episode_steps=4)
    info, _, terminated, truncated, n = _fly(env, lambda obs: np.zeros(2, np.float32), {})
    assert truncated and not terminated and n == 4 and info["ending"] == ""
    assert info["t"] == pytest.approx(4 * env.unwrapped.dt)
    env.close()


def test_a_scenario_file_is_planned_once_and_flown() -> None:
    env = gym.make(OM)
    env.reset(seed=0, options={"scenario": str(default_scenario())})
    world, plan = env.unwrapped.world, env.unwrapped.plan
    obs, _ = env.reset(seed=1, options={"scenario": str(default_scenario())})
    assert env.unwrapped.world is world and env.unwrapped.plan is plan  # kept, not rebuilt
    assert len(world.scenario.obstacles) == 6 and np.array_equal(world.points, plan.waypoints)
    obs, *_ = env.step(envs.FLCPolicy(env)(obs))
    assert env.observation_space.contains(obs)
    env.close()


def test_flc_succeeds_where_random_does_not() -> None:
    flc = evaluate(WT, "flc", episodes=3, seed=10)
    rnd = evaluate(WT, "random", episodes=3, seed=10)
    assert flc["success_rate"] == 1.0 and flc["cross_track_rms_mean"] < 1.0
    assert rnd["success_rate"] <= 1 / 3 and rnd["mean_return"] < flc["mean_return"] - 30


def test_render_gives_frames_or_a_one_line_error() -> None:
    env = gym.make(WT, render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    if gl_unavailable_reason() is None:
        frame = env.render()
        assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.any()
    else:
        with pytest.raises(RenderUnavailableError) as err:
            env.render()
        assert "\n" not in str(err.value) and "MUJOCO_GL" in str(err.value)
    env.close()


_RENDER = """
import gymnasium as gym
from uuv_mujoco.envs.render import RenderUnavailableError
env = gym.make("uuv_mujoco.envs:uuv_mujoco/WaypointTracking-v0", render_mode="rgb_array",
               width=64, height=48)
env.reset(seed=0)
try:
    print("frame", env.render().shape)
except RenderUnavailableError as exc:
    print("error", exc)
"""


@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_headless_backends_render_or_say_what_is_missing(backend: str) -> None:
    # MUJOCO_GL is read when mujoco is first imported: a fresh interpreter per backend.
    env = {**os.environ, "MUJOCO_GL": backend}
    out = subprocess.run(
        [sys.executable, "-c", _RENDER], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1, out.stdout
    assert lines[0] == "frame (48, 64, 3)" or lines[0].startswith(
        f"error rgb_array rendering needs OpenGL and MUJOCO_GL={backend}"
    )


def test_env_eval_prints_the_figures(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["env-eval", WT, "--policy", "pd", "--episodes", "1", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "mean return" in out and "success rate       1.00" in out and "cross-track" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["env-eval", "nope/Nothing-v0"],
        ["env-eval", "CartPole-v9"],
        ["env-eval", WT, "--policy", "ppo"],
        ["env-eval", WT, "--episodes", "0"],
        ["env-eval", WT, "--episodes", "many"],
    ],
)
def test_env_eval_bad_input_is_one_line_and_exit_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors (choices, types)
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


def test_env_bench_reports_its_figures() -> None:
    figures = envs.env_bench(steps=30, rounds=1)
    assert figures["env_steps_per_s"] > 0 and figures["vector_env_speedup_2"] > 0
    assert figures["env_sim_s_per_step"] == pytest.approx(0.1)


_NO_GYMNASIUM = """
import sys
sys.modules["gymnasium"] = None  # as if it were not installed
from uuv_mujoco.cli import main
sys.exit(main(["env-eval", "uuv_mujoco/WaypointTracking-v0"]))
"""


def test_without_gymnasium_the_cli_loads_and_env_eval_says_what_to_install() -> None:
    out = subprocess.run(
        [sys.executable, "-c", _NO_GYMNASIUM], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().splitlines() == [
        "uuv-sim: error: environments need gymnasium: pip install 'uuv-mujoco[envs]'"
    ]
