"""run_missions (K missions flown in lockstep on one BatchSimulator) against run_mission one
at a time, and `uuv-sim sweep --batch K` against the unbatched sweep."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_array_equal
from test_campaign import table, write_campaign

from uuv_mujoco.campaigns.batched import default_batch
from uuv_mujoco.campaigns.spec import load_campaign
from uuv_mujoco.campaigns.sweep import run_sweep
from uuv_mujoco.cli import main
from uuv_mujoco.mission import MissionResult, plan_route, run_mission, run_missions
from uuv_mujoco.paths import scenarios_dir
from uuv_mujoco.scenario import Scenario, scenario_from_dict

WALL = "wall_time_s"
# Wall-clock readings, which differ from one run to the next even alone: the mission's, and
# perception's replans (events and metrics).
TIMING = {WALL, "wall_s", "planner_s", "simplify_s", "replan_wall_s_max", "replan_wall_s_median"}


def _untimed(obj: Any) -> Any:
    """``obj`` with every TIMING key dropped, in dicts at any depth (events' details too)."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items() if k not in TIMING}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj


def _bundled(name: str, time_limit: float, **tables: dict[str, Any]) -> Scenario:
    """A bundled scenario cut to ``time_limit`` s (and any table entries overridden)."""
    path = scenarios_dir() / name
    data = tomllib.loads(path.read_text())
    data.setdefault("timing", {})["time_limit"] = time_limit
    for key, entries in tables.items():
        data.setdefault(key, {}).update(entries)
    return scenario_from_dict(data, path.parent, name)


def _assert_same(alone: MissionResult, batched: MissionResult) -> None:
    assert batched.seed == alone.seed and batched.scenario.label == alone.scenario.label
    assert_array_equal(batched.plan.waypoints, alone.plan.waypoints)
    assert alone.log is not None and batched.log is not None
    assert_array_equal(batched.log.data, alone.log.data)
    events = [(e.time, e.kind, _untimed(e.detail)) for e in alone.events]
    assert [(e.time, e.kind, _untimed(e.detail)) for e in batched.events] == events
    # repr: NaN metrics compare equal too, and so does the key order.
    assert repr(_untimed(batched.metrics)) == repr(_untimed(alone.metrics))
    assert batched.geom_names == alone.geom_names
    for part in ("sensors", "navigation", "perception_map"):
        a, b = getattr(alone, part), getattr(batched, part)
        assert (a is None) == (b is None), part
        for k in a or {}:
            assert_array_equal(b[k], a[k])


def test_five_missions_batched_equal_each_alone() -> None:
    scs = [
        _bundled("paper_mission.toml", 25.0),
        _bundled("paper_mission_current.toml", 25.0),  # a Gauss-Markov current
        _bundled("paper_mission_ekf.toml", 25.0),  # sensors and [navigation] source = "ekf"
        _bundled("dense_field.toml", 25.0, controller={"type": "pd"}),
        # Perception: sonar pings and replans, whose iteration cap must bind (not the clock).
        _bundled("uncharted_wreck.toml", 60.0, perception={"replan_budget_s": 60.0}),
    ]
    seeds = [None, 3, 11, 5, None]
    alone = [run_mission(sc, seed) for sc, seed in zip(scs, seeds, strict=True)]
    batched = run_missions(scs, seeds, nthread=2)
    assert len(batched) == 5
    for a, b in zip(alone, batched, strict=True):
        _assert_same(a, b)
        assert b.metrics[WALL] > 0
    assert alone[2].navigation is not None  # the EKF's log was compared above
    assert [len(r.log.data) for r in alone] == [2502] * 4 + [6002]  # to the time limit
    assert [e.kind for e in alone[4].events].count("replan") >= 1


def test_flights_that_end_early_and_different_periods_and_the_python_backend(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Flights ending at different steps (the short ones drop out, one diverges at once); a
    control period of its own (its own batch); the python backend (flown alone): each as alone."""
    tiny = _bundled("paper_mission.toml", 15.0)
    slow = _bundled("paper_mission.toml", 9.0, timing={"control_dt": 0.02, "physics_dt": 0.01})
    oracle = _bundled("paper_mission.toml", 4.0, mission={"clearance_policy": "warn"})
    real = Scenario.vehicle_config

    def python_backend_for_oracle(self: Scenario):  # the only scenario on the python backend
        config = real(self)
        if self.timing.time_limit == 4.0:
            return dataclasses.replace(config, backend="python")
        return config

    monkeypatch.setattr(Scenario, "vehicle_config", python_backend_for_oracle)
    assert oracle.vehicle_config().hydro_backend == "python"
    assert tiny.vehicle_config().hydro_backend == "plugin"
    blows_up = _bundled("paper_mission.toml", 3.0, vehicle={"initial": {"u": 2e4}})
    scs = [tiny, slow, oracle, _bundled("paper_mission.toml", 3.0), blows_up]
    seeds = [7, 8, 9, 10, 11]
    alone = [run_mission(sc, seed) for sc, seed in zip(scs, seeds, strict=True)]
    assert len({len(r.log.data) for r in alone}) == 5
    assert alone[4].metrics["ending"] == "diverged"  # its message is compared below
    batched = run_missions(scs, seeds)
    for a, b in zip(alone, batched, strict=True):
        _assert_same(a, b)


def test_contacts_are_recorded_as_alone(tmp_path: Path) -> None:
    """A route straight through a rock (given as the plan): the contact events, the
    clearance verdict and the log of the one that hits it, beside one that flies round."""
    from test_campaign import TINY

    (tmp_path / "tiny.toml").write_text(TINY)
    sc = scenario_from_dict(tomllib.loads(TINY), tmp_path, "tiny.toml")
    around = plan_route(sc, sc.seed)
    straight = np.array([sc.route.start, sc.route.goal], dtype=float)
    through = dataclasses.replace(around, waypoints=straight)
    alone = [run_mission(sc, plan=p) for p in (through, around)]
    assert [e.kind for e in alone[0].events].count("contact") >= 1
    assert not alone[0].success and alone[1].success
    batched = run_missions([sc, sc], plans=[through, around])
    for a, b in zip(alone, batched, strict=True):
        _assert_same(a, b)


def test_bad_arguments_name_themselves() -> None:
    sc = _bundled("paper_mission.toml", 1.0)
    with pytest.raises(ValueError, match=r"^seeds: 1 seeds for 2 scenarios"):
        run_missions([sc, sc], seeds=[1])
    with pytest.raises(ValueError, match=r"^scenarios\[1\]: expected a Scenario"):
        run_missions([sc, "paper_mission.toml"])  # type: ignore[list-item]
    with pytest.raises(ValueError, match=r"^seeds\[0\]"):
        run_missions([sc], seeds=[1.5])  # type: ignore[list-item]
    assert run_missions([]) == []


def test_default_batch() -> None:
    assert default_batch(60, 2) == 8  # the bundled campaign on 2 workers
    assert default_batch(40, 0) == 10  # in-process counts as one worker
    assert default_batch(10_000, 64) == 16
    assert default_batch(56, 2) == 1 and default_batch(8, 0) == 1  # K < 8 would lose


def _journal(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "results" / "runs.jsonl").read_bytes().splitlines()]


def test_sweep_batched_in_process_gives_the_same_table_and_resumes(tmp_path: Path) -> None:
    c = load_campaign(write_campaign(tmp_path))
    run_sweep(c, tmp_path / "b1", workers=0, quiet=True, plots=False, batch=1)
    ref = table(tmp_path / "b1" / "runs.csv")
    assert len(ref) == 8 and {r["status"] for r in ref} == {"ok", "failed"}
    args = ["sweep", str(tmp_path / "campaign.toml"), "--workers", "0", "--quiet", "--no-plots"]
    assert main([*args, "--out", str(tmp_path / "b8"), "--batch", "8"]) == 0
    assert table(tmp_path / "b8" / "runs.csv") == ref
    # A sweep cut short (3 records in the journal) resumes in batches of 3: only the rest ran.
    log = tmp_path / "b8" / "results" / "runs.jsonl"
    log.write_bytes(b"".join(log.read_bytes().splitlines(keepends=True)[:3]))
    assert main([*args, "--out", str(tmp_path / "b8"), "--resume", "--batch", "3"]) == 0
    lines = _journal(tmp_path / "b8")
    assert len(lines) == 8 and len({x["key"] for x in lines}) == 8
    assert table(tmp_path / "b8" / "runs.csv") == ref


@pytest.mark.exclusive  # a local Ray with 2 CPUs
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="needs ray")
def test_sweep_batched_on_ray_gives_the_same_table(tmp_path: Path) -> None:
    from uuv_mujoco.campaigns.execute import ray_session

    c = load_campaign(write_campaign(tmp_path))
    run_sweep(c, tmp_path / "w0", workers=0, quiet=True, plots=False, batch=1)
    ref = table(tmp_path / "w0" / "runs.csv")
    args = ["sweep", str(tmp_path / "campaign.toml"), "--workers", "2", "--quiet", "--no-plots"]
    with ray_session(2):
        assert main([*args, "--out", str(tmp_path / "k8"), "--batch", "8"]) == 0
        assert main([*args, "--out", str(tmp_path / "k3"), "--batch", "3"]) == 0
    assert table(tmp_path / "k8" / "runs.csv") == ref
    assert table(tmp_path / "k3" / "runs.csv") == ref
    workers = {x["worker"] for x in _journal(tmp_path / "k8")}
    assert len(workers) == 1  # one task flew all 8


@pytest.mark.parametrize("bad", ["0", "-2", "2.5", "many"])
def test_bad_batch_is_one_line_and_exit_2(tmp_path: Path, bad: str, capsys) -> None:
    path = write_campaign(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(path), "--out", str(tmp_path / "out"), "--batch", bad])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "argument --batch: must be" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match=r"^batch: must be a whole number >= 1"):
        run_sweep(load_campaign(path), tmp_path / "out", workers=0, batch=0)


def test_missions_with_one_plan_key_are_planned_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """A campaign's common seeds: the same route for other controllers and currents is
    planned once per batch, and each mission still equals its run alone."""
    import uuv_mujoco.mission.batch_flights as bf
    from uuv_mujoco.mission.routing import plan_key

    base = _bundled("paper_mission.toml", 6.0)
    pd = _bundled("paper_mission.toml", 6.0, controller={"type": "pd"})
    drift = _bundled("paper_mission.toml", 6.0, current={"velocity_ned": [0.0, 0.3, 0.0]})
    assert plan_key(base) == plan_key(pd) == plan_key(drift) is not None
    # What plan_route reads changes the key: the seed, the planner, the route, the water.
    assert plan_key(base, 99) != plan_key(base)
    for section, entries in (
        ("planner", {"range": 3.0}),
        ("guidance", {"acceptance_radius": 2.5}),
        ("route", {"goal": [100.0, -40.0, 12.0]}),
        ("workspace", {"depth": [0.0, 16.0]}),
    ):
        changed = _bundled("paper_mission.toml", 6.0, **{section: entries})
        assert plan_key(changed) != plan_key(base), section
    calls: list[int] = []
    real = bf.plan_route

    def counted(sc: Scenario, seed: int | None = None):
        calls.append(seed)
        return real(sc, seed)

    alone = [run_mission(sc) for sc in (base, pd, drift, base)]
    monkeypatch.setattr(bf, "plan_route", counted)
    batched = run_missions([base, pd, drift, base], seeds=[None, None, None, 4])
    assert len(calls) == 2  # one plan for the first three, one for seed 4
    for a, b in zip(alone[:3], batched[:3], strict=True):
        _assert_same(a, b)
    assert batched[0].plan is not batched[1].plan  # copies: a flight cannot touch another's
    _assert_same(run_mission(base, 4), batched[3])


def test_chunks_keep_a_seed_together() -> None:
    from uuv_mujoco.campaigns.batched import chunks

    c = load_campaign(scenarios_dir().parent / "campaigns" / "controllers_in_currents.toml")
    got = chunks(c.runs, 8)
    assert sorted(s.key for chunk in got for s in chunk) == sorted(s.key for s in c.runs)
    assert [len(chunk) for chunk in got] == [8] * 7 + [4]
    assert max(len({s.seed for s in chunk}) for chunk in got) == 2  # not 5, as in campaign order
