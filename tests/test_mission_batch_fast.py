"""run_missions' fast path (mission/batch_fast.py: the compiled autopilot, the log as arrays)
against run_mission alone: every log array, the events and the metrics (wall time aside)."""

from __future__ import annotations

import warnings
from typing import Any

import pytest
from test_mission_batch import _assert_same, _bundled

from control.autopilot_compiled import KERNEL
from uuv_mujoco.campaigns.bench_batch import _campaign
from uuv_mujoco.mission import batch_fast, batch_flights, run_mission, run_missions
from uuv_mujoco.mission.flight import Flight
from uuv_mujoco.scenario import scenario_from_dict

pytestmark = pytest.mark.skipif(KERNEL != "c", reason="control._autopilot is not built")


def _spy(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """How many flights each fly_fast call took."""
    calls: list[int] = []
    real = batch_fast.fly_fast

    def spy(flights: Any, *args: Any, **kw: Any) -> None:
        calls.append(len(flights))
        real(flights, *args, **kw)

    monkeypatch.setattr(batch_flights, "fly_fast", spy)
    return calls


def test_the_bundled_campaign_flies_fast_and_equal_to_alone(monkeypatch) -> None:
    """FLC and PD, LOS and ILOS, the three currents, different seeds; full flights (every
    waypoint switch, the goal), one of them without a plan; flights end at different steps."""
    c = _campaign(None)
    picks = [0, 4, 7, 16, 23, 31, 38, 47, 59]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scs = [
            scenario_from_dict(s.data, s.base_dir, s.scenario) for s in (c.runs[i] for i in picks)
        ]
    calls = _spy(monkeypatch)
    batched = run_missions(scs, nthread=2)
    assert calls and calls[0] >= len(picks) - 2  # those with a plan, in one batch
    flown = 0
    for sc, b in zip(scs, batched, strict=True):
        a = run_mission(sc)
        if a.log is None:  # no plan: nothing flown, the same result
            assert b.log is None and b.metrics["failure"] == a.metrics["failure"]
            continue
        _assert_same(a, b)
        assert a.metrics["ending"] == "done"
        flown += 1
    assert flown >= len(picks) - 2


def test_endings_seeds_and_a_mixed_batch(monkeypatch) -> None:
    """Time limits at different steps (the batch shrinks while others fly on), seeds given,
    a divergence, and missions the fast path cannot take (a Gauss-Markov current, sensors)
    flown beside it on today's path."""
    scs = [
        _bundled("paper_mission.toml", 6.0),
        _bundled("paper_mission.toml", 11.0, controller={"type": "pd"}),
        _bundled("paper_mission.toml", 9.0, guidance={"law": "ilos", "mode": "lookahead"}),
        _bundled("paper_mission.toml", 3.0, vehicle={"initial": {"u": 2e4}}),  # diverges
        _bundled("paper_mission_current.toml", 5.0),  # not constant: today's path
        _bundled("paper_mission_ekf.toml", 5.0),  # sensors: today's path
    ]
    seeds = [3, 11, None, None, 5, None]
    flights = []
    for sc in scs[:4]:
        from uuv_mujoco.mission.routing import plan_route

        flights.append(batch_fast.takes(Flight(sc, plan_route(sc, sc.seed))))
    assert all(flights)
    calls = _spy(monkeypatch)
    batched = run_missions(scs, seeds)
    assert calls == [4]
    for sc, seed, b in zip(scs, seeds, batched, strict=True):
        a = run_mission(sc, seed)
        _assert_same(a, b)
    endings = [r.metrics["ending"] for r in batched[:4]]
    assert endings[:3] == ["time_limit"] * 3 and endings[3] == "diverged"


def test_contacts_and_leaving_the_workspace_fly_fast(tmp_path, monkeypatch) -> None:
    """Plans given: straight through the rock (contacts), out of the workspace (its
    ending, with the waypoint switches before), and the planned route round."""
    import dataclasses
    import tomllib

    import numpy as np
    from test_campaign import TINY

    from uuv_mujoco.mission import plan_route

    (tmp_path / "tiny.toml").write_text(TINY)
    sc = scenario_from_dict(tomllib.loads(TINY), tmp_path, "tiny.toml")
    around = plan_route(sc, sc.seed)
    start, goal = np.asarray(sc.route.start, float), np.asarray(sc.route.goal, float)
    through = dataclasses.replace(around, waypoints=np.array([start, goal]))
    side, far = start + np.array([10.0, -10.0, 0.0]), start + np.array([70.0, -10.0, 0.0])
    out = dataclasses.replace(around, waypoints=np.array([start, side, far]))
    plans = [through, out, around]
    calls = _spy(monkeypatch)
    batched = run_missions([sc] * 3, plans=plans)
    assert calls == [3]
    alone = [run_mission(sc, plan=p) for p in plans]
    assert [e.kind for e in alone[0].events].count("contact") >= 1
    assert alone[1].events[-1].kind == "left_workspace"
    for a, b in zip(alone, batched, strict=True):
        _assert_same(a, b)
