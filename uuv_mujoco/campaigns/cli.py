"""`uuv-sim sweep` and `uuv-sim tune`: campaigns of missions, on Ray or in-process.

Exit codes: 0 every run flew (failed missions are results, counted in summary.md; with
``--strict`` they make it 1); 1 a run raised an error; 2 bad input (one line, nothing run
or written). Ray, pyarrow and optuna are imported only when a command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK, EXIT_FAILED = 0, 1


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {n}")
    return n


def _batch(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def _engine_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=_workers,
        default=None,
        help="at most N runs at once (default: every CPU of the local Ray or the "
        "cluster); 0: in-process, without Ray",
    )
    p.add_argument(
        "--address",
        help="join a running Ray cluster (ray start --head), e.g. auto or 10.0.0.1:6379",
    )
    p.add_argument("--force", action="store_true", help="replace a previous output directory")
    p.add_argument("--quiet", action="store_true", help="no progress, no closing line")


def add_commands(sub: argparse._SubParsersAction) -> None:
    sw = sub.add_parser("sweep", help="run a campaign of missions (Ray): tables, summary, plots")
    sw.add_argument("campaign", help="campaign TOML (see models/campaigns/)")
    sw.add_argument("--out", required=True, help="output directory")
    sw.add_argument("--resume", action="store_true", help="run only what --out still lacks")
    sw.add_argument("--retry-errors", action="store_true", help="with --resume: rerun errors")
    sw.add_argument("--strict", action="store_true", help="exit 1 when a mission failed too")
    sw.add_argument("--no-plots", action="store_true", help="skip plots/*.png")
    sw.add_argument(
        "--batch",
        type=_batch,
        default=None,
        metavar="K",
        help="K runs per Ray task (per chunk with --workers 0), flown together on one "
        "batched simulator; same results for any K (default: ceil(runs / (4 x workers)), "
        "at most 16, or 1 when that is below 8; 1: one run per task)",
    )
    _engine_options(sw)
    sw.set_defaults(fn=cmd_sweep)

    tu = sub.add_parser("tune", help="tune controller parameters over a campaign (Ray Tune)")
    tu.add_argument("campaign", help="campaign TOML: the runs each trial flies")
    tu.add_argument("--space", required=True, help="space TOML: parameters and objective")
    tu.add_argument("--out", required=True, help="output directory")
    tu.add_argument("--trials", type=_workers, help="number of trials (default: the space's)")
    _engine_options(tu)
    tu.set_defaults(fn=cmd_tune)


def cmd_sweep(args: argparse.Namespace) -> int:
    from .spec import load_campaign
    from .sweep import run_sweep

    campaign = load_campaign(args.campaign)
    out = Path(args.out)
    res = run_sweep(
        campaign,
        out,
        workers=_resolve(args.workers, args.address),
        address=args.address,
        resume=args.resume,
        force=args.force,
        quiet=args.quiet,
        retry_errors=args.retry_errors,
        plots=not args.no_plots,
        batch=args.batch,
    )
    if not args.quiet:
        print(
            f"{res.total} runs ({res.ran} run now): {res.ok} ok, {res.failed} failed missions, "
            f"{res.errors} errors -> {out / 'summary.md'}"
        )
    if res.errors or (args.strict and res.failed):
        return EXIT_FAILED
    return EXIT_OK


def _resolve(workers: int | None, address: str | None) -> int:
    """--workers as the engine takes it: 0 in-process, N > 0 Ray with at most N at once."""
    if workers is not None:
        return workers
    import os

    return 0 if address is not None else max(1, os.cpu_count() or 1)


def cmd_tune(args: argparse.Namespace) -> int:
    from .space import load_space
    from .spec import load_campaign
    from .tune import run_tune

    campaign = load_campaign(args.campaign)
    space = load_space(args.space, campaign)
    out = Path(args.out)
    res = run_tune(
        campaign,
        space,
        out,
        trials=args.trials,
        workers=_resolve(args.workers, args.address),
        address=args.address,
        force=args.force,
        quiet=args.quiet,
    )
    if not args.quiet:
        best = res["best"]
        shown = ", ".join(f"{p} = {best[p]:.4g}" for p in space.names)
        print(
            f"best of {res['trials']} trials: objective {best['objective']:.4f} ({shown}) "
            f"-> {out / 'best_params.json'}",
            file=sys.stdout,
        )
    return EXIT_OK
