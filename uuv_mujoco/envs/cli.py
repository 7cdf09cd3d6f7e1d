"""``uuv-sim env-eval``: a baseline policy on a registered environment (Gymnasium loaded lazily)."""

from __future__ import annotations

import argparse
import json

from ..errors import UserInputError

POLICY_NAMES = ("flc", "pd", "random")


def add_commands(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("env-eval", help="run flc, pd or random on a Gymnasium environment")
    e.add_argument("env", help="environment id, e.g. uuv_mujoco/WaypointTracking-v0")
    e.add_argument("--policy", choices=POLICY_NAMES, default="flc")
    e.add_argument("--episodes", type=int, default=5)
    e.add_argument("--seed", type=int, default=0, help="episode i is reset with seed S + i")
    e.add_argument("--json", help="also write the figures (and every episode) to this file")
    e.set_defaults(fn=cmd_env_eval)


def cmd_env_eval(args: argparse.Namespace) -> int:
    from .evaluation import evaluate

    if args.episodes < 1:
        raise UserInputError(f"--episodes: needs an integer >= 1, got {args.episodes}")
    if args.seed < 0:
        raise UserInputError(f"--seed: needs an integer >= 0, got {args.seed}")
    r = evaluate(args.env, args.policy, args.episodes, args.seed)
    endings = ", ".join(f"{k} {v}" for k, v in sorted(r["endings"].items()))
    print(
        f"{r['env']}  policy {r['policy']}  {r['episodes']} episodes (seeds {r['seed']}.."
        f"{r['seed'] + r['episodes'] - 1})"
    )
    print(f"mean return        {r['mean_return']:.2f} (std {r['std_return']:.2f})")
    print(f"success rate       {r['success_rate']:.2f}")
    print(f"cross-track RMS    {r['cross_track_rms_mean']:.3f} m (mean over episodes)")
    print(f"endings            {endings}")
    print(f"wall time          {r['wall_s']:.1f} s for {r['env_steps']} env steps")
    if args.json:
        from pathlib import Path

        from ..outputs import write_atomic

        write_atomic(Path(args.json), json.dumps(r, indent=2) + "\n")
    return 0
