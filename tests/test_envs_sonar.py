"""ObstacleMission-v0 with observe="sonar": the env checker, the ranges against an
independent ray-sphere / ray-box computation (zero noise), the hold between pings, the
seed's determinism, the default observation untouched, and bad arguments."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import uuv_mujoco.envs  # noqa: E402, F401  (registers the ids)
from uuv_mujoco.envs import observation as ob  # noqa: E402

ENV_ID = "uuv_mujoco/ObstacleMission-v0"
N_STATE = ob.SIZE
SPHERE_C, SPHERE_R = np.array([22.0, 3.0, 10.0]), 3.0
BOX_C, BOX_HALF, BOX_YAW = np.array([18.0, -7.0, 10.0]), np.array([1.5, 3.0, 2.0]), 30.0
# The fan is kept +-5 deg about the horizontal at 10 m depth, so within its 30 m it meets
# neither the surface nor the seabed (20 m): only the sphere and the box return.
FAN = {"fov_h_deg": 100.0, "fov_v_deg": 10.0, "beams_h": 21, "beams_v": 3,
       "range": [1.0, 30.0], "range_sd": 0.0, "dropout": 0.0}  # fmt: skip
FIELD = {
    "name": "sonar_field",
    "seed": 2,
    "workspace": {"x": [0.0, 80.0], "y": [-30.0, 30.0], "depth": [0.0, 20.0]},
    "route": {"start": [5.0, 0.0, 10.0], "goal": [75.0, 0.0, 10.0]},
    "obstacles": [
        {"type": "sphere", "position": SPHERE_C.tolist(), "radius": SPHERE_R},
        {
            "type": "box",
            "position": BOX_C.tolist(),
            "size": (2 * BOX_HALF).tolist(),
            "orientation_deg": [0.0, 0.0, BOX_YAW],
        },
    ],
    "planner": {"algorithm": "rrt_star", "max_iterations": 800, "min_segment": 8.0},
}
STILL = {"scenario": FIELD, "start_position_noise": 0.0, "start_heading_noise_deg": 0.0}


def _env(**kw):
    return gym.make(ENV_ID, **kw)


def _ray_sphere(o: np.ndarray, d: np.ndarray) -> float:
    oc = o - SPHERE_C
    b = float(oc @ d)
    disc = b * b - (float(oc @ oc) - SPHERE_R**2)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def _ray_box(o: np.ndarray, d: np.ndarray) -> float:
    """Slabs in the box's frame (NED, yawed by BOX_YAW about down)."""
    R = Rotation.from_euler("z", BOX_YAW, degrees=True).as_matrix()  # box -> NED
    ol, dl = R.T @ (o - BOX_C), R.T @ d
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-BOX_HALF - ol) / dl, (BOX_HALF - ol) / dl
    t_near = np.nanmax(np.minimum(t1, t2))
    t_far = np.nanmin(np.maximum(t1, t2))
    return float(t_near) if t_near <= t_far and t_near >= 0 else math.inf


def _expected(env, fan: dict) -> tuple[np.ndarray, np.ndarray]:
    """(normalised ranges, which obstacle each beam hit: 0 none, 1 sphere, 2 box)."""
    s = env.unwrapped._state
    R = Rotation.from_euler("ZYX", [s.psi, s.theta, s.phi]).as_matrix()  # body -> NED
    model = env.unwrapped.world.sim.model
    site_flu = model.site_pos[model.site("sonar").id]
    site = np.array([s.x, s.y, s.z]) + R @ (site_flu * [1.0, -1.0, -1.0])  # FLU -> FRD
    az = np.radians(np.linspace(-fan["fov_h_deg"] / 2, fan["fov_h_deg"] / 2, fan["beams_h"]))
    el = np.radians(np.linspace(-fan["fov_v_deg"] / 2, fan["fov_v_deg"] / 2, fan["beams_v"]))
    lo, hi = fan["range"]
    out, which = [], []
    for a in az:  # azimuth-major
        for e in el:
            d = R @ np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), -math.sin(e)])
            hits = (_ray_sphere(site, d), _ray_box(site, d))
            t = min(hits)
            ok = lo <= t <= hi
            out.append(t / hi if ok else 1.0)
            which.append(1 + int(np.argmin(hits)) if ok else 0)
    return np.array(out), np.array(which)


def test_check_env_passes_and_the_space_is_the_state_then_the_ranges() -> None:
    env = _env(observe="sonar")
    space = env.observation_space
    n = 16 * 4  # the RL default fan
    assert space.shape == (N_STATE + n,) and space.dtype == np.float32
    np.testing.assert_array_equal(space.low, [-1.0] * N_STATE + [0.0] * n)
    np.testing.assert_array_equal(space.high, np.ones(N_STATE + n))
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=1)
    assert space.contains(obs)
    plain = _env()
    assert plain.observation_space.shape == (N_STATE,)
    assert float(plain.observation_space.low.min()) == -1.0
    env.close()
    plain.close()


def test_the_ranges_are_the_distances_to_the_sphere_and_the_box_and_held_between_pings() -> None:
    env = _env(observe="sonar", sonar=FAN)
    obs, _ = env.reset(seed=4, options=STILL)
    want, which = _expected(env, FAN)
    assert (which == 1).sum() >= 5 and (which == 2).sum() >= 5 and (which == 0).sum() >= 5
    np.testing.assert_allclose(obs[N_STATE:], want, atol=1e-6)
    # 5 Hz with 0.1 s env steps: pings at env steps 2, 4, ...; step 1 holds the reset's.
    a = np.zeros(2, np.float32)
    first = obs[N_STATE:]
    obs1 = env.step(a)[0]
    np.testing.assert_array_equal(obs1[N_STATE:], first)
    moved = _expected(env, FAN)[0]
    assert np.abs(moved - first).max() > 1e-4  # the vehicle has moved: a ping would differ
    for k in range(2, 7):
        obs = env.step(a)[0]
        if k % 2 == 0:
            held = obs[N_STATE:]
            np.testing.assert_allclose(held, _expected(env, FAN)[0], atol=1e-6)
        else:
            np.testing.assert_array_equal(obs[N_STATE:], held)
    env.close()


def _rollout(seed: int, steps: int = 25) -> np.ndarray:
    env = _env(observe="sonar")
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    rows = [obs]
    for _ in range(steps):
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        rows.append(obs)
        if term or trunc:
            break
    env.close()
    return np.array(rows)


def test_the_same_seed_and_actions_give_the_same_observations() -> None:
    a, b = _rollout(7), _rollout(7)
    np.testing.assert_array_equal(a, b)
    assert (a[:, N_STATE:] < 1.0).any()  # something was within range
    c = _rollout(8)
    assert not np.array_equal(a[: len(c), N_STATE:], c[: len(a), N_STATE:])


def test_the_state_entries_are_the_default_observation() -> None:
    env, plain = _env(observe="sonar"), _env()
    obs, _ = env.reset(seed=5)
    ref, _ = plain.reset(seed=5)
    np.testing.assert_array_equal(obs[:N_STATE], ref)
    rng = np.random.default_rng(0)
    for _ in range(10):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        np.testing.assert_array_equal(env.step(a)[0][:N_STATE], plain.step(a)[0])
    env.close()
    plain.close()


def test_estimate_and_sonar_together() -> None:
    env = _env(observe="estimate+sonar", sonar={"beams_h": 8, "beams_v": 2})
    obs, info = env.reset(seed=3)
    assert obs.shape == (N_STATE + 16,) and env.observation_space.contains(obs)
    obs, *_, info = env.step(np.zeros(2, np.float32))
    assert "navigation_error" in info and env.observation_space.contains(obs)
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "names"),
    [
        ({"observe": "sonr"}, "observe"),
        ({"observe": "sonar", "sonar": {"beams_h": 0}}, "beams_h"),
        ({"observe": "sonar", "sonar": {"beam": 4}}, "'beam'"),
        ({"observe": "sonar", "sonar": {"range": [30.0, 5.0]}}, "range"),
        ({"observe": "sonar", "sonar": [16, 4]}, "sonar"),
        ({"observe": "truth", "sonar": {"beams_h": 4}}, "sonar"),
    ],
)
def test_bad_arguments_are_one_line_errors_naming_them(kwargs: dict, names: str) -> None:
    with pytest.raises(ValueError, match=names) as exc:
        _env(**kwargs)
    assert "\n" not in str(exc.value)


def test_waypoint_tracking_has_no_sonar_and_a_scenario_fan_must_fit_the_space() -> None:
    with pytest.raises(ValueError, match="observe"):
        gym.make("uuv_mujoco/WaypointTracking-v0", observe="sonar")
    doc = {**FIELD, "perception": {"sonar": {"beams_h": 8, "beams_v": 2}}}
    env = _env(observe="sonar")  # 16 x 4: the scenario's 8 x 2 does not fit
    with pytest.raises(ValueError, match="sonar: the scenario's"):
        env.reset(seed=0, options={"scenario": doc})
    fits = _env(observe="sonar", sonar={"beams_h": 8, "beams_v": 2, "range": [1.0, 20.0]})
    obs, _ = fits.reset(seed=0, options={"scenario": doc})  # the keyword wins
    assert obs.shape == (N_STATE + 16,)
    env.close()
    fits.close()
