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
import gc
import itertools
import math
import time
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from planning import PlanningProblem, PlanStatus, path_length
from planning.problem import Tree

from .. import frames
from ..scenario.obstacles import planning_world
from ..scenario.scene import SEABED, WATER_SURFACE, geom_obstacle_ids
from .governor import QUARTER_TURN_S, SpeedGovernor
from .occupancy import MapWorld, OccupancyMap
from .route import heading_off_deg, shortcut, turn_deg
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
FINISH_S = 0.002  # s of the budget kept after the shortening, for assembling the route
COMMIT_PINGS = 5  # pings after a replan during which only the hull's radius blocks its route
EXIT_STEP_M = 0.25  # m: how finely a first leg is walked to where it regains the clearance
# Escape directions (deg off the heading, nearest first) from inside a cell's clearance.
ESCAPE_TURNS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)
TURN_SLOW_DEG = 45.0  # the way on further off the heading than this: turn at a crawl
TURN_CRAWL = 0.25  # of the cruise speed
HAIRPIN_DEG = 90.0  # a replan from ahead whose way on turns back more than this turns here
HULL_EXIT_M = 2.0  # m: a leg from inside the hull's radius must leave it this soon
HULL_KEEP = (0.8, 0.6, 0.4, 0.2)  # of the hull's radius: what such a leg keeps, at the least


class _Attempt(NamedTuple):
    """A replan that found no path: its start, clearance, kind of start, tree and map."""

    start: FloatArray
    clearance: float
    where: str
    tree: Tree
    version: int


class Decision(NamedTuple):
    kind: str  # "replan" (fly ``waypoints``), "hover" (no path yet), "fail"
    waypoints: FloatArray | None
    detail: dict[str, Any]


def _rotation(s: VehicleState) -> FloatArray:
    return frames.rotation_ned_from_euler(s.phi, s.theta, s.psi)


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
        self._since_replan = COMMIT_PINGS  # pings since the last replan that found a path
        self._map_version = 0  # pings that added cells to the World
        self._warm: _Attempt | None = None  # the last failed attempt, to grow on
        self.replans: list[dict[str, Any]] = []  # every replan's detail, failed ones too
        self.scan_s: list[float] = []  # wall time of cast + map update, per ping
        self.n_scans = 0
        # The last ping's (origin, points) in NED, for a viewer to draw.
        self.last_scan: tuple[FloatArray, FloatArray] | None = None
        self._trail: list[FloatArray] = []  # the mapped position at each ping
        self._heading: FloatArray | None = None  # horizontal unit heading at the last ping
        self._leg_end: FloatArray | None = None  # the route's next waypoint at the last ping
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
        ``speed_limit`` is then the surge set-point the route allows: the cruise speed (the
        governor's, with it on), a quarter of it while the way on is far off the heading."""
        d = self._ping(t, s, e, route)
        if d is None or d.waypoints is not None:
            ahead = route if d is None else d.waypoints
            cruise = self.scenario.surge.cruise_speed
            if self.governor is not None:
                cruise = self.governor.update(self._trail[-1], ahead)
            # Turning onto a leg far off the heading: at a crawl, on a tighter circle (the
            # yaw torque does not depend on the speed), not swept wide into what is near.
            turn = heading_off_deg(e.psi, self._trail[-1], ahead)
            self.speed_limit = cruise * TURN_CRAWL if turn > TURN_SLOW_DEG else cruise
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
        self._map_version += bool(added)
        if self.governor is not None:  # open water, for the governor's view only
            lost = np.isnan(scan.ranges)
            dirs = self.sonar.directions(R_e)[lost]
            self.governor.carve_open(origin, dirs, self.config.sonar.range[1])
        self.n_scans += 1
        self.last_scan = (origin, points)
        self._trail.append(p_e)
        self.scan_s.append(time.perf_counter() - w0)
        hovering = self.failed_in_row > 0
        self._since_replan += 1
        # The commitment to the last replan's route ends: check it in full once.
        recheck = self._since_replan == COMMIT_PINGS
        if not added and not hovering and not recheck:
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
        self._leg_end = np.array(route[0], dtype=float) if len(route) else None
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
        """The map cell that blocks the route here -> route[0] -> ... (None: clear).

        For ``COMMIT_PINGS`` pings after a replan only the hull's own radius blocks the new
        route (the replan commits: new cells near it wait for the window's end, instead of a
        new route at each ping, each in a new direction). Then the planner's clearance. The
        first leg is checked from where it first has that (``_leg_clear``): a vehicle inside a
        cell's clearance flies out of it on the leg it has."""
        committed = self._since_replan < COMMIT_PINGS
        clearance = 0.0 if committed else self.path_clearance
        checker = self.problem(here, clearance).checker
        pts = np.vstack([here, route])
        for k, (a, b) in enumerate(itertools.pairwise(pts)):
            if k == 0 and not self._leg_clear(a, b, clearance):
                return self.map_world.nearest_cell(a, b)
            if k > 0 and checker.capsule_collides(a, b):
                return self.map_world.nearest_cell(a, b)
        return None

    def _checker(self, radius: float) -> Any:
        """A validity checker of the map World for a sphere of ``radius``."""
        return PlanningProblem(
            self.map_world.world, self.bounds_min, self.bounds_max, self.bounds_min,
            self.bounds_max, radius, 0.0, self.scenario.planner.pitch_limit,
        ).checker  # fmt: skip

    def _leg_clear(self, a: FloatArray, b: FloatArray, clearance: float) -> bool:
        """Is the leg a -> b clear with ``clearance``, from where it first has it?

        A start that lacks it (the vehicle inside a cell's clearance) must regain it within
        the lead (``LEAD_M``) along the leg, and until then keep half of it, or none (the
        hull's radius), whichever the start has. A start inside even the hull's radius must
        leave that within ``HULL_EXIT_M``, never nearer to the map than it is (a capsule of
        the radius it has), and then as above. A leg that does not is blocked."""
        r0 = self.scenario.planner.vehicle_radius
        full = self._checker(r0 + clearance)
        if not full.sphere_collides(a):
            return not full.capsule_collides(a, b)
        d = b - a
        L = max(float(np.linalg.norm(d)), 1e-12)

        def first_clear(checker: Any, reach: float) -> FloatArray | None:
            for s in np.arange(EXIT_STEP_M, min(reach, L) + EXIT_STEP_M, EXIT_STEP_M):
                p = a + min(float(s), L) / L * d
                if not checker.sphere_collides(p):
                    return p
            return None

        inner = None
        if clearance > 0.0:
            inner = self._checker(r0)
            inner = None if inner.sphere_collides(a) else inner
        if inner is None:
            # Inside the hull's radius: out of it within HULL_EXIT_M, never nearer the map.
            keep = next(
                (k for f in HULL_KEEP for k in [self._checker(f * r0)] if not k.sphere_collides(a)),
                None,
            )
            hull = full if clearance == 0.0 else self._checker(r0)
            p = None if keep is None else first_clear(hull, HULL_EXIT_M)
            if p is None or keep.capsule_collides(a, p):
                return False
            return self._leg_clear(p, b, clearance)
        p = first_clear(full, L)
        if p is None:
            return False
        return not inner.capsule_collides(a, p) and not full.capsule_collides(p, b)

    def _start(self, here: FloatArray) -> tuple[FloatArray, str]:
        """Where to plan from, and why: a point LEAD_M on along the leg flown or the heading
        (``_ahead``), where the way there is clear (the vehicle cannot turn on the spot, and
        a first leg at a right angle is flown wide); from inside a clearance, the point LEAD_M off
        in the direction nearest the heading (every ESCAPE_TURNS_DEG) that has the clearance
        and a leg there that leaves it (``_leg_clear``: "escape"); else here; or, if here
        lacks even the hull's own radius from the map, the last point flown through with
        the full clearance (backing out the way the vehicle came)."""
        full = self.problem(here, self.clearance).checker
        if self._heading is not None:
            lead = max(LEAD_M, self.scenario.guidance.acceptance_radius + 2.0)
            if not full.sphere_collides(here):
                for ahead in self._ahead(here, lead):
                    if full.is_state_valid(ahead) and not full.capsule_collides(here, ahead):
                        return ahead, "ahead"
            else:
                hx, hy = float(self._heading[0]), float(self._heading[1])
                for deg in ESCAPE_TURNS_DEG:
                    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
                    q = here + lead * np.array([c * hx - s * hy, s * hx + c * hy, 0.0])
                    if full.is_state_valid(q) and self._leg_clear(here, q, self.clearance):
                        return q, "escape"
        if self.problem(here, 0.0).is_state_valid(np.clip(here, self.bounds_min, self.bounds_max)):
            return here, "here"
        for q in reversed(self._trail[-BACK_OFF_PINGS:]):
            if full.is_state_valid(q):
                return q, "back"
        return here, "here"

    def _ahead(self, here: FloatArray, lead: float) -> list[FloatArray]:
        """``lead`` on along the leg flown (its end if nearer; if within the climb limit), then
        the heading: a hull turning onto a new leg keeps it, not one from here the other way."""
        d = np.zeros(3) if self._leg_end is None else self._leg_end - here
        n, h = float(np.linalg.norm(d)), math.hypot(d[0], d[1])
        ok = n > 1e-6 and abs(d[2]) <= math.tan(self.pitch_limit) * h
        out = [here + min(lead, n) / max(n, 1e-12) * d] if ok else []
        return [*out, here + lead * self._heading]

    def _replan(self, t: float, here: FloatArray, reason: str, cell: FloatArray | None) -> Decision:
        # The whole replan (set-up, RRT*, shortening) runs to one deadline, the budget from
        # here, with the collector held off (a full collection of the flight's heap could
        # take tens of ms of it).
        w0 = time.perf_counter()
        collecting = gc.isenabled()
        gc.disable()
        try:
            return self._replan_within(t, here, reason, cell, w0)
        finally:
            if collecting:
                gc.enable()

    def _replan_within(
        self, t: float, here: FloatArray, reason: str, cell: FloatArray | None, w0: float
    ) -> Decision:
        n = len(self.replans)
        rng = np.random.default_rng(
            np.random.SeedSequence(self.scenario.seed, spawn_key=(REPLAN_KEY, n))
        )
        # Close to a wall just seen, the start may lack the full clearance: then plan with
        # less, down to none (the hull's sphere still clear of every occupied cell).
        res, problem, used = None, None, self.clearance
        budget = self.config.replan_budget_s
        deadline = w0 + budget
        start, where = self._start(here)
        ladder = (self.clearance, 0.5 * self.clearance, 0.0)
        # A retry with the map unchanged grows the last attempt's tree on (all its edges are
        # still valid) from its start, if the way there is clear: the search accumulates over
        # the hover instead of restarting.
        warm, self._warm = self._warm, None
        tree = None
        if (
            warm is not None
            and reason == "retry after no path"
            and warm.version == self._map_version
            and self._leg_clear(here, warm.start, warm.clearance)
        ):
            start, where, tree, ladder = warm.start, warm.where, warm.tree, (warm.clearance,)
        for used in ladder:
            problem = self.problem(start, used)
            if problem.is_state_valid(problem.start):
                # The clock left after set-up, less a tenth kept for the shortening.
                left = deadline - time.perf_counter() - SIMPLIFY_SHARE * budget
                planner = dataclasses.replace(self._planner, time_budget_s=max(left, 1e-3))
                res = planner.build().solve(problem, rng=rng, tree=tree)
                break
        detail: dict[str, Any] = {
            "reason": reason,
            "blocking_cell": None if cell is None else [float(v) for v in cell],
            "clearance": used,
            "start": where,  # "ahead" | "ahead, turned here" | "escape" | "here" | "back"
            "grown_on": 0 if tree is None else len(tree.nodes),  # nodes of the last attempt
        }
        if res is None or res.status is not PlanStatus.EXACT_SOLUTION:
            self.failed_in_row += 1
            if res is not None and res.tree is not None and problem is not None:
                self._warm = _Attempt(problem.start, used, where, res.tree, self._map_version)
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
            path = shortcut(path, problem, deadline - FINISH_S)
        simplify_s = time.perf_counter() - w1
        # The way on turns back at the point ahead: turn here instead of 5 m nearer the cells
        # ahead, where a hairpin is flown wide (the hull turns on a ~2 m radius).
        hairpin = where == "ahead" and len(path) > 1
        hairpin = hairpin and turn_deg(here, path[0], path[1]) > HAIRPIN_DEG
        if hairpin and self._leg_clear(here, path[1], used):
            path, where = path[1:], "ahead, turned here"
            detail["start"] = where
        if where != "here" or tree is not None:  # fly from here to the start first
            path = np.vstack([here, path])
        wall = time.perf_counter() - w0
        self.failed_in_row = 0
        self._since_replan = 0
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
