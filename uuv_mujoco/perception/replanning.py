"""Sense, map and replan in flight: what the mission loop calls at each sonar ping.

At every ping the sonar is cast from the true pose, its returns are placed in the map from
the pose the autopilot knows (the estimate, with navigation on), and the cells that became
occupied join the planner's World. When any did, the rest of the route (from the vehicle to
the goal) is checked against that World with the planner's swept sphere. A blocked route is
replanned with RRT* from the vehicle's position, on an iteration budget (the determinism)
under a wall-clock cap. The flight applies the decision: fly the new route, hover and retry,
or fail after ``replan_attempts`` failed replans in a row.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from planning import PlanningProblem, PlanStatus, path_length

from .. import frames
from ..scenario.obstacles import planning_world
from ..scenario.scene import SEABED, WATER_SURFACE, geom_obstacle_ids
from .governor import QUARTER_TURN_S, SpeedGovernor
from .occupancy import MapWorld, OccupancyMap
from .sonar import Sonar

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..vehicle.simulator import Simulator, VehicleState

FloatArray = NDArray[np.float64]
SONAR_KEY = 200  # spawn keys of the scenario seed that no other part uses
REPLAN_KEY = 201
LEAD_M = 5.0  # m: a replan starts this far ahead (and beyond the acceptance radius)
BACK_OFF_PINGS = 100  # how far back along the track a start may be sought
SIMPLIFY_SHARE = 0.1  # of the replan budget, kept for shortening the new path


class Decision(NamedTuple):
    kind: str  # "replan" (fly ``waypoints``), "hover" (no path yet), "fail"
    waypoints: FloatArray | None
    detail: dict[str, Any]


def _rotation(s: VehicleState) -> FloatArray:
    return frames.rotation_ned_from_euler(s.phi, s.theta, s.psi)


def shortcut(path: FloatArray, problem: PlanningProblem) -> FloatArray:
    """Greedy string pulling: from each kept point, on to the farthest point of the path it
    has a valid straight motion to. At most n^2 / 2 motion checks (milliseconds), where the
    planner's own simplification took up to 0.2 s here, beyond the replan budget."""
    out, i, last = [path[0]], 0, len(path) - 1
    while i < last:
        j = last
        while j > i + 1 and not problem.is_motion_valid(path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return np.asarray(out)


class PerceptionLoop:
    """The sonar, the map and the replanner of one flight."""

    def __init__(self, scenario: Scenario, sim: Simulator):
        sc, cfg = scenario, scenario.perception
        self.scenario, self.config = sc, cfg
        model = sim.model
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "sonar")
        if site < 0:
            raise ValueError("the vehicle's MJCF has no 'sonar' site for [perception]")
        rng = np.random.default_rng(np.random.SeedSequence(sc.seed, spawn_key=(SONAR_KEY,)))
        self.sonar = Sonar(model, sim.data, sim.hull_id, site, cfg.sonar, rng)
        ws = sc.workspace
        self.grid = OccupancyMap(ws.bounds_min, ws.bounds_max, cfg.resolution)
        known = sc.known_obstacles()
        self.map_world = MapWorld(self.grid, lambda: planning_world(known))
        self.every = max(1, round(1.0 / (cfg.sonar.rate_hz * sc.timing.control_dt)))
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom)]
        # geom -> scenario obstacle, for the first detection range of each uncharted one.
        self._geom_obstacle = geom_obstacle_ids(model)
        self._unknown = {o.index for o in sc.obstacles} - {o.index for o in known}
        # The seabed's and the surface's returns are kept apart in the map ("boundary"): the
        # planner has them as its depth bounds. A charted obstacle's returns stay obstacle
        # cells: up to a cell proud of its face they keep the flight further off it, which
        # uncharted_wreck needed (without them the hull cut 0.4 m into the boulder's margin).
        self._boundary_ids = np.array(
            [g for g, n in enumerate(names) if n in (SEABED, WATER_SURFACE)], dtype=np.int32
        )
        self.first_detection: dict[int, float] = {}
        p = sc.planner
        lo, hi = sc.centre_depth_bounds()
        self.bounds_min = np.array([ws.bounds_min[0], ws.bounds_min[1], lo])
        self.bounds_max = np.array([ws.bounds_max[0], ws.bounds_max[1], hi])
        self.clearance = p.clearance
        self.path_clearance = p.clearance  # the clearance the route now flown was planned with
        self._planner = dataclasses.replace(
            p,
            algorithm="rrt_star",
            max_iterations=cfg.replan_max_iterations,
            time_budget_s=cfg.replan_budget_s,
        )
        self.failed_in_row = 0
        self.replans: list[dict[str, Any]] = []  # every replan's detail, failed ones too
        self.scan_s: list[float] = []  # wall time of cast + map update, per ping
        self.n_scans = 0
        # The last ping's (origin, points) in NED, for a viewer to draw.
        self.last_scan: tuple[FloatArray, FloatArray] | None = None
        self._trail: list[FloatArray] = []  # the mapped position at each ping
        self._heading: FloatArray | None = None  # horizontal unit heading at the last ping
        # The climb limit of replanned legs: within the fan's vertical half-angle, if asked.
        fan = math.radians(0.5 * cfg.sonar.fov_v_deg)
        self.pitch_limit = min(p.pitch_limit, fan) if cfg.pitch_within_fan else p.pitch_limit
        cruise = sc.surge.cruise_speed
        self.speed_limit = cruise  # the surge set-point the governor allows (m/s)
        self.governor = None
        if cfg.speed_governor:  # react: a ping, a replan, a quarter turn
            react = 1.0 / cfg.sonar.rate_hz + cfg.replan_budget_s + QUARTER_TURN_S
            self.governor = SpeedGovernor(self.grid, p.vehicle_radius, cruise, react)

    # ---- one ping -----------------------------------------------------------------------
    def due(self, step: int) -> bool:
        return step % self.every == 0

    def update(
        self, t: float, s: VehicleState, e: VehicleState, route: FloatArray
    ) -> Decision | None:
        """A ping at true state ``s``, mapped from ``e``; ``route`` the waypoints still ahead.
        With the governor on, ``speed_limit`` is then the surge set-point the route allows."""
        d = self._ping(t, s, e, route)
        if self.governor is not None and (d is None or d.waypoints is not None):
            ahead = route if d is None else d.waypoints
            self.speed_limit = self.governor.update(self._trail[-1], ahead)
        return d

    def _ping(
        self, t: float, s: VehicleState, e: VehicleState, route: FloatArray
    ) -> Decision | None:
        w0 = time.perf_counter()
        R_s, p_s = _rotation(s), np.array([s.x, s.y, s.z])
        scan = self.sonar.scan(R_s, p_s)  # the truth casts; the estimate maps
        R_e, p_e = (R_s, p_s) if e is s else (_rotation(e), np.array([e.x, e.y, e.z]))
        origin = self.sonar.origin(R_e, p_e)
        points = self.sonar.points(scan.ranges, R_e, p_e)
        self._detections(scan.geom_ids, scan.ranges)
        self.grid.insert(origin, points, np.isin(scan.geom_ids, self._boundary_ids))
        added = self.map_world.sync()
        if self.governor is not None:  # open water, for the governor's view only
            lost = np.isnan(scan.ranges)
            dirs = self.sonar.directions(R_e)[lost]
            self.governor.carve_open(origin, dirs, self.config.sonar.range[1])
        self.n_scans += 1
        self.last_scan = (origin, points)
        self._trail.append(p_e)
        self.scan_s.append(time.perf_counter() - w0)
        hovering = self.failed_in_row > 0
        if not added and not hovering:
            return None
        here = p_e
        if not hovering:
            blocked = self._blocked(here, route)
            if blocked is None:
                return None
            reason, cell = "route blocked", blocked
        else:
            reason, cell = "retry after no path", None
        h = (math.cos(e.psi), math.sin(e.psi), 0.0)
        self._heading = np.array(h)
        return self._replan(t, here, reason, cell)

    def _detections(self, geom_ids: NDArray[np.int32], ranges: FloatArray) -> None:
        hit = geom_ids >= 0
        if not self._unknown or not hit.any():
            return
        ob = self._geom_obstacle[geom_ids[hit]]
        r = ranges[hit]
        for i in set(ob.tolist()) & self._unknown:
            if i not in self.first_detection:
                self.first_detection[i] = float(r[ob == i].min())

    # ---- the route against the map ------------------------------------------------------
    def problem(self, start: FloatArray, clearance: float) -> PlanningProblem:
        start = np.clip(start, self.bounds_min, self.bounds_max)
        p = self.scenario.planner
        self.map_world.world.setup()
        return PlanningProblem(
            self.map_world.world, start, self.scenario.route.goal, self.bounds_min,
            self.bounds_max, p.vehicle_radius, clearance, self.pitch_limit,
        )  # fmt: skip

    def _blocked(self, here: FloatArray, route: FloatArray) -> FloatArray | None:
        """The map cell that blocks the route here -> route[0] -> ... (None: clear)."""
        checker = self.problem(here, self.path_clearance).checker
        pts = np.vstack([here, route])
        for a, b in itertools.pairwise(pts):
            if checker.capsule_collides(a, b):
                return self.map_world.nearest_cell(a, b)
        return None

    def _start(self, here: FloatArray) -> tuple[FloatArray, str]:
        """Where to plan from, and why: a point LEAD_M ahead on the present heading, where
        the way there is clear (the vehicle cannot turn on the spot, and a new first leg at
        a right angle is flown wide); else here; or, if here lacks even the hull's own radius
        from the map, the last point flown through with the full clearance (the way back is
        the way the vehicle came)."""
        full = self.problem(here, self.clearance).checker
        if self._heading is not None:
            lead = max(LEAD_M, self.scenario.guidance.acceptance_radius + 2.0)
            ahead = here + lead * self._heading
            if full.is_state_valid(ahead) and not full.capsule_collides(here, ahead):
                return ahead, "ahead"
        if self.problem(here, 0.0).is_state_valid(np.clip(here, self.bounds_min, self.bounds_max)):
            return here, "here"
        for q in reversed(self._trail[-BACK_OFF_PINGS:]):
            if full.is_state_valid(q):
                return q, "back"
        return here, "here"

    def _replan(self, t: float, here: FloatArray, reason: str, cell: FloatArray | None) -> Decision:
        w0 = time.perf_counter()
        n = len(self.replans)
        rng = np.random.default_rng(
            np.random.SeedSequence(self.scenario.seed, spawn_key=(REPLAN_KEY, n))
        )
        # Close to a wall just seen, the start may lack the full clearance: then plan with
        # less, down to none (the hull's sphere still clear of every occupied cell).
        res, problem, used = None, None, self.clearance
        budget = self.config.replan_budget_s
        start, where = self._start(here)
        for used in (self.clearance, 0.5 * self.clearance, 0.0):
            problem = self.problem(start, used)
            if problem.is_state_valid(problem.start):
                # The clock left after set-up, less a fifth kept for the simplification.
                left = budget - (time.perf_counter() - w0) - SIMPLIFY_SHARE * budget
                planner = dataclasses.replace(self._planner, time_budget_s=max(left, 1e-3))
                res = planner.build().solve(problem, rng=rng)
                break
        detail: dict[str, Any] = {
            "reason": reason,
            "blocking_cell": None if cell is None else [float(v) for v in cell],
            "clearance": used,
            "start": where,  # "ahead" | "here" | "back" (see _start)
        }
        if res is None or res.status is not PlanStatus.EXACT_SOLUTION:
            self.failed_in_row += 1
            wall = time.perf_counter() - w0
            detail |= {
                "status": "start inside the map" if res is None else res.status.name,
                "iterations": 0 if res is None else res.stats.iterations,
                "wall_s": wall,
                "planner_s": 0.0 if res is None else res.stats.solve_time,
                "path_length": None,
                "attempt": self.failed_in_row,
            }
            self.replans.append(detail)
            if self.failed_in_row >= self.config.replan_attempts:
                return Decision("fail", None, detail)
            return Decision("hover", None, detail)
        assert problem is not None
        path = res.path
        w1 = time.perf_counter()
        if self._planner.simplify:
            path = shortcut(path, problem)
        simplify_s = time.perf_counter() - w1
        if where != "here":  # fly from here to the start first
            path = np.vstack([here, path])
        wall = time.perf_counter() - w0
        self.failed_in_row = 0
        self.path_clearance = used
        detail |= {
            "status": res.status.name,
            "iterations": res.stats.iterations,
            "wall_s": wall,
            "path_length": path_length(path),
            "hit_time_cap": bool(res.stats.hit_time_cap),
            "planner_s": res.stats.solve_time,  # of wall_s, with simplify_s; the rest is set-up
            "simplify_s": simplify_s,
            # The new route from the vehicle (NED, mm): the viewer draws it, live and in replay.
            "path": np.round(path, 3).tolist(),
        }
        self.replans.append(detail)
        return Decision("replan", np.asarray(path[1:], dtype=float), detail)

    # ---- outputs ------------------------------------------------------------------------
    def metrics(self) -> dict[str, Any]:
        done = [r["wall_s"] for r in self.replans]
        return {
            "map": self.config.map,
            "replans": len(self.replans),
            "replan_wall_s_max": max(done) if done else None,
            "replan_wall_s_median": float(np.median(done)) if done else None,
            "first_detection_range_m": {
                self.scenario.obstacles[i].name: r for i, r in sorted(self.first_detection.items())
            },
            "path_length_ratio_to_known": None,  # filled by the mission, which flies both
            "map_cells": int(self.grid.occupied_obstacles().sum()),
        }

    def timing(self) -> dict[str, float]:
        s = self.scan_s
        return {"scans": self.n_scans, "scan_s_median": float(np.median(s)) if s else math.nan}
