"""The replanner's commitment, its escape from inside a clearance, and its deadline.

A replan commits: for ``COMMIT_PINGS`` pings only the hull's own radius blocks its route; a
vehicle inside a cell's clearance flies its first leg out of it on the hull's radius; a
replan from there starts from a point that has the clearance ("escape"); one from ahead that
turns back turns here; a retry on the same map grows the last tree on; the vehicle turns
onto a leg far off its heading at a crawl; a replan from ahead keeps the leg being flown;
and the whole replan (set-up, RRT*, shortening) keeps to one deadline, the budget, RRT*
reading the clock before each collision check (slow checks, a tree grown on).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from planning import PlanningProblem, World
from uuv_mujoco.mission.flight import Flight
from uuv_mujoco.mission.routing import plan_route
from uuv_mujoco.perception import replanning
from uuv_mujoco.perception.replanning import COMMIT_PINGS, PerceptionLoop
from uuv_mujoco.perception.route import heading_off_deg, shortcut, turn_deg
from uuv_mujoco.scenario.loader import scenario_from_dict

SCENARIOS = Path(__file__).resolve().parents[1] / "models" / "scenarios"
DOC = {
    "name": "open_water",
    "seed": 5,
    "workspace": {"x": [0.0, 60.0], "y": [-30.0, 30.0], "depth": [0.0, 15.0]},
    "route": {"start": [5.0, 0.0, 7.0], "goal": [55.0, 0.0, 7.0]},
    "planner": {
        "algorithm": "rrt_star",
        "max_iterations": 300,
        "range": 8.0,
        "vehicle_radius": 1.1,
        "clearance": 1.0,
        "pitch_limit_deg": 20.0,
    },
    "guidance": {"mode": "point", "acceptance_radius": 3.0},
    "timing": {"control_dt": 0.01, "physics_dt": 0.01, "integrator": "RK4", "time_limit": 60.0},
    "perception": {"map": "unknown", "replan_budget_s": 0.3, "replan_max_iterations": 100000},
}
# A wall of map cells across x = 30..31 m, y = -10..10 m, the full depth.
WALL_LO, WALL_HI = np.array([30.0, -10.0, 0.0]), np.array([31.0, 10.0, 15.0])


@pytest.fixture()
def loop() -> PerceptionLoop:
    sc = scenario_from_dict(DOC, base_dir=SCENARIOS)
    lp = Flight(sc, plan_route(sc)).perception
    assert lp is not None
    g = lp.grid
    c = np.argwhere(np.ones(g.shape, dtype=bool))
    centres = g.centres(c)
    inside = np.all((centres >= WALL_LO) & (centres <= WALL_HI), axis=1)
    cells = c[inside]
    g.logodds[tuple(cells.T)] = 1.0
    g.obstacle[tuple(cells.T)] = True
    g.pending.append(np.ravel_multi_index(tuple(cells.T), g.shape))
    assert lp.map_world.sync() == len(cells)
    lp._heading = np.array([1.0, 0.0, 0.0])
    return lp


def test_a_first_leg_out_of_the_clearance_needs_only_the_hull_radius_until_it_has_it(
    loop: PerceptionLoop,
) -> None:
    # 1.6 m off the wall's face: outside the hull's 1.1 m, inside the planner's 2.1 m.
    here = np.array([30.0 - 0.25 - 1.6, 0.0, 7.0])
    full = loop.problem(here, loop.clearance).checker
    assert full.sphere_collides(here) and not loop.problem(here, 0.0).checker.sphere_collides(here)
    away = np.array([here[0] - 15.0, 0.0, 7.0])
    along = np.array([here[0], -9.0, 7.0])  # never regains the clearance
    into = np.array([here[0] + 4.0, 0.0, 7.0])
    loop._since_replan = COMMIT_PINGS
    assert loop._blocked(here, away[None]) is None
    assert loop._blocked(here, along[None]) is not None
    assert loop._blocked(here, into[None]) is not None
    # A leg out that then turns back into the clearance is blocked from where it has it.
    assert loop._blocked(here, np.array([away, [28.0, 5.0, 7.0]])) is not None
    # One that leaves it only past the wall's end, on the hull's radius until then, passes.
    shallow = here + 30.0 * np.array([-np.sin(np.radians(1.0)), -np.cos(np.radians(1.0)), 0.0])
    assert loop._blocked(here, shallow[None]) is None
    assert loop._blocked(here, (here + np.array([-8.0, -6.0, 0.0]))[None]) is None
    # Nearer than half the clearance, the leg out keeps the hull's radius.
    close = np.array([30.0 - 1.5, 0.0, 7.0])
    assert loop._blocked(close, away[None]) is None
    # Inside even the hull's radius: a leg out of it within 2 m, never nearer the map.
    touching = np.array([30.0 - 0.8, 0.0, 7.0])
    assert loop._blocked(touching, away[None]) is None
    assert loop._blocked(touching, np.array([touching[0], -9.0, 7.0])[None]) is not None
    assert loop._blocked(touching, np.array([34.0, 0.0, 7.0])[None]) is not None  # through
    # Committed to a new route, only the hull's radius blocks it.
    loop._since_replan = 0
    assert loop._blocked(here, along[None]) is None
    assert loop._blocked(here, into[None]) is not None


def test_from_inside_a_clearance_a_replan_starts_from_a_point_that_has_it(
    loop: PerceptionLoop,
) -> None:
    here = np.array([30.0 - 0.25 - 1.6, 0.0, 7.0])
    start, where = loop._start(here)  # facing the wall
    assert where == "escape"
    full = loop.problem(here, loop.clearance).checker
    assert full.is_state_valid(start) and start[0] < here[0]
    assert np.isclose(np.linalg.norm(start - here), replanning.LEAD_M)
    # Facing along the wall the nearest direction that leaves the clearance is 30 deg off.
    loop._heading = np.array([0.0, 1.0, 0.0])
    start, where = loop._start(here)
    assert where == "escape" and start[0] < here[0] and start[1] > here[1]
    # From inside the hull's radius too (not back along the track: a U-turn by the wall).
    start, where = loop._start(np.array([30.0 - 0.8, 0.0, 7.0]))
    assert where == "escape" and start[0] < 29.0
    # Out of every clearance, the start is ahead on the heading, as before.
    far = np.array([10.0, 0.0, 7.0])
    start, where = loop._start(far)
    assert where == "ahead" and np.allclose(start - far, (0.0, replanning.LEAD_M, 0.0))


def test_a_replan_from_inside_the_clearance_plans_the_rest_with_the_full_clearance(
    loop: PerceptionLoop,
) -> None:
    here = np.array([30.0 - 0.25 - 1.6, 0.0, 7.0])
    d = loop._replan(0.0, here, "route blocked", None)
    assert d.kind == "replan", d.detail
    assert d.detail["start"] == "escape" and d.detail["clearance"] == loop.clearance
    assert loop.path_clearance == loop.clearance and loop._since_replan == 0
    route = np.vstack([here, d.waypoints])
    loop._since_replan = COMMIT_PINGS  # past the commitment: the route passes in full
    assert loop._blocked(here, d.waypoints) is None
    full = loop.problem(here, loop.clearance)
    assert full.is_path_valid(route[1:])


class SlowProblem:
    """A problem whose motion checks take 5 ms each (a loaded machine, a large map)."""

    def __init__(self, problem: PlanningProblem):
        self.problem = problem
        self.calls = 0

    def is_motion_valid(self, a, b) -> bool:
        self.calls += 1
        time.sleep(0.005)
        return self.problem.is_motion_valid(a, b)


def test_the_shortening_stops_at_its_deadline_keeping_a_valid_path() -> None:
    world = World()
    world.add_box([20.0, 20.0, 7.5], [2.0, 16.0, 15.0])
    lo, hi = np.array([0.0, 0.0, 0.5]), np.array([40.0, 40.0, 14.5])
    problem = PlanningProblem(world, [2.0, 20.0, 7.0], [38.0, 20.0, 7.0], lo, hi, 1.0, 0.5)
    t = np.linspace(0.0, np.pi, 40)
    arc = np.column_stack([20.0 - 18.0 * np.cos(t), 20.0 + 12.0 * np.sin(t), np.full(40, 7.0)])
    assert problem.is_path_valid(arc)
    slow = SlowProblem(problem)
    t0 = time.perf_counter()
    out = shortcut(arc, slow, deadline=t0 + 0.05)
    took = time.perf_counter() - t0
    assert took < 0.05 + 0.03  # one check past the deadline at most, and the copy
    assert problem.is_path_valid(out) and len(out) <= len(arc)
    assert np.array_equal(out[-1], arc[-1]) and np.array_equal(out[0], arc[0])
    # Without a deadline it goes on to the end (the same checks as before).
    full = shortcut(arc, problem)
    assert len(full) < len(out) and problem.is_path_valid(full)
    # A deadline already past keeps the path as it is.
    assert np.array_equal(shortcut(arc, slow, deadline=0.0), arc)


def test_the_whole_replan_keeps_to_its_budget_with_a_slow_shortening(
    loop: PerceptionLoop, monkeypatch
) -> None:
    monkeypatch.setattr(
        PlanningProblem,
        "is_motion_valid",
        lambda self, a, b: time.sleep(0.01) or self.checker.is_motion_valid(a, b),
    )
    here = np.array([10.0, 0.0, 7.0])
    budget = loop.config.replan_budget_s
    for _ in range(3):
        d = loop._replan(0.0, here, "route blocked", None)
        assert d.kind == "replan"
        # One motion check (10 ms here) past the deadline at most.
        assert d.detail["wall_s"] <= budget + 0.02, d.detail


def test_a_replan_from_ahead_that_turns_back_turns_here_instead(loop: PerceptionLoop) -> None:
    assert turn_deg(np.zeros(3), np.array([1.0, 0, 0]), np.array([0.0, 0, 0])) == 180
    assert turn_deg(np.zeros(3), np.array([1.0, 0, 0]), np.array([2.0, 1, 5])) == pytest.approx(45)
    # Facing away from the goal, in open water beside the wall's end.
    loop._heading = np.array([-1.0, 0.0, 0.0])
    here = np.array([20.0, 18.0, 7.0])
    d = loop._replan(0.0, here, "route blocked", None)
    assert d.kind == "replan" and d.detail["start"] == "ahead, turned here"
    ahead = here + replanning.LEAD_M * loop._heading
    assert not np.allclose(d.waypoints[0], ahead)
    assert d.waypoints[0][0] > ahead[0]  # on towards the goal, not 5 m away first
    route = np.vstack([here, d.waypoints])
    assert loop.problem(here, loop.clearance).is_path_valid(route)


def test_rrt_star_grows_a_given_tree_on() -> None:
    from planning.rrt_star import RRTStar

    world = World()
    world.add_box([20.0, 20.0, 7.5], [2.0, 30.0, 15.0])  # a wall with a gap at each end
    lo, hi = np.array([0.0, 0.0, 1.0]), np.array([40.0, 40.0, 14.0])
    problem = PlanningProblem(world, [2.0, 20.0, 7.0], [38.0, 20.0, 7.0], lo, hi, 1.0, 0.5)
    first = RRTStar(range=4.0, max_time=None, max_iterations=40).solve(
        problem, np.random.default_rng(1)
    )
    assert not first.solved and len(first.tree.nodes) > 10
    grown = RRTStar(range=4.0, max_time=None, max_iterations=3000).solve(
        problem, np.random.default_rng(2), tree=first.tree
    )
    n = len(first.tree.nodes)
    assert grown.solved and problem.is_path_valid(grown.path)
    assert np.array_equal(grown.tree.nodes[:n], first.tree.nodes)  # the same nodes, on
    T = grown.tree
    for i in range(1, len(T.nodes)):  # every edge valid, every cost the way to the root
        j = int(T.parents[i])
        assert problem.is_motion_valid(T.nodes[j], T.nodes[i])
        assert T.costs[i] == pytest.approx(T.costs[j] + np.linalg.norm(T.nodes[i] - T.nodes[j]))
    with pytest.raises(ValueError, match="rooted"):
        other = PlanningProblem(world, [3.0, 20.0, 7.0], [38.0, 20.0, 7.0], lo, hi, 1.0, 0.5)
        RRTStar(range=4.0, max_time=None, max_iterations=10).solve(other, tree=first.tree)


def test_a_retry_on_the_same_map_grows_the_last_attempt_on(loop: PerceptionLoop) -> None:
    import dataclasses

    loop._planner = dataclasses.replace(loop._planner, max_iterations=4)
    here = np.array([10.0, 0.0, 7.0])
    first = loop._replan(0.0, here, "route blocked", None)
    assert first.kind == "hover" and first.detail["grown_on"] == 0
    nodes = first.detail["iterations"]
    second = loop._replan(0.2, here + np.array([0.1, 0.0, 0.0]), "retry after no path", None)
    assert second.detail["grown_on"] >= 2 and second.detail["start"] == "ahead"
    assert second.detail["grown_on"] <= nodes + 1
    # A new cell on the map since: the retry starts afresh.
    loop._map_version += 1
    third = loop._replan(0.4, here, "retry after no path", None)
    assert third.detail["grown_on"] == 0


def test_a_leg_far_off_the_heading_is_turned_onto_at_a_crawl() -> None:
    off = heading_off_deg
    here = np.zeros(3)
    assert off(0.0, here, np.array([[10.0, 0.0, 3.0]])) == pytest.approx(0.0)
    assert off(0.0, here, np.array([[0.0, -10.0, 0.0]])) == pytest.approx(90.0)
    back = off(np.pi - 0.1, here, np.array([[10.0, 0.0, 0.0]]))
    assert back == pytest.approx(180 - 5.7296, abs=1e-3)
    assert off(0.3, here, np.empty((0, 3))) == 0.0
    assert replanning.TURN_SLOW_DEG == 45.0 and replanning.TURN_CRAWL == 0.25


def _slow_checks(monkeypatch, sleep_s: float) -> None:
    """Every swept-capsule query takes ``sleep_s`` more (a large map, a loaded machine)."""
    from planning.validity import ValidityChecker

    orig = ValidityChecker.segment_free

    def slow(self, *a):
        time.sleep(sleep_s)
        return orig(self, *a)

    monkeypatch.setattr(ValidityChecker, "segment_free", slow)


def test_rrt_star_grown_on_keeps_its_deadline_within_one_check(monkeypatch) -> None:
    from planning.rrt_star import RRTStar

    world = World()
    world.add_box([20.0, 20.0, 7.5], [2.0, 30.0, 15.0])
    lo, hi = np.array([0.0, 0.0, 1.0]), np.array([40.0, 40.0, 14.0])
    problem = PlanningProblem(world, [2.0, 20.0, 7.0], [38.0, 20.0, 7.0], lo, hi, 1.0, 0.5)
    first = RRTStar(range=4.0, max_time=None, max_iterations=400).solve(
        problem, np.random.default_rng(1)
    )
    # Iterations binding first: the clock read inside an iteration changes nothing.
    runs = [
        RRTStar(range=4.0, max_time=t, max_iterations=300).solve(
            problem, np.random.default_rng(3), tree=first.tree
        )
        for t in (None, 100.0)
    ]
    assert np.array_equal(runs[0].tree.nodes, runs[1].tree.nodes)
    assert np.array_equal(runs[0].tree.parents, runs[1].tree.parents)
    # 2 ms per check: an iteration of this tree made up to ~20 (a 70 ms overrun before the
    # clock was read before each check); now at most the check under way and the goal's.
    _slow_checks(monkeypatch, 0.002)
    for seed in range(3):
        t0 = time.perf_counter()
        r = RRTStar(range=4.0, max_time=0.05, max_iterations=None).solve(
            problem, np.random.default_rng(seed), tree=first.tree
        )
        assert time.perf_counter() - t0 <= 0.05 + 0.012
        T = r.tree
        for i in range(len(first.tree.nodes), len(T.nodes)):  # the new edges stay valid
            j = int(T.parents[i])
            assert problem.checker.capsule_collides(T.nodes[j], T.nodes[i]) is False
            assert T.costs[i] == pytest.approx(T.costs[j] + np.linalg.norm(T.nodes[i] - T.nodes[j]))


def test_a_grown_on_retry_keeps_the_budget_with_slow_collision_checks(
    loop: PerceptionLoop, monkeypatch
) -> None:
    import dataclasses

    loop._planner = dataclasses.replace(loop._planner, max_iterations=30)
    here = np.array([10.0, 0.0, 7.0])
    assert loop._replan(0.0, here, "route blocked", None).kind == "hover"
    loop._planner = dataclasses.replace(loop._planner, max_iterations=100000)
    _slow_checks(monkeypatch, 0.003)  # 3 ms per swept-capsule query, set-up and RRT* alike
    budget = loop.config.replan_budget_s
    d = loop._replan(0.2, here, "retry after no path", None)
    assert d.detail["grown_on"] > 1  # the tree continued
    assert d.detail["wall_s"] <= budget + 0.012, d.detail


def test_a_replan_keeps_the_leg_being_flown_when_its_way_on_is_clear(
    loop: PerceptionLoop,
) -> None:
    here = np.array([10.0, 0.0, 7.0])
    loop._heading = np.array([0.0, 1.0, 0.0])  # still turning onto the leg to +x
    loop._leg_end = np.array([20.0, 0.0, 7.0])
    start, where = loop._start(here)
    assert where == "ahead" and np.allclose(start - here, (replanning.LEAD_M, 0.0, 0.0))
    loop._leg_end = np.array([12.0, 0.0, 7.5])  # nearer than the lead: its end
    assert np.array_equal(loop._start(here)[0], loop._leg_end)
    # A leg whose first LEAD_M runs into the wall's clearance: along the heading instead.
    near = np.array([26.0, 0.0, 7.0])
    loop._leg_end = np.array([40.0, 0.0, 7.0])
    start, where = loop._start(near)
    assert where == "ahead" and np.allclose(start - near, (0.0, replanning.LEAD_M, 0.0))
