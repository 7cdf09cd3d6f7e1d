"""The Gymnasium environments: API standards, determinism, vector envs, spaces, options."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import uuv_mujoco.envs as envs  # noqa: E402
from uuv_mujoco.envs.render import gl_unavailable_reason  # noqa: E402

WT = "uuv_mujoco/WaypointTracking-v0"
OM = "uuv_mujoco/ObstacleMission-v0"
QUIET = {"start_position_noise": 0.0, "start_heading_noise_deg": 0.0}


@pytest.mark.parametrize("env_id", [WT, OM])
def test_check_env_passes_with_warnings_as_errors(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Without OpenGL the render check cannot run; test_envs_episodes covers rendering.
        check_env(env.unwrapped, skip_render_check=gl_unavailable_reason() is not None)
    env.close()


def test_register_envs_is_idempotent_and_ids_resolve() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a second register() would warn "Overriding"
        envs.register_envs()
        envs.register_envs()
    for env_id, (entry, steps) in envs.ENV_IDS.items():
        spec = gym.spec(env_id)
        assert spec.entry_point == entry and spec.max_episode_steps == steps
    env = gym.make("uuv_mujoco.envs:" + WT)  # Gymnasium's module-prefix form
    assert env.unwrapped.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
    env.close()


def _rollout(env, seed: int, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    rows, rewards = [obs], []
    for _ in range(n):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        rows.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.stack(rows), np.array(rewards)


def test_same_seed_same_actions_give_identical_observations() -> None:
    # Every randomisation on, so its draws are covered too.
    env = gym.make(WT, coefficient_range=0.2, current_speed=(0.0, 0.3))
    a_obs, a_rew = _rollout(env, 5)
    b_obs, b_rew = _rollout(env, 5)
    c_obs, _ = _rollout(env, 6)
    assert a_obs.dtype == np.float32 and a_obs.tobytes() == b_obs.tobytes()  # bit for bit
    assert a_rew.tobytes() == b_rew.tobytes()
    assert a_obs.shape != c_obs.shape or not np.array_equal(a_obs, c_obs)
    env.close()


def test_obstacle_mission_seeds_fields_and_plans_deterministically() -> None:
    env = gym.make(OM)
    a_obs, _ = _rollout(env, 3, n=10)
    plan_a = env.unwrapped.plan.waypoints.copy()
    b_obs, _ = _rollout(env, 3, n=10)
    assert np.array_equal(plan_a, env.unwrapped.plan.waypoints)
    assert a_obs.tobytes() == b_obs.tobytes()
    env.reset(seed=4)
    assert not np.array_equal(plan_a, env.unwrapped.plan.waypoints)
    env.close()


@pytest.mark.parametrize("kind", ["sync", "async"])
def test_vector_envs_step_and_autoreset(kind: str) -> None:
    fns = [lambda: gym.make(WT, max_episode_steps=3)] * 2
    cls = gym.vector.SyncVectorEnv if kind == "sync" else gym.vector.AsyncVectorEnv
    vec = cls(fns)
    obs, infos = vec.reset(seed=[1, 2])
    assert obs.shape == (2, envs.observation.SIZE) and obs.dtype == np.float32
    vec.action_space.seed(0)
    truncated_seen = False
    for _ in range(5):  # past the 3-step limit: truncation, then the next-step autoreset
        obs, reward, _, truncated, infos = vec.step(vec.action_space.sample())
        truncated_seen |= bool(truncated.any())
        assert obs.shape == (2, envs.observation.SIZE) and reward.shape == (2,)
        assert np.all(np.abs(obs) <= 1.0)
    assert truncated_seen and "cross_track" in infos
    vec.close()


def test_observation_entries_and_bounds() -> None:
    env = gym.make(WT)
    route = [[0.0, 0.0, 5.0], [20.0, 0.0, 5.0], [20.0, 20.0, 8.0]]
    obs, info = env.reset(seed=0, options={"waypoints": route, **QUIET})
    i = envs.observation.INDEX
    assert env.observation_space.contains(obs)
    # On the path, heading along it, at the start: every error is zero.
    for name in ("heading_error", "pitch_error", "cross_track_horizontal", "heading_to_path"):
        assert abs(obs[i[name]]) < 1e-6, name
    assert obs[i["distance_to_waypoint"]] == pytest.approx(20.0 / 50.0, rel=1e-6)
    assert obs[i["u"]] == pytest.approx(0.5 / 2.5, rel=1e-6)
    lo, hi = 0.0, 8.0 + 10.0  # the workspace depth: surface to margin_depth below the deepest
    assert obs[i["depth"]] == pytest.approx(2 * (5.0 - lo) / (hi - lo) - 1, rel=1e-6)
    assert info["waypoint_index"] == 0 and info["waypoints_total"] == 2
    # Under random actions every observation stays in the box, whatever the state does.
    env.action_space.seed(1)
    for _ in range(300):
        obs, *_, terminated, truncated, _ = env.step(env.action_space.sample())
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)
        if terminated or truncated:
            break
    env.close()


def test_reset_options_fix_or_draw_the_randomisation() -> None:
    env = gym.make(WT, coefficient_range=0.3, current_speed=(0.1, 0.3))
    _, info = env.reset(seed=2)
    f = info["coefficient_scale"]
    assert np.all((f >= 0.7) & (f <= 1.3))
    assert 0.1 <= np.linalg.norm(info["current_ned"]) <= 0.3 and info["current_ned"][2] == 0
    assert env.unwrapped.world.sim.params.damping_linear[0] == pytest.approx(70.0 * f[0])
    fixed = {"current_ned": [0.2, 0.0, 0.0], "coefficient_scale": {"damping": 1.2,
             "added_mass": 0.8}}  # fmt: skip
    _, info = env.reset(seed=2, options=fixed)
    params = env.unwrapped.world.sim.params
    assert np.array_equal(info["current_ned"], [0.2, 0.0, 0.0])
    assert params.damping_quadratic[0] == pytest.approx(120.0)
    assert params.mass_total[0] == pytest.approx(params.mass + 0.8 * 30.0)
    with pytest.raises(ValueError, match="unknown key"):
        env.reset(options={"curent_ned": [0, 0, 0]})
    env.close()


def test_surge_joins_the_action_when_asked() -> None:
    env = gym.make(WT, control_surge=True)
    assert env.action_space.shape == (3,)
    assert env.unwrapped.action_limits == ((-800.0, -200.0, -200.0), (800.0, 200.0, 200.0))
    obs, _ = env.reset(seed=0)
    policy = envs.FLCPolicy(env)
    assert policy(obs).shape == (3,)
    env.close()


def test_inlined_cross_track_matches_the_mission_metric() -> None:
    from uuv_mujoco.mission.metrics import distance_to_polyline

    env = gym.make(WT)
    env.reset(seed=3)
    world = env.unwrapped.world
    pts = np.random.default_rng(0).uniform(-40, 40, size=(50, 3))
    ours = [world.cross_track(tuple(p)) for p in pts]
    assert np.allclose(ours, distance_to_polyline(pts, world.points), rtol=1e-12, atol=1e-12)
    env.close()
