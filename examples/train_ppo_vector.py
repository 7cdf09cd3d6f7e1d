"""Train PPO (stable-baselines3) on the native vector env of uuv_mujoco/WaypointTracking-v0.

    python examples/train_ppo_vector.py --out runs/ppo_vector [--timesteps 300000] [--n-envs 16]
    python examples/train_ppo_vector.py --vec sb3 --n-envs 2 ...   # train_ppo.py's env path

``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` steps all sub-envs'
physics as one batch; SB3 does not take a Gymnasium ``VectorEnv``, so ``NativeVecEnv`` adapts
it to SB3's ``VecEnv``. The evaluation is train_ppo.py's (the deterministic policy on fixed
seeds against the FLC and a random policy on the same seeds). ``n_steps`` defaults to
2048 // n_envs, so every PPO update sees train_ppo.py's 2048 steps. Printed and written to
``learning_curve.json``: training steps/s (the time in ``model.learn``, PPO updates included,
evaluations excluded) and rollout-collection steps/s (env steps and policy inference only).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

sys.path.insert(0, str(Path(__file__).resolve().parent))  # train_ppo.py's evaluation and plot
from train_ppo import ENV_ID, EVAL_SEED, mean_return, plot

from uuv_mujoco.envs.evaluation import evaluate


def split_infos(infos: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """Gymnasium's batched info (``key`` arrays with ``_key`` masks, nested for dict values)
    as one dict per sub-env, holding only the keys its mask marks."""
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, value in infos.items():
        if key.startswith("_"):
            continue
        rows = split_infos(value, n) if isinstance(value, dict) else value
        mask = infos.get(f"_{key}")
        for i in range(n) if mask is None else np.flatnonzero(mask).tolist():
            out[i][key] = rows[i]
    return out


class NativeVecEnv(VecEnv):
    """A Gymnasium ``VectorEnv`` in SAME_STEP autoreset mode as an SB3 ``VecEnv``.

    SB3's convention is SAME_STEP's: an ended sub-env returns its new episode's first
    observation; its info is the last step's, with ``terminal_observation`` (Gymnasium's
    ``final_obs``) and ``TimeLimit.truncated``; the reset's info goes to ``reset_infos``.
    ``get_attr``/``env_method`` reach the sub-envs through ``venv.envs`` (``UUVVectorEnv``).
    """

    def __init__(self, venv: VectorEnv) -> None:
        mode = venv.metadata.get("autoreset_mode")
        if mode is not AutoresetMode.SAME_STEP:
            raise ValueError(f"venv: needs autoreset_mode=AutoresetMode.SAME_STEP, got {mode!r}")
        self.venv = venv  # before VecEnv.__init__, which asks get_attr("render_mode")
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        options = self._options[0]
        if any(o != options for o in self._options):
            raise ValueError("options: the vector env takes one options dict for all sub-envs")
        obs, infos = self.venv.reset(seed=list(self._seeds), options=options or None)
        self.reset_infos = split_infos(infos, self.num_envs)
        self._reset_seeds()  # SB3: seeds and options apply to the next reset only
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, infos = self.venv.step(self._actions)
        n = self.num_envs
        per_env = split_infos(infos, n)
        dones = terminated | truncated
        if dones.any():
            finals = split_infos(infos["final_info"], n)
            for i in np.flatnonzero(dones).tolist():
                reset_info = per_env[i]
                reset_info.pop("final_obs", None)
                reset_info.pop("final_info", None)
                self.reset_infos[i] = reset_info
                per_env[i] = {**finals[i], "terminal_observation": infos["final_obs"][i]}
        for i, info in enumerate(per_env):
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        # DummyVecEnv's dtypes: float32 rewards, bool dones.
        return obs, rewards.astype(np.float32), dones.astype(bool), per_env

    def close(self) -> None:
        self.venv.close()

    def _subenvs(self, indices: Any) -> list[Any]:
        return [self.venv.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._subenvs(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for env in self._subenvs(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *args, indices: Any = None, **kwargs) -> list[Any]:
        return [getattr(env, method_name)(*args, **kwargs) for env in self._subenvs(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> Sequence[bool]:
        return [False for _ in self._subenvs(indices)]  # the sub-envs are unwrapped


class Throughput(BaseCallback):
    """Times ``model.learn``: rollouts (env steps + policy inference) and the evaluations
    ``evaluate_point`` makes every ``eval_every`` timesteps (excluded from both rates)."""

    def __init__(self, evaluate_point: Callable[[Any], None], eval_every: int) -> None:
        super().__init__()
        self.evaluate_point, self.eval_every = evaluate_point, eval_every
        self.points = 0
        self.eval_s = self.rollout_s = 0.0

    def _on_training_start(self) -> None:
        self.started = time.perf_counter()

    def _on_rollout_start(self) -> None:
        self.rollout_started, self.eval_before = time.perf_counter(), self.eval_s

    def _on_rollout_end(self) -> None:
        spent = time.perf_counter() - self.rollout_started
        self.rollout_s += spent - (self.eval_s - self.eval_before)

    def _on_step(self) -> bool:
        if self.num_timesteps // self.eval_every >= self.points:
            t = time.perf_counter()
            self.evaluate_point(self.model)
            self.eval_s += time.perf_counter() - t
            self.points += 1
        return True

    def rates(self, timesteps: int) -> dict[str, float]:
        learn_s = time.perf_counter() - self.started - self.eval_s
        return {"learn_s": learn_s, "rollout_s": self.rollout_s,
                "update_s": learn_s - self.rollout_s, "train_steps_per_s": timesteps / learn_s,
                "rollout_steps_per_s": timesteps / self.rollout_s}  # fmt: skip


def make_venv(kind: str, n_envs: int, seed: int) -> VecEnv:
    if kind == "sb3":  # train_ppo.py's path: DummyVecEnv of Monitor-wrapped single envs
        from stable_baselines3.common.env_util import make_vec_env

        return make_vec_env(ENV_ID, n_envs=n_envs, seed=seed)
    vec = gym.make_vec(ENV_ID, num_envs=n_envs, vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.SAME_STEP)  # fmt: skip
    return VecMonitor(NativeVecEnv(vec))  # SB3 seeds it through PPO(seed=...)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="runs/ppo_vector")
    p.add_argument("--vec", choices=("native", "sb3"), default="native")
    p.add_argument("--timesteps", type=int, default=300_000)
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--n-steps", type=int, default=None, help="per sub-env (2048 // n-envs)")
    p.add_argument("--eval-every", type=int, default=25_000)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    for name in ("timesteps", "n_envs", "eval_every", "eval_episodes"):
        if getattr(args, name) < 1:
            p.error(f"--{name.replace('_', '-')}: needs an integer >= 1")
    n_steps = args.n_steps or max(2048 // args.n_envs, 1)
    if n_steps * args.n_envs < 256:
        p.error(f"--n-steps: n_steps x n_envs must be >= the batch of 256, got {n_steps}")

    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)  # the environments want the other core
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    flc = evaluate(ENV_ID, "flc", args.eval_episodes, EVAL_SEED)
    rnd = evaluate(ENV_ID, "random", args.eval_episodes, EVAL_SEED)
    print(f"baselines on seeds {EVAL_SEED}..: FLC {flc['mean_return']:.1f}, "
          f"random {rnd['mean_return']:.1f}")  # fmt: skip

    curve: list[dict] = []

    def point(model) -> None:
        ret, success = mean_return(model, args.eval_episodes)
        wall = time.perf_counter() - t0
        curve.append({"timesteps": model.num_timesteps, "mean_return": ret,
                      "success_rate": success, "wall_s": wall})  # fmt: skip
        print(f"{model.num_timesteps:>8} timesteps  return {ret:7.1f}  success {success:.2f}"
              f"  ({wall:.0f} s)", flush=True)  # fmt: skip

    venv = make_venv(args.vec, args.n_envs, args.seed)
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=256, learning_rate=3e-4,
                gamma=0.99, gae_lambda=0.95, ent_coef=0.0, seed=args.seed, verbose=0)  # fmt: skip
    timer = Throughput(point, args.eval_every)
    model.learn(total_timesteps=args.timesteps, callback=timer)
    rates = timer.rates(model.num_timesteps)
    point(model)
    model.save(out / "ppo_waypoint_tracking")
    venv.close()
    wall = time.perf_counter() - t0
    label = "native vector env" if args.vec == "native" else "SB3 DummyVecEnv"
    title = f"PPO on {ENV_ID}, {label} of {args.n_envs}"
    figure = plot(out, curve, flc["mean_return"], rnd["mean_return"], title=title)
    last = curve[-1]
    summary = {"env": ENV_ID, "vec": args.vec, "n_envs": args.n_envs, "n_steps": n_steps,
               "timesteps": model.num_timesteps, "wall_s": wall, **rates,
               "final_mean_return": last["mean_return"],
               "final_success_rate": last["success_rate"],
               "flc_mean_return": flc["mean_return"], "random_mean_return": rnd["mean_return"],
               "eval_seeds": [EVAL_SEED, EVAL_SEED + args.eval_episodes - 1],
               "curve": curve}  # fmt: skip
    (out / "learning_curve.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"training: {model.num_timesteps} steps in {rates['learn_s']:.0f} s of learn() "
          f"without evaluations = {rates['train_steps_per_s']:.0f} steps/s; rollouts "
          f"{rates['rollout_steps_per_s']:.0f} steps/s ({rates['rollout_s']:.0f} s), "
          f"PPO updates {rates['update_s']:.0f} s")  # fmt: skip
    print(f"final: return {last['mean_return']:.1f} (FLC {flc['mean_return']:.1f}, random "
          f"{rnd['mean_return']:.1f}), success {last['success_rate']:.2f}; "
          f"{wall:.0f} s all in ({wall / 60:.1f} min) -> {figure}")  # fmt: skip


if __name__ == "__main__":
    main()
