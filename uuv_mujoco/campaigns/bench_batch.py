"""``batch_campaign_speedup``: the bundled campaign swept with ``--batch K`` against ``--batch 1``.

Both sides are ``run_sweep`` (the journal, the tables, the summary: what ``uuv-sim sweep``
does, plots aside) of the runs (all, or the first ``runs``) of
``models/campaigns/controllers_in_currents.toml`` on one local Ray with 2 CPUs and 2
workers, started once and warmed up first. Rounds
alternate the two sides and the median ratio is reported, so other load on the machine hits
both alike. The same runs are then timed in-process, part by part (load, plan, build, fly,
score), flown alone and flown as one batch, to say where the time goes.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

from .spec import Campaign

DEFAULT_RUNS = None  # the campaign's 60 runs: 8 chunks of 8 for the 2 workers, ~1 min a round


def _campaign(runs: int | None) -> Campaign:
    from ..paths import models_dir
    from .spec import load_campaign

    c = load_campaign(models_dir() / "campaigns" / "controllers_in_currents.toml")
    return c if runs is None else dataclasses.replace(c, runs=c.runs[:runs])


def _parts(campaign: Campaign, batch: int) -> dict[str, float]:
    """Seconds per run of each part, in this process: alone (run_mission's steps), and the
    flights batched by ``batch`` on 1 thread and on 2, each through ``Flight.step``
    (``fly_batch``, the path before the fast one) and through ``fly_fast`` (what
    ``run_missions`` flies them with now), interleaved chunk by chunk."""
    from planning import PlanStatus

    from ..mission.batch_fast import fly_fast
    from ..mission.batch_flights import fly_batch
    from ..mission.flight import Flight, flight_result
    from ..mission.routing import plan_route
    from ..scenario import scenario_from_dict

    t: dict[str, float] = dict.fromkeys(("load", "plan", "build", "fly", "score"), 0.0)
    fly_batched = [0.0, 0.0]
    fly_fast_s = [0.0, 0.0]
    specs = list(campaign.runs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(0, len(specs), batch):
            flights = []
            for spec in specs[k : k + batch]:
                t0 = time.perf_counter()
                sc = scenario_from_dict(spec.data, spec.base_dir, spec.scenario)
                t1 = time.perf_counter()
                plan = plan_route(sc, sc.seed)
                t2 = time.perf_counter()
                if plan.status is PlanStatus.EXACT_SOLUTION:  # as run_mission: no plan, no flight
                    flights.append(tuple(Flight(sc, plan) for _ in range(5)))
                t3 = time.perf_counter()
                t["load"] += t1 - t0
                t["plan"] += t2 - t1
                t["build"] += (t3 - t2) / 5
            t0 = time.perf_counter()
            for alone, *_ in flights:
                alone.fly()
            t1 = time.perf_counter()
            t["fly"] += t1 - t0
            for threads in (1, 2):
                t0 = time.perf_counter()
                fly_batch([f[threads] for f in flights], nthread=threads)
                fly_batched[threads - 1] += time.perf_counter() - t0
                t0 = time.perf_counter()
                fly_fast([f[2 + threads] for f in flights], nthread=threads)
                fly_fast_s[threads - 1] += time.perf_counter() - t0
            t0 = time.perf_counter()
            for alone, *_ in flights:
                flight_result(alone, alone.scenario.seed)
            t["score"] += time.perf_counter() - t0
    n = len(specs)
    out = {f"batch_part_{k}_s": v / n for k, v in t.items()}
    out["batch_part_fly_batched_1thread_s"] = fly_batched[0] / n
    out["batch_part_fly_batched_2threads_s"] = fly_batched[1] / n
    out["batch_part_fly_fast_1thread_s"] = fly_fast_s[0] / n
    out["batch_part_fly_fast_2threads_s"] = fly_fast_s[1] / n
    return out


def batch_campaign_speedup(
    runs: int | None = DEFAULT_RUNS, batch: int | None = None, rounds: int = 1, parts: bool = True
) -> dict[str, float]:
    """``--batch`` (``batch``; None: the sweep's default for these runs on 2 workers, or 8
    where that is 1) against ``--batch 1``, 2 workers: the median wall-time ratio of
    ``rounds`` alternating rounds (``runs`` None: all 60)."""
    from .batched import MIN_DEFAULT_BATCH, default_batch
    from .bench import _noop
    from .execute import RunOptions, execute, ray_session
    from .sweep import run_sweep

    campaign = _campaign(runs)
    n = len(campaign.runs)
    k = batch if batch is not None else max(default_batch(n, 2), MIN_DEFAULT_BATCH)
    ones, ks, inside_1, inside_k = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp, ray_session(2):
        execute(list(campaign.runs), RunOptions(), lambda r: None, workers=2, fn=_noop)  # warm

        def sweep(b: int, name: str) -> tuple[float, float]:
            out = Path(tmp) / name
            t0 = time.perf_counter()
            run_sweep(campaign, out, workers=2, quiet=True, plots=False, batch=b, force=True)
            wall = time.perf_counter() - t0
            from .records import LOG_NAME, read_records

            recs = read_records(out / LOG_NAME).values()
            return wall, sum(r["run_wall_time_s"] or 0.0 for r in recs)

        for r in range(rounds):
            w, i = sweep(1, f"b1-{r}")
            ones.append(w)
            inside_1.append(i)
            w, i = sweep(k, f"bk-{r}")
            ks.append(w)
            inside_k.append(i)
    ratio = statistics.median(a / b for a, b in zip(ones, ks, strict=True))
    out: dict[str, Any] = {
        "batch_campaign_speedup": ratio,
        "batch_campaign_runs": float(n),
        "batch_campaign_k": float(k),
        "batch_campaign_batch1_s": statistics.median(ones),
        "batch_campaign_batchk_s": statistics.median(ks),
        # Work inside the runs (2 workers: about twice the wall time when nothing else waits).
        "batch_campaign_batch1_inside_s": statistics.median(inside_1),
        "batch_campaign_batchk_inside_s": statistics.median(inside_k),
    }
    if parts:  # where the time goes (flies every run three more times)
        print(json.dumps(out), file=sys.stderr, flush=True)  # the sweeps, before the parts
        out |= _parts(campaign, k)
    return out


if __name__ == "__main__":
    # python -m uuv_mujoco.campaigns.bench_batch [RUNS (0: all)] [K]
    args: list[Any] = [int(a) or None for a in sys.argv[1:3]]
    print(json.dumps(batch_campaign_speedup(*args), indent=1))
