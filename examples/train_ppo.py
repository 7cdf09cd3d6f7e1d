"""Train PPO (stable-baselines3) on uuv_mujoco/WaypointTracking-v0 and plot its learning curve.

    pip install -e ".[rl]"            # gymnasium, stable-baselines3, torch
    python examples/train_ppo.py --out runs/ppo [--timesteps 300000] [--n-envs 2]

The curve is the mean return of the deterministic policy on fixed evaluation seeds, every
``--eval-every`` timesteps, against the FLC's and a random policy's returns on the same seeds
(horizontal lines, from ``uuv_mujoco.envs.evaluate``). Written to --out: ``learning_curve.png``,
``learning_curve.json`` and the model ``ppo_waypoint_tracking.zip``.

Expected time: about 5 minutes for the default 300k timesteps on a 2-core machine shared
with other work (measured 313 s at a load average of 4-5: ~960 timesteps/s all in, PPO
updates and the evaluations included); the script prints its own wall time.
``--timesteps 30000`` is a one-minute smoke run. Measured there: the deterministic policy
returns ~59 after 100k-300k timesteps against the FLC's 64 and random's -53, reaching the
goal in 5 of 5 evaluation episodes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import uuv_mujoco.envs  # noqa: F401  # registers the environment ids
from uuv_mujoco.envs.evaluation import evaluate, run_episode

ENV_ID = "uuv_mujoco/WaypointTracking-v0"
EVAL_SEED = 10_000  # evaluation episodes use seeds EVAL_SEED.., never seen in training


class _SB3Policy:
    """A trained model as the callable policy ``run_episode`` expects."""

    def __init__(self, model) -> None:
        self.model = model

    def reset(self) -> None:
        pass

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.model.predict(obs, deterministic=True)[0]


def mean_return(model, episodes: int) -> tuple[float, float]:
    """(mean return, success rate) of the deterministic policy on the evaluation seeds."""
    env = gym.make(ENV_ID)
    runs = [run_episode(env, _SB3Policy(model), EVAL_SEED + i) for i in range(episodes)]
    env.close()
    return (
        float(np.mean([r["return"] for r in runs])),
        float(np.mean([r["success"] for r in runs])),
    )


def plot(out: Path, curve: list[dict], flc: float, rnd: float, title: str = "") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    steps = [c["timesteps"] for c in curve]
    ax.plot(steps, [c["mean_return"] for c in curve], "o-", label="PPO (deterministic)")
    ax.axhline(flc, color="tab:green", ls="--", label=f"FLC baseline ({flc:.1f})")
    ax.axhline(rnd, color="tab:red", ls=":", label=f"random policy ({rnd:.1f})")
    ax.set_xlabel("training timesteps (env steps, 0.1 s each)")
    ax.set_ylabel("mean episode return")
    ax.set_title(title or f"PPO on {ENV_ID}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    path = out / "learning_curve.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="runs/ppo")
    p.add_argument("--timesteps", type=int, default=300_000)
    p.add_argument("--n-envs", type=int, default=2)
    p.add_argument("--eval-every", type=int, default=25_000)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)  # the environments want the other core
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    flc = evaluate(ENV_ID, "flc", args.eval_episodes, EVAL_SEED)
    rnd = evaluate(ENV_ID, "random", args.eval_episodes, EVAL_SEED)
    print(f"baselines on seeds {EVAL_SEED}..: FLC {flc['mean_return']:.1f} "
          f"(success {flc['success_rate']:.2f}), random {rnd['mean_return']:.1f} "
          f"(success {rnd['success_rate']:.2f})")  # fmt: skip

    curve: list[dict] = []

    def point(model) -> dict:
        ret, success = mean_return(model, args.eval_episodes)
        wall = time.perf_counter() - t0
        curve.append(
            {"timesteps": model.num_timesteps, "mean_return": ret, "success_rate": success,
             "wall_s": wall}
        )  # fmt: skip
        print(f"{model.num_timesteps:>8} timesteps  return {ret:7.1f}  success {success:.2f}"
              f"  ({wall:.0f} s)", flush=True)  # fmt: skip
        return curve[-1]

    class Curve(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps // args.eval_every > len(curve) - 1:
                point(self.model)
            return True

    venv = make_vec_env(ENV_ID, n_envs=args.n_envs, seed=args.seed)
    model = PPO("MlpPolicy", venv, n_steps=1024, batch_size=256, learning_rate=3e-4,
                gamma=0.99, gae_lambda=0.95, ent_coef=0.0, seed=args.seed, verbose=0)  # fmt: skip
    model.learn(total_timesteps=args.timesteps, callback=Curve())
    last = point(model)
    ret, success = last["mean_return"], last["success_rate"]
    model.save(out / "ppo_waypoint_tracking")
    venv.close()
    wall = time.perf_counter() - t0
    figure = plot(out, curve, flc["mean_return"], rnd["mean_return"])
    summary = {
        "env": ENV_ID,
        "timesteps": model.num_timesteps,
        "wall_s": wall,
        "final_mean_return": ret,
        "final_success_rate": success,
        "flc_mean_return": flc["mean_return"],
        "random_mean_return": rnd["mean_return"],
        "eval_seeds": [EVAL_SEED, EVAL_SEED + args.eval_episodes - 1],
        "curve": curve,
    }
    (out / "learning_curve.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"final: return {ret:.1f} (FLC {flc['mean_return']:.1f}, random "
          f"{rnd['mean_return']:.1f}), success {success:.2f}; {model.num_timesteps} timesteps "
          f"in {wall:.0f} s ({wall / 60:.1f} min) -> {figure}")  # fmt: skip


if __name__ == "__main__":
    main()
