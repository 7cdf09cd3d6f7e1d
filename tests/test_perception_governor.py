"""The speed governor (perception/governor.py): the seen distance along a route against a
brute-force reference, open-water beams and the hull's own cells, the speed law, and a
vehicle that must turn round crawling until its fan has looked where it goes."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco import run_mission
from uuv_mujoco.perception.config import PerceptionConfig
from uuv_mujoco.perception.governor import SpeedGovernor, route_samples
from uuv_mujoco.perception.occupancy import OccupancyMap
from uuv_mujoco.scenario.loader import scenario_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "models" / "scenarios"
RES = 0.5
TUBE = 1.1


def _grid() -> OccupancyMap:
    return OccupancyMap((0.0, -8.0, 0.0), (40.0, 8.0, 12.0), RES)


def _reference_seen(grid: OccupancyMap, seen: np.ndarray, here, route, step: float) -> float:
    """Walk the route point by point; a point is seen when every cell whose centre lies within
    the tube radius of the point's cell centre is seen (all cells tested, no offsets)."""
    pts = [np.asarray(here, float)] + [np.asarray(w, float) for w in route]
    samples, s = [], 0.0
    for a, b in itertools.pairwise(pts):
        L = float(np.linalg.norm(b - a))
        while s <= L + 1e-9:
            samples.append(a + (s / L) * (b - a))
            s += step
        s -= L
    unseen = grid.centres(np.argwhere(~seen))
    for i, p in enumerate(samples):
        c = grid.centres(grid.cell_of(p[None]))[0]
        if np.any(np.linalg.norm(unseen - c, axis=1) <= TUBE + 1e-9):
            return step * max(i - 1, 0)
    return math.inf


def test_the_seen_distance_equals_a_brute_force_walk_of_the_route() -> None:
    rng = np.random.default_rng(5)
    for trial in range(4):
        grid = _grid()
        grid.logodds[:] = -0.4  # every cell carved free...
        holes = rng.integers((4, 4, 4), (76, 28, 20), size=(3, 3))
        grid.logodds[tuple(holes.T)] = 0.0  # ...but three never looked at
        gov = SpeedGovernor(grid, TUBE, cruise_speed=0.7, reaction_s=5.0, horizon=50.0)
        here = np.array([3.0, rng.uniform(-2, 2), 6.0])
        route = np.array([[15.0, rng.uniform(-3, 3), 5.0], [37.0, 0.0, rng.uniform(4, 8)]])
        got = gov.seen_distance(here, route)
        ref = _reference_seen(grid, grid.logodds != 0, here, route, 0.5 * RES)
        assert got == pytest.approx(ref, abs=1e-9) or got == ref == math.inf, trial
    # A hole centred on the route at x = 20.25: the first point whose cell has its centre
    # within 1.1 m of it is in the cell centred at 19.25, i.e. at x = 19.0; seen up to the
    # point before it, a step (0.25 m) short.
    grid = _grid()
    grid.logodds[:] = -0.4
    grid.logodds[tuple(grid.cell_of(np.array([[20.1, 0.1, 6.1]]))[0])] = 0.0
    gov = SpeedGovernor(grid, TUBE, 0.7, 5.0, horizon=30.0)
    x0 = float(grid.centres(grid.cell_of(np.array([[2.1, 0.1, 6.1]])))[0, 0])
    start = np.array([x0, 0.25, 6.25])
    d = gov.seen_distance(start, np.array([[39.0, 0.25, 6.25]]))
    assert start[0] + d == pytest.approx(19.0 - 0.25)


def test_route_samples_follow_the_polyline_at_the_step() -> None:
    S = route_samples([0, 0, 0], [[3, 0, 0], [3, 4, 0]], 0.5, 100.0)
    assert len(S) == 15 and np.allclose(S[6], [3, 0, 0]) and np.allclose(S[-1], [3, 4, 0])
    assert np.allclose(np.linalg.norm(np.diff(S, axis=0), axis=1), 0.5)
    assert len(route_samples([0, 0, 0], [[10, 0, 0]], 0.5, 2.0)) == 5  # the horizon cuts


def test_beams_with_no_return_open_the_cells_they_cross_and_the_hull_its_own() -> None:
    grid = _grid()
    gov = SpeedGovernor(grid, TUBE, 0.7, 5.0, horizon=10.0)
    o = np.array([2.2, 0.3, 6.1])
    dirs = np.array([[1.0, 0.0, 0.0], [0.8, 0.6, 0.0], [0.9, 0.0, -0.4359]])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    gov.carve_open(o, dirs, reach=60.0)
    reach = gov.horizon + 2 * TUBE  # the carve goes only as far as the governor looks
    t = np.linspace(0.0, 1.0, 200_001)[:, None]
    oracle = set()
    for d in dirs:
        oracle |= set(map(tuple, grid.cell_of(o + t * reach * d).tolist()))
    assert set(map(tuple, np.argwhere(gov.open).tolist())) == oracle
    assert not (grid.logodds != 0).any()  # the map itself is not touched
    gov.mark_flown([10.0, 0.0, 6.0])
    c = grid.centres(np.argwhere(gov.flown))
    cc = grid.centres(grid.cell_of(np.array([[10.0, 0.0, 6.0]])))[0]
    assert np.all(np.linalg.norm(c - cc, axis=1) <= TUBE + 1e-9) and len(c) > 20


def test_the_speed_is_the_seen_distance_over_the_reaction_time_within_crawl_and_cruise() -> None:
    grid = _grid()
    grid.logodds[:] = -0.4
    grid.logodds[60:, :, :] = 0.0  # unseen beyond x = 30 - 1 (the grid starts at -1 m)
    gov = SpeedGovernor(grid, TUBE, cruise_speed=0.8, reaction_s=50.0, horizon=30.0)
    v = gov.update([25.0, 0.0, 6.0], np.array([[39.0, 0.0, 6.0]]))
    assert 0 < gov.seen_m < 4.0 and v == pytest.approx(0.2)  # the crawl
    v = gov.update([5.0, 0.0, 6.0], np.array([[39.0, 0.0, 6.0]]))
    assert v == pytest.approx(gov.seen_m / 50.0) and 0.2 < v < 0.8
    grid.logodds[:] = -0.4
    assert gov.update([5.0, 0.0, 6.0], np.array([[39.0, 0.0, 6.0]])) == 0.8  # all seen
    # A cell never seen 1 m above the track, 1 m ahead (in the fan's blind zone) counts.
    grid.logodds[:] = -0.4
    grid.logodds[tuple(grid.cell_of(np.array([[6.2, 0.2, 5.2]]))[0])] = 0.0
    here, route = np.array([5.25, 0.25, 6.25]), np.array([[39.0, 0.25, 6.25]])
    assert gov.seen_distance(here, route) < 1.0
    with pytest.raises(ValueError, match="reaction_s"):
        SpeedGovernor(grid, TUBE, 0.7, 0.0)


def _turn_round(**perception) -> dict:
    """Start facing away from the goal, open water: the route behind was never looked at."""
    return {
        "name": "turn_round",
        "seed": 2,
        "workspace": {"x": [0.0, 60.0], "y": [-20.0, 20.0], "depth": [0.0, 12.0]},
        "route": {"start": [30.0, 0.0, 6.0], "goal": [55.0, 0.0, 6.0]},
        "vehicle": {"initial": {"psi_deg": 180.0, "u": 0.0}},
        "planner": {"algorithm": "rrt_star", "max_iterations": 300, "vehicle_radius": 1.1},
        "guidance": {"mode": "point", "acceptance_radius": 3.0},
        "surge": {"cruise_speed": 0.7},
        "timing": {"control_dt": 0.01, "physics_dt": 0.01, "time_limit": 60.0},
        "perception": {"map": "unknown", **perception},
    }


def test_a_vehicle_facing_away_crawls_until_its_fan_has_seen_the_way() -> None:
    on = run_mission(scenario_from_dict(_turn_round(speed_governor=True), base_dir=SCENARIOS))
    off = run_mission(scenario_from_dict(_turn_round(), base_dir=SCENARIOS))  # the default
    for r in (on, off):
        assert r.metrics["perception"]["replans"] == 0  # nothing to see, nothing replanned
    crawl = 0.25 * 0.7
    t, u, psi = (on.log.column(k) for k in ("t", "u", "psi"))
    facing_away = np.cos(psi) < 0.0  # the fan looks away from the route to the goal
    assert facing_away[:100].all() and not facing_away[-100:].any()
    # The crawl, or a little more where the hull's own passage opened the first metre.
    assert np.max(u[facing_away]) < 0.3 and np.median(u[facing_away][100:]) < crawl + 0.03
    # Once turned, it creeps the first 6 m (their cells 1 m above and below the track the fan
    # never looked at: it opens +-1 m only 5.7 m off), then flies at the cruise speed.
    x = on.log.column("x")
    turned = int(np.argmax(~facing_away))
    assert np.max(u[(x < x[turned] + 5.0) & (t > t[turned])]) < 0.3
    assert np.max(u[x > x[turned] + 8.0]) > 0.65
    t0, u0, psi0, x0 = (off.log.column(k) for k in ("t", "u", "psi", "x"))
    # Without it: the turn at the turn crawl (the way on is more than 45 deg off the
    # heading; replanning.TURN_SLOW_DEG), then at speed over the 5 m the fan has not seen.
    assert np.max(u0[np.cos(psi0) < -0.5]) < 0.3
    back = int(np.argmax(np.cos(psi0) >= 0.0))
    assert np.max(u0[(x0 < x0[back] + 5.0) & (t0 > t0[back])]) > 0.4  # at speed, blind


def test_the_governor_and_the_fan_pitch_limit_are_perception_keys() -> None:
    assert not PerceptionConfig().speed_governor and not PerceptionConfig().pitch_within_fan
    with pytest.raises(ValueError, match=r"perception\.speed_governor"):
        PerceptionConfig(speed_governor=1)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"perception\.pitch_within_fan"):
        PerceptionConfig(pitch_within_fan="yes")  # type: ignore[arg-type]


def test_pitch_within_fan_caps_the_replanner_climb_at_the_fan_half_angle() -> None:
    from uuv_mujoco.mission.flight import Flight
    from uuv_mujoco.mission.routing import plan_route

    limits = {}
    for on in (True, False):
        doc = _turn_round(pitch_within_fan=on, sonar={"fov_v_deg": 16.0})
        doc["planner"]["pitch_limit_deg"] = 20.0
        sc = scenario_from_dict(doc, base_dir=SCENARIOS)
        loop = Flight(sc, plan_route(sc)).perception
        assert loop is not None
        limits[on] = loop.problem(np.array([30.0, 0.0, 6.0]), 1.0).pitch_limit
    assert limits[True] == pytest.approx(math.radians(8.0))
    assert limits[False] == pytest.approx(math.radians(20.0))
