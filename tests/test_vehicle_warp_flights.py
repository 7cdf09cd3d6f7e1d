"""A closed-loop batch of missions on WarpBatch (CPU device) against run_mission on the C plugin.

Five short missions (the paper mission with two seeds and both controllers, the
Gauss-Markov current one, a fixed short route that ends "done" and one that leaves a shrunk
workspace) fly in one batch for at most HORIZON_S and are compared with run_mission on the
same scenarios. The bound is the open-loop one of test_vehicle_warp.py, applied row by row:
after j control steps |a_warp - a_C| <= j * EPS * S, EPS = 32 u (u = 2^-24), S = max(1, the
largest |a| of the C run) per world and column; for the inputs S is the actuator's limit
(the controllers spread their error ranges over it). It holds in closed loop because the loop
is stable: LOS, the FLC/PD and the surge PI respond to a state difference with a bounded
input difference, and the damping and the feedback make both decay, so the float32 roundings
still add step by step instead of compounding (measured: at most 1.2 % of the bound for the
pose and velocities, 13.4 % for the inputs). The discrete events
(waypoint switches, done, leaving the workspace) then fall on the same step: a step moves the
hull ~7 mm, the states differ by ~1e-5 m. Full-length outcomes are in docs/gpu.md (too slow
for CPU CI: ~10 min).
"""

from __future__ import annotations

import dataclasses
import os
from types import SimpleNamespace

import numpy as np
import pytest

from uuv_mujoco import load_scenario
from uuv_mujoco.mission import Flight, plan_route, run_mission
from uuv_mujoco.mission.log import INDEX
from uuv_mujoco.mission.warp_flights import _drop_diverged, run_missions_warp
from uuv_mujoco.paths import scenarios_dir
from uuv_mujoco.scenario import Scenario
from uuv_mujoco.vehicle.simulator import Simulator
from uuv_mujoco.vehicle.warp_batch import require_warp

require_warp(quiet=True)

DEVICE = os.environ.get("UUV_WARP_DEVICE", "cpu")
EPS = 32 * 2.0**-24
HORIZON_S = 10.0
GROUPS = {
    "pose": ("x", "y", "z", "theta", "psi"),
    "velocity": ("u", "v", "w", "q", "r"),
    "inputs": ("tau1", "tau5", "tau6"),
}


def _short(sc: Scenario, **changes: object) -> Scenario:
    timing = dataclasses.replace(sc.timing, time_limit=HORIZON_S)
    return dataclasses.replace(sc, timing=timing, **changes)  # type: ignore[arg-type]


def _missions() -> list[Scenario]:
    base = load_scenario(scenarios_dir() / "paper_mission.toml")
    current = load_scenario(scenarios_dir() / "paper_mission_current.toml")
    route = np.array([[0.0, 0.0, 2.0], [3.0, 1.0, 2.5], [6.0, -1.0, 3.0]])
    fixed = dataclasses.replace(base.route, waypoints=route)
    ws = base.workspace
    shrunk = dataclasses.replace(ws, bounds_max=np.array([1.0, *ws.bounds_max[1:]]))
    return [
        _short(base),
        _short(base.with_overrides(seed=3, controller="pd")),
        _short(current),  # its own Gauss-Markov water, set per world every step
        _short(base, route=fixed),  # ends "done" inside the horizon
        _short(base.with_overrides(controller="pd"), route=fixed, workspace=shrunk),
    ]


@pytest.fixture(scope="module")
def flown():
    scenarios = _missions()
    batch = run_missions_warp(scenarios, device=DEVICE)
    return [(b, run_mission(sc)) for sc, b in zip(scenarios, batch, strict=True)]


def test_the_batch_ends_every_mission_as_the_c_plugin_does(flown) -> None:
    endings = [b.metrics["ending"] for b, _ in flown]
    assert endings == [c.metrics["ending"] for _, c in flown]
    assert endings == ["time_limit", "time_limit", "time_limit", "done", "left_workspace"]
    for b, c in flown:
        assert b.log.n == c.log.n
        assert [(e.time, e.kind) for e in b.events] == [(e.time, e.kind) for e in c.events]
        assert b.metrics["success"] == c.metrics["success"]
        got, want = b.metrics["waypoints_reached"], c.metrics["waypoints_reached"]
        assert [(w["index"], w["time"]) for w in got] == [(w["index"], w["time"]) for w in want]
        miss = [w["miss_distance"] for w in got]
        assert miss == pytest.approx([w["miss_distance"] for w in want], abs=1e-4)


@pytest.mark.parametrize("group", list(GROUPS))
def test_each_world_follows_the_c_plugin_within_float32(flown, group: str) -> None:
    cols = [INDEX[name] for name in GROUPS[group]]
    for b, c in flown:
        a, ref = b.log.data[:, cols], c.log.data[:, cols]
        steps = np.maximum(np.arange(len(ref)), 1)[:, None]
        scale = np.maximum(1.0, np.max(np.abs(ref), axis=0))
        if group == "inputs":  # the scale of an input is its actuator's limit (see the top)
            scale = Simulator(c.scenario.vehicle_config()).ctrl_range[:, 1]
        bound = steps * EPS * scale
        err = np.abs(a - ref)
        worst = np.unravel_index(np.argmax(err / bound), err.shape)
        assert np.all(err <= bound), (b.scenario.name, group, worst, err[worst], bound[worst])
        assert np.array_equal(b.log.data[:, INDEX["t"]], c.log.data[:, INDEX["t"]])


def test_bad_input_is_a_value_error_naming_the_argument() -> None:
    base = load_scenario(scenarios_dir() / "paper_mission.toml")
    with pytest.raises(ValueError, match=r"^scenarios: empty"):
        run_missions_warp([], device=DEVICE)
    six = dataclasses.replace(base, vehicle=dataclasses.replace(base.vehicle, dof=6))
    with pytest.raises(ValueError, match=r"^scenarios\[1\] .*vehicle model"):
        run_missions_warp([base, six], device=DEVICE)
    slow = dataclasses.replace(base, timing=dataclasses.replace(base.timing, control_dt=0.02))
    with pytest.raises(ValueError, match=r"^scenarios\[1\] .*control_dt"):
        run_missions_warp([base, slow], device=DEVICE)
    with pytest.raises(ValueError, match=r"^plans: "):
        run_missions_warp([base, base], device=DEVICE, plans=[None])
    with pytest.raises(ValueError, match=r"^scenarios\[1\]: not a Scenario"):
        run_missions_warp([base, "paper_mission"], device=DEVICE)  # type: ignore[list-item]


def test_a_world_that_diverges_in_the_batch_ends_as_simulator_step_ends_it() -> None:
    base = load_scenario(scenarios_dir() / "paper_mission.toml")
    plan = plan_route(base)
    flights = [Flight(base, plan) for _ in range(3)]
    qvel = np.zeros((3, 5))
    qvel[0, 2], qvel[1, 4] = np.nan, 2e4  # non-finite; beyond MAX_SPEED; fine
    fake = SimpleNamespace(qpos=np.zeros((3, 5)), qvel=qvel, config=base.vehicle_config())
    assert _drop_diverged(fake, flights, [0, 1, 2], 1.25) == [2]  # type: ignore[arg-type]
    for f, why in zip(flights[:2], ("non-finite state", "a velocity beyond 10000"), strict=True):
        assert f.finished and f.outcome == "diverged"
        assert [(e.time, e.kind) for e in f.events] == [(1.25, "diverged"), (1.25, "diverged")]
        assert why in f.events[0].detail["message"]
    assert not flights[2].finished and flights[2].events == []
