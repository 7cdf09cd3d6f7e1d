"""The mission: scenario -> plan -> LOS guidance -> controllers -> MuJoCo -> log.

The loop reads the state in the paper's frame, asks LOS for psi_d and theta_d, gets tau5
and tau6 from the FLC or PD and tau1 from the surge loop, then steps the simulator for
one control period. It stops at the final waypoint, at the time limit, or on divergence.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from control.allocation import Allocation
from planning import PlanStatus, path_length

from ..currents import ConstantCurrent
from ..errors import UserInputError
from ..perception.config import PerceptionConfig
from ..perception.replanning import PerceptionLoop
from ..scenario import Scenario
from ..scenario.scene import compose_spec
from ..vehicle.model import hull_bounding_radius
from ..vehicle.remus_simulator import RemusSimulator, load_remus_spec
from ..vehicle.simulator import SimulationDivergedError, Simulator, VehicleState
from . import metrics
from .log import COLUMNS, FIN_COLUMNS, INDEX, MissionLog
from .navigation_loop import NavigationLoop
from .result import MissionEvent, MissionResult
from .routing import RoutePlan, plan_route

ProgressFn = Callable[[float, float], None]


def run_mission(
    scenario: Scenario,
    seed: int | None = None,
    progress: ProgressFn | None = None,
    plan: RoutePlan | None = None,
) -> MissionResult:
    """Plan (unless ``plan`` is given) and fly ``scenario``; never raises on a failed mission.

    ``seed`` overrides the scenario's seed the way ``--seed`` does (every seeded part follows).
    """
    wall0 = time.perf_counter()
    if seed is not None and seed != scenario.seed and scenario.document is not None:
        scenario = scenario.with_overrides(seed=seed)
    seed = scenario.seed if seed is None else seed
    plan = plan if plan is not None else plan_route(scenario, seed)
    if plan.status is not PlanStatus.EXACT_SOLUTION:
        m = metrics.empty_metrics(f"no plan: {plan.status.name}")
        m["hit_time_cap"] = plan.hit_time_cap
        m["wall_time_s"] = time.perf_counter() - wall0
        return MissionResult(scenario, seed, plan, None, [], m)
    flight = Flight(scenario, plan)
    flight.fly(progress)
    result = flight_result(flight, seed)
    result.metrics["wall_time_s"] = time.perf_counter() - wall0
    return result


def flight_result(flight: Flight, seed: int) -> MissionResult:
    """A flown flight's result as ``run_mission`` returns it, but for ``wall_time_s`` (the
    caller's); ``batch_flights.run_missions`` builds its results with it too."""
    scenario, plan, events = flight.scenario, flight.plan, flight.events
    if flight.perception is not None:  # the route flown, replans and all
        plan = flight.flown_plan()
    m = metrics.mission_metrics(
        scenario, plan, flight.log, events, flight.ctrl_limits, flight.clearance_radius
    )
    if flight.perception is not None:
        m |= _perception_metrics(flight, scenario, m)
    if flight._surge_limits is not None and m["control_steps"]:  # on fins
        n = m["control_steps"]
        m["fin_saturation_fraction_pitch"] = flight.fin_saturated[0] / n
        m["fin_saturation_fraction_yaw"] = flight.fin_saturated[1] / n
    nav = flight.nav
    if nav is not None and nav.source != "truth":
        d = flight.log.data
        m["navigation"] = nav.metrics(d[:, [INDEX["x"], INDEX["y"], INDEX["z"]]])
    result = MissionResult(scenario, seed, plan, flight.log, events, m, flight.geom_names)
    if flight.perception is not None:
        result.perception_map = flight.perception.grid.to_npz_fields()
    if nav is not None:
        result.sensors = nav.suite.records()
        result.navigation = nav.log if nav.source != "truth" else None
    return result


def _perception_metrics(flight: Flight, scenario: Scenario, m: dict) -> dict:
    """The ``perception`` block, and the verdict of a flight that found no path."""
    assert flight.perception is not None
    out: dict = {"perception": flight.perception.metrics()}
    if flight.outcome == "no_path":
        out |= {"success": False, "failure": "no path after replanning", "ending": "no_path"}
    # The same scenario and seed with the whole field known: the length it flies.
    known = run_mission(dataclasses.replace(scenario, perception=PerceptionConfig()))
    flown = known.metrics.get("path_length_flown")
    if known.success and flown and out.get("success", m["success"]):
        out["perception"]["path_length_ratio_to_known"] = m["path_length_flown"] / flown
    return out


class Flight:
    """One flight of a planned route; the viewer drives it step by step."""

    def __init__(self, scenario: Scenario, plan: RoutePlan):
        self.scenario = scenario
        self.plan = plan
        sc = scenario
        remus = sc.vehicle.model == "remus100"
        spec = compose_spec(sc, spec=load_remus_spec() if remus else None)
        make = RemusSimulator if remus else Simulator
        try:
            self.sim = make(sc.vehicle_config(), sc.timing.control_dt, spec=spec)
        except ValueError as exc:  # MuJoCo's compiler on what the scenario put in the scene
            msg = " ".join(str(exc).split())
            raise UserInputError(f"{sc.label}: MuJoCo cannot build the scene: {msg}") from None
        self.dt = sc.timing.control_dt
        self.ctrl_limits = tuple(float(x) for x in self.sim.ctrl_range[:, 1])
        self.waypoints = np.asarray(plan.waypoints[1:], dtype=float)
        model = self.sim.model
        # Everything static that collides is an obstacle to the hull, the seabed included.
        self.geom_names = {
            i: model.geom(i).name or f"geom {i}"
            for i in range(model.ngeom)
            if model.geom_bodyid[i] == 0 and (model.geom_contype[i] or model.geom_conaffinity[i])
        }
        self.obstacle_geoms = set(self.geom_names)
        self.clearance_radius = hull_bounding_radius(model)
        # The workspace is left once the whole hull is outside it (centre beyond the box
        # grown by the hull's bounding radius).
        ws = sc.workspace
        self._box_lo = tuple(float(v) - self.clearance_radius for v in ws.bounds_min)
        self._box_hi = tuple(float(v) + self.clearance_radius for v in ws.bounds_max)
        n_max = math.ceil(sc.timing.time_limit / self.dt) + 1
        self.log = MissionLog(n_max + 1, COLUMNS + FIN_COLUMNS if remus else COLUMNS)
        self.n_max = n_max
        self.reset()

    def reset(self) -> None:
        sc = self.scenario
        self.waypoints = np.asarray(self.plan.waypoints[1:], dtype=float)  # replans change it
        init = sc.vehicle.initial
        start = np.asarray(sc.initial_position(), dtype=float)
        psi = init.psi
        if psi is None:  # head for the first waypoint
            d = self.waypoints[0] - start
            psi = math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 1e-9 else 0.0
        self.sim.reset(start, theta=init.theta, psi=psi, body_velocity=(init.u, 0, 0, 0, 0, 0))
        self.guidance = sc.guidance.build(self.waypoints, start, self.dt)
        self.current = sc.current_model()
        self._steady = isinstance(self.current, ConstantCurrent)
        self._water = tuple(float(v) for v in self.current.velocity(0.0, start))
        self.sim.set_current(self._water)
        self.pitch_ctrl, self.yaw_ctrl = sc.controller.build()
        lo, hi = self.sim.ctrl_range[0]
        # On fins the surge force range follows the speed (the rpm limit): set every step.
        self._surge_limits = getattr(self.sim, "surge_limits", None)
        if self._surge_limits is not None:
            self.surge = sc.surge.build(**self.sim.surge_plant())
        else:
            self.surge = sc.surge.build(
                tau_min=float(lo),
                tau_max=float(hi),
                xu=self.sim.params.damping_linear[0],
                xuu=self.sim.params.damping_quadratic[0],
            )
        self.log.n = 0
        self.fin_saturated = [0, 0]  # steps with the pitch, yaw moment beyond the fins
        # With [sensors]: the sensors sample the truth, and with a navigation source other
        # than "truth" guidance and control read the filter's estimate.
        self.nav = None if sc.sensors is None else NavigationLoop(sc, self.sim, self.n_max + 1)
        self._on_truth = self.nav is None or self.nav.source == "truth"
        self.events: list[MissionEvent] = []
        self.reached = 0
        self._miss2 = math.inf  # closest approach to the active waypoint so far, squared
        self._wps = [tuple(map(float, w)) for w in self.waypoints]
        self.finished = False
        self.outcome: str | None = None
        self._contact_pairs: set[tuple[int, int]] = set()
        # With [perception] map = "unknown" | "partial": the sonar, the map and replanning.
        self._wp_offset = 0  # waypoints reached before the route now flown
        self._no_path = False
        self.perception = PerceptionLoop(sc, self.sim) if sc.perception.active else None

    def step(self) -> bool:
        """One control step; False once the flight has ended (its last state logged too)."""
        if self.finished:
            return False
        sim, dt = self.sim, self.dt
        s = sim.state()  # the truth: workspace, clearance, contacts and the log
        e = s  # what the autopilot knows
        if self.nav is not None:
            e = self.nav.estimate(s)
            if self._on_truth:
                e = s
        lo, hi = self._box_lo, self._box_hi
        inside = lo[0] <= s.x <= hi[0] and lo[1] <= s.y <= hi[1] and lo[2] <= s.z <= hi[2]
        if inside and self.reached < len(self.waypoints):
            wx, wy, wz = self._wps[self.reached]
            d2 = (s.x - wx) * (s.x - wx) + (s.y - wy) * (s.y - wy) + (s.z - wz) * (s.z - wz)
            if d2 < self._miss2:
                self._miss2 = d2
        if self.perception is not None and inside and self.perception.due(self.log.n):
            self._perceive(s, e)
        cmd = self.guidance.update((e.x, e.y, e.z))
        wi = cmd.waypoint_index + self._wp_offset
        ending = None
        if not inside:
            ending = "left_workspace"
        else:
            if wi > self.reached or cmd.done:
                self._passed(s, len(self.waypoints) if cmd.done else wi)
            if cmd.done:
                ending = "done"
            elif self._no_path:
                ending = "no_path"
            elif self.log.n >= self.n_max:
                ending = "time_limit"
        if ending is None and not self._steady:  # the water the hull meets now
            v = self.current.velocity(s.t, (s.x, s.y, s.z))
            self._water = (float(v[0]), float(v[1]), float(v[2]))
            sim.set_current(self._water)
        cn, ce, cd = self._water
        ct = math.cos(e.theta)  # e is s on the truth
        tau6 = self.yaw_ctrl(cmd.psi_d - e.psi, -e.r / ct)
        tau5 = self.pitch_ctrl(cmd.theta_d - e.theta, -e.q)
        if self._surge_limits is not None:  # anti-windup against the allocation's limit
            self.surge.tau_min, self.surge.tau_max = self._surge_limits(e.u)
        tau1 = self.surge.update(e.u, dt)
        row = (s.t, s.x, s.y, s.z, s.theta, s.psi, s.u, s.v, s.w, s.q, s.r, tau1, tau5, tau6,
               s.phi, s.p, cmd.psi_d, cmd.theta_d, wi, cmd.cross_track_error,
               cmd.cross_track_horizontal, cmd.cross_track_vertical, cn, ce, cd)  # fmt: skip
        if self._surge_limits is None:
            self.log.append(row)
        else:  # on fins: the actuators' actual states now, the commands once allocated
            self.log.append((*row, math.nan, math.nan, math.nan, *sim.actuators()))
            if ending is not None:  # no step follows: what it would have commanded
                self._log_commands(sim.allocate(tau1, tau5, tau6))
        if ending == "left_workspace":
            return self._left_workspace(s.t, (s.x, s.y, s.z))
        if ending is not None:  # the final state is logged: the verdict's clearance sees it
            return self._finish(s.t, ending)
        try:
            sim.step(tau1, tau5, tau6)
        except SimulationDivergedError as exc:
            self.events.append(MissionEvent(sim.time, "diverged", {"message": str(exc)}))
            return self._finish(sim.time, "diverged")
        if sim.substep_contacts:
            self._record_contacts(sim.substep_contacts)
        if self._surge_limits is not None:  # on fins: ILOS/ALOS anti-windup
            self._log_commands(sim.last_allocation)
            sat = sim.last_allocation.saturated
            self.guidance.hold(sat[2], sat[1])
            self.fin_saturated[0] += sat[1] != 0
            self.fin_saturated[1] += sat[2] != 0
        return True

    def _log_commands(self, a: Allocation) -> None:
        self.log.set_last(len(COLUMNS), (*a.fins, a.rpm))

    def _perceive(self, s: VehicleState, e: VehicleState) -> None:
        """A sonar ping; a blocked route is replanned (perception/replanning.py)."""
        assert self.perception is not None
        d = self.perception.update(s.t, s, e, self.waypoints[self.reached :])
        if d is None:  # the speed governor's set-point (the cruise speed with it off)
            self.surge.u_d = min(self.scenario.surge.cruise_speed, self.perception.speed_limit)
            return
        self.events.append(MissionEvent(s.t, "replan", d.detail))
        if d.kind == "fail":
            self._no_path = True
        elif d.kind == "hover":  # stop and look again at the next ping
            self.surge.u_d = 0.0
        else:
            assert d.waypoints is not None
            self.surge.u_d = min(self.scenario.surge.cruise_speed, self.perception.speed_limit)
            self._wp_offset = self.reached
            self.waypoints = np.vstack([self.waypoints[: self.reached], d.waypoints])
            self._wps = [tuple(map(float, w)) for w in self.waypoints]
            here = np.array([e.x, e.y, e.z])
            self._miss2 = math.dist((s.x, s.y, s.z), self._wps[self.reached]) ** 2
            self.guidance = self.scenario.guidance.build(d.waypoints, here, self.dt)

    def flown_plan(self) -> RoutePlan:
        """The plan with the route as flown: the waypoints of every replan, in order."""
        wps = np.vstack([self.plan.waypoints[:1], self.waypoints])
        return dataclasses.replace(self.plan, waypoints=wps, cost=path_length(wps))

    def _passed(self, s: VehicleState, new_index: int) -> None:
        """Waypoints reached..new_index-1 were switched past at this step."""
        here = (s.x, s.y, s.z)
        for i in range(self.reached, new_index):
            miss = math.sqrt(self._miss2) if i == self.reached else math.dist(here, self._wps[i])
            self.events.append(MissionEvent(s.t, "waypoint", {"index": i, "miss_distance": miss}))
        self.reached = new_index
        if new_index < len(self.waypoints):
            self._miss2 = math.dist(here, self._wps[new_index]) ** 2

    def _left_workspace(self, t: float, p: tuple[float, float, float]) -> bool:
        ws = self.scenario.workspace
        names = ("x", "y", "depth")
        axis = next(i for i in range(3) if not self._box_lo[i] <= p[i] <= self._box_hi[i])
        lo, hi = float(ws.bounds_min[axis]), float(ws.bounds_max[axis])
        message = (
            f"{names[axis]} = {p[axis]:.2f} m, more than the hull's bounding radius "
            f"{self.clearance_radius:.3f} m outside [{lo:g}, {hi:g}]"
        )
        self.events.append(MissionEvent(t, "left_workspace", {"message": message}))
        self.finished = True
        self.outcome = "left_workspace"
        return False

    def _record_contacts(self, contacts: list[tuple[float, int, int]]) -> None:
        for t, g1, g2 in contacts:
            other = g1 if g1 in self.obstacle_geoms else g2
            if other not in self.obstacle_geoms or (g1, g2) in self._contact_pairs:
                continue
            self._contact_pairs.add((g1, g2))
            self.events.append(MissionEvent(t, "contact", {"geom": self.geom_names[other]}))

    def _finish(self, t: float, outcome: str) -> bool:
        self.finished = True
        self.outcome = outcome
        self.events.append(MissionEvent(t, outcome))
        return False

    def fly(self, progress: ProgressFn | None = None) -> list[MissionEvent]:
        limit = self.scenario.timing.time_limit
        every = max(1, int(1.0 / self.dt))
        step = self.step
        k = 0
        while step():
            k += 1
            if progress is not None and k % every == 0:
                progress(self.sim.time, limit)
        if progress is not None:
            progress(self.sim.time, limit)
        return self.events
