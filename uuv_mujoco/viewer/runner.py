"""The simulation thread: it owns the ``Flight`` and paces it to the requested speed.

GUI callbacks never touch the physics; they only write requests (play, pause, step, reset,
speed, replan) into ``SimRunner``. The thread applies them between control steps and
publishes an immutable ``Snapshot`` that the render loop reads without blocking the sim.
No viser import here, so this module is unit-testable on its own.
"""

from __future__ import annotations

import dataclasses
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..mission.flight import Flight
from ..mission.log import INDEX, MissionLog
from ..mission.routing import RoutePlan, plan_route
from ..scenario import Route, Scenario
from .nav_track import NavTrack, live_track
from .perception_track import LivePerception, PerceptionView, live_perception

SPEED_MIN, SPEED_MAX = 0.1, 50.0
# At most this much wall time of simulation is caught up in one go, so a slow machine (or a
# replan) makes the sim fall behind instead of freezing the thread in a catch-up burst.
_MAX_LAG_S = 0.25


@dataclass(frozen=True)
class Snapshot:
    """What the render loop needs, consistent at one instant."""

    generation: int  # bumps on reset/replan: the render loop then clears trail and charts
    t: float
    pose: tuple[float, float, float, float, float, float]  # x, y, z (NED), phi, theta, psi
    u: float
    waypoint: int  # index into plan.waypoints[1:] of the active waypoint
    cross_track: float
    rows: int  # len(log)
    log: np.ndarray | None  # a view of the log rows written so far
    plan: RoutePlan | None
    status: str  # "paused", "running", "planning", "done", "time_limit", "diverged", "no plan"
    contacts: tuple[str, ...] = ()
    message: str = ""
    nav: NavTrack | None = None  # the navigation estimate (None: flown on the truth)
    perception: PerceptionView | None = None  # sonar, map, replans (None: no [perception])


@dataclass
class Requests:
    """Requested state written by GUI callbacks (under ``SimRunner.lock``)."""

    playing: bool = False
    speed: float = 1.0
    steps: int = 0  # single steps still to take
    reset: bool = False
    replan: dict | None = None  # {"seed", "controller", "planner", "goal"}; None keeps values


@dataclass
class RunnerStats:
    steps: int = 0
    sim_time_advanced: float = 0.0
    wall_time_running: float = 0.0
    errors: list[str] = field(default_factory=list)

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_advanced / self.wall_time_running if self.wall_time_running else 0.0


def scenario_with(
    scenario: Scenario,
    seed: int | None = None,
    controller: Literal["flc", "pd"] | None = None,
    planner: str | None = None,  # "rrt" | "rrt_star" | "ompl:<Name>"
    goal: np.ndarray | None = None,
) -> Scenario:
    """A copy of ``scenario`` with the viewer's overrides (a moved goal keeps the route kind)."""
    sc = scenario.with_overrides(seed=seed, controller=controller)
    if planner is not None and planner != sc.planner.algorithm:
        sc = dataclasses.replace(sc, planner=dataclasses.replace(sc.planner, algorithm=planner))
    if goal is not None:
        goal = np.asarray(goal, dtype=float)
        r = sc.route
        if r.waypoints is None:
            route = Route(start=r.start, goal=goal)
        else:  # a fixed route: the last waypoint moves
            wps = np.array(r.waypoints)
            wps[-1] = goal
            route = Route(start=wps[0], goal=wps[-1], waypoints=wps)
        sc = dataclasses.replace(sc, route=route)
    return sc


def goal_problem(scenario: Scenario, goal: np.ndarray) -> str | None:
    """Why ``goal`` cannot be a goal (outside the workspace, in an obstacle), or None."""
    ws = scenario.workspace
    g = np.asarray(goal, dtype=float)
    if np.any(g < ws.bounds_min) or np.any(g > ws.bounds_max):
        return "goal outside the workspace"
    return scenario.planning_problem().explain_invalid_state(g)


class SimRunner:
    """Runs one flight at a time in a daemon thread; thread-safe requests in, snapshots out."""

    def __init__(self, scenario: Scenario, speed: float = 1.0, playing: bool = False):
        self.base_scenario = scenario
        self.scenario = scenario
        self.lock = threading.Lock()
        self.req = Requests(playing=playing, speed=float(np.clip(speed, SPEED_MIN, SPEED_MAX)))
        self.stats = RunnerStats()
        self.flight: Flight | None = None
        self.plan: RoutePlan | None = None
        self._generation = 0
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._message = ""
        self._planning = False
        self._nav: tuple[object, NavTrack | None] = (None, None)  # (NavigationLoop, track)
        self._perception: tuple[object, LivePerception | None] = (None, None)  # (loop, copier)
        self._replan_now(self.scenario)  # the first plan is ready before the GUI appears
        self.snapshot = self._make_snapshot()

    # ---- requests (any thread) ---------------------------------------------------------
    def set_playing(self, playing: bool) -> None:
        with self.lock:
            self.req.playing = playing
        self._wake.set()

    def toggle_playing(self) -> bool:
        with self.lock:
            self.req.playing = not self.req.playing
            playing = self.req.playing
        self._wake.set()
        return playing

    def set_speed(self, speed: float) -> None:
        with self.lock:
            self.req.speed = float(np.clip(speed, SPEED_MIN, SPEED_MAX))

    @property
    def speed(self) -> float:
        return self.req.speed

    def request_step(self, n: int = 1) -> None:
        with self.lock:
            self.req.playing = False
            self.req.steps += n
        self._wake.set()

    def request_reset(self) -> None:
        with self.lock:
            self.req.reset = True
        self._wake.set()

    def request_replan(self, **overrides: object) -> None:
        """Replan and restart with ``seed``/``controller``/``planner``/``goal`` overrides."""
        with self.lock:
            merged = dict(self.req.replan or {})
            merged.update({k: v for k, v in overrides.items() if v is not None})
            self.req.replan = merged
        self._wake.set()

    @property
    def playing(self) -> bool:
        return self.req.playing

    # ---- thread -------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="uuv-sim", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        last = time.perf_counter()
        sim_budget = 0.0  # sim seconds owed to the wall clock
        while not self._stop.is_set():
            try:
                with self.lock:
                    req = self.req
                    replan, req.replan = req.replan, None
                    reset, req.reset = req.reset, False
                    steps, req.steps = req.steps, 0
                    playing, speed = req.playing, req.speed
                if replan is not None:
                    self._do_replan(replan)
                    last, sim_budget = time.perf_counter(), 0.0
                elif reset and self.flight is not None:
                    self.flight.reset()
                    self._generation += 1
                    self._message = ""
                    sim_budget = 0.0
                now = time.perf_counter()
                wall = now - last
                last = now
                flight = self.flight
                if flight is not None and not flight.finished:
                    for _ in range(steps):
                        if not flight.step():
                            break
                    if playing:
                        sim_budget = min(sim_budget + wall * speed, _MAX_LAG_S * speed)
                        t0, k = flight.sim.time, 0
                        while sim_budget >= flight.dt and flight.step():
                            sim_budget -= flight.dt
                            k += 1
                        self.stats.steps += k
                        self.stats.sim_time_advanced += flight.sim.time - t0
                        self.stats.wall_time_running += wall
                    else:
                        sim_budget = 0.0
                self.snapshot = self._make_snapshot()
                if playing and flight is not None and not flight.finished:
                    # Pace in small slices so the render loop sees smooth progress.
                    time.sleep(0.004)
                else:
                    self._wake.wait(0.05)
                    self._wake.clear()
            except Exception:  # never let one bad request kill the thread
                self.stats.errors.append(traceback.format_exc())
                self._message = "internal error (see server log)"
                traceback.print_exc()
                with self.lock:
                    self.req.playing = False
                time.sleep(0.05)

    def _do_replan(self, overrides: dict) -> None:
        cur = self.scenario
        try:
            goal = overrides.get("goal")
            if goal is not None:
                why = goal_problem(cur, np.asarray(goal, dtype=float))
                if why is not None:
                    self._message = f"goal not moved: {why}"
                    goal = None
            sc = scenario_with(
                cur,
                seed=overrides.get("seed"),
                controller=overrides.get("controller"),
                planner=overrides.get("planner"),
                goal=goal,
            )
        except ValueError as exc:
            self._message = str(exc)
            return
        self._planning = True
        self.snapshot = self._make_snapshot()
        try:
            self._replan_now(sc)
        finally:
            self._planning = False

    def _replan_now(self, sc: Scenario) -> None:
        plan = plan_route(sc, sc.seed)
        ok = plan.status.name == "EXACT_SOLUTION"
        flight = Flight(sc, plan) if ok else None
        self.scenario, self.plan, self.flight = sc, plan, flight
        self._generation += 1
        if not ok:
            self._message = f"no plan: {plan.status.name}"
        elif not self._message.startswith("goal not moved"):
            self._message = ""

    def _make_snapshot(self) -> Snapshot:
        f = self.flight
        if f is None:
            s = self.scenario.route.start
            return Snapshot(
                self._generation, 0.0, (s[0], s[1], s[2], 0.0, 0.0, 0.0), 0.0, 0, 0.0, 0,
                None, self.plan, "planning" if self._planning else "no plan",
                message=self._message,
            )  # fmt: skip
        st = f.sim.state()
        log: MissionLog = f.log
        n = log.n
        if n:
            row = log.data[n - 1]
            wp, xte = int(row[INDEX["waypoint"]]), float(row[INDEX["cross_track"]])
        else:
            wp, xte = 0, 0.0
        contacts = tuple(e.detail.get("geom", "?") for e in f.events if e.kind == "contact")
        if self._planning:
            status = "planning"
        elif f.finished:
            status = f.outcome or "done"
        else:
            status = "running" if self.req.playing else "paused"
        if self._nav[0] is not f.nav:  # a new flight or a reset: a new NavigationLoop
            self._nav = (f.nav, live_track(f))
        if self._perception[0] is not f.perception:  # a new flight or a reset: a new loop
            self._perception = (f.perception, live_perception(f))
        copier = self._perception[1]
        return Snapshot(
            self._generation, st.t, (st.x, st.y, st.z, st.phi, st.theta, st.psi), st.u,
            wp, xte, n, log.data, self.plan, status, contacts, self._message, self._nav[1],
            None if copier is None else copier.view(f),  # copied here, on the sim thread
        )  # fmt: skip
