"""A closed-loop batch of missions: K scenarios planned, then flown together on one WarpBatch.

Every world is a ``Flight`` (the same guidance, controllers, surge loop, waypoint events,
endings and log as ``run_mission``) whose simulator is a stand-in for one row of the batch:
each control step, every flight still flying runs ``Flight.step`` on its row's state and
leaves its controls and the water it meets; then the batch steps all worlds one control
period at once. So the per-world logic is ``Flight.step`` itself, not a copy of it.

Contacts are not checked: the batch runs on the bare vehicle scene with MuJoCo's constraint
pipeline off (the K scenarios may have different obstacles, and one MJWarp model holds one
scene), so no ``contact`` event is ever logged. The clearance verdict still sees a hull that
reaches into an obstacle, from the logged positions and the scenario's geometry.

Needs the ``gpu`` extra (through ``WarpBatch``); ``device="cpu"`` works without a GPU.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from planning import PlanStatus

from ..scenario import Scenario
from ..vehicle.simulator import MAX_SPEED, Simulator, VehicleState
from ..vehicle.warp_batch import WarpBatch
from . import metrics
from .flight import Flight
from .result import MissionEvent, MissionResult
from .routing import RoutePlan, plan_route

ProgressFn = Callable[[float, float], None]


class _WorldSim:
    """What ``Flight`` asks of its ``Simulator``, for one world: it records, the batch steps."""

    def __init__(self, sim: Simulator) -> None:
        self.ctrl_range, self.params = sim.ctrl_range, sim.params
        self.substep_contacts: list[tuple[float, int, int]] = []  # never filled (see above)
        self.time = 0.0
        self.now: VehicleState | None = None
        self.position, self.theta, self.psi = np.zeros(3), 0.0, 0.0  # as reset sets them
        self.body_velocity = np.zeros(6)
        self.current = (0.0, 0.0, 0.0)
        self.controls = np.zeros(3)

    def reset(
        self,
        position_ned: Sequence[float],
        theta: float = 0.0,
        psi: float = 0.0,
        phi: float = 0.0,
        body_velocity: Sequence[float] | None = None,
    ) -> None:
        if phi != 0.0:
            raise ValueError("the batch starts every world at phi = 0, as Flight does")
        self.position = np.asarray(position_ned, dtype=float)
        self.theta, self.psi = float(theta), float(psi)
        if body_velocity is not None:
            self.body_velocity = np.asarray(body_velocity, dtype=float)
        self.controls[:] = 0.0

    def set_current(self, current_ned: Sequence[float]) -> None:
        self.current = (float(current_ned[0]), float(current_ned[1]), float(current_ned[2]))

    def state(self) -> VehicleState:
        assert self.now is not None, "the batch sets every world's state before its step"
        return self.now

    def step(self, tau1: float, tau5: float, tau6: float) -> None:
        self.controls[:] = (tau1, tau5, tau6)


def check_scenarios(scenarios: Sequence[Scenario]) -> list[Scenario]:
    """The scenarios as a list; a ValueError naming ``scenarios`` for what one batch cannot fly."""
    scs = list(scenarios)
    if not scs:
        raise ValueError("scenarios: empty; give at least one scenario to fly")
    for i, sc in enumerate(scs):
        if not isinstance(sc, Scenario):
            raise ValueError(f"scenarios[{i}]: not a Scenario ({type(sc).__name__})")
    config, dt = scs[0].vehicle_config(), scs[0].timing.control_dt
    for i, sc in enumerate(scs):
        if sc.vehicle_config() != config:
            raise ValueError(
                f"scenarios[{i}] ({sc.label}): its vehicle model {sc.vehicle_config()} differs "
                f"from scenarios[0]'s {config}; one batch holds one vehicle model"
            )
        if sc.timing.control_dt != dt:
            raise ValueError(
                f"scenarios[{i}] ({sc.label}): control_dt {sc.timing.control_dt} differs from "
                f"scenarios[0]'s {dt}; the batch steps every world one control period at once"
            )
        if sc.sensors is not None:
            raise ValueError(
                f"scenarios[{i}] ({sc.label}): has [sensors]; the batch flies on the truth only"
            )
    return scs


def run_missions_warp(
    scenarios: Sequence[Scenario],
    device: str = "cpu",
    plans: Sequence[RoutePlan | None] | None = None,
    progress: ProgressFn | None = None,
) -> list[MissionResult]:
    """Plan each scenario (unless ``plans`` gives its plan) and fly all of them in one batch.

    Returns one ``MissionResult`` per scenario, in order, as ``run_mission`` builds it (log,
    events, metrics; ``metrics["ending"]`` is the outcome); ``wall_time_s`` is the whole
    batch's. A scenario without a plan is not flown, as in ``run_mission``.
    """
    wall0 = time.perf_counter()
    scs = check_scenarios(scenarios)
    if plans is not None and len(plans) != len(scs):
        raise ValueError(f"plans: {len(plans)} plans for {len(scs)} scenarios")
    got = [None] * len(scs) if plans is None else list(plans)
    routes = [p if p is not None else plan_route(sc) for sc, p in zip(scs, got, strict=True)]
    flown = [i for i, p in enumerate(routes) if p.status is PlanStatus.EXACT_SOLUTION]
    flights = [Flight(scs[i], routes[i]) for i in flown]
    if flights:
        _fly(flights, device, progress)
    wall = time.perf_counter() - wall0
    out: list[MissionResult] = []
    for i, (sc, plan) in enumerate(zip(scs, routes, strict=True)):
        if i not in flown:
            m = metrics.empty_metrics(f"no plan: {plan.status.name}")
            m["hit_time_cap"] = plan.hit_time_cap
            m["wall_time_s"] = wall
            out.append(MissionResult(sc, sc.seed, plan, None, [], m))
            continue
        f = flights[flown.index(i)]
        m = metrics.mission_metrics(sc, plan, f.log, f.events, f.ctrl_limits, f.clearance_radius)
        m["wall_time_s"] = wall
        out.append(MissionResult(sc, sc.seed, plan, f.log, f.events, m, f.geom_names))
    return out


def _fly(flights: list[Flight], device: str, progress: ProgressFn | None) -> None:
    """Fly the flights together; each ends as its Flight decides (or diverges in the batch)."""
    sc0 = flights[0].scenario
    config = sc0.vehicle_config()
    batch = WarpBatch(config, len(flights), device, sc0.timing.control_dt, contacts=False)
    worlds = []
    for f in flights:  # Flight built its C simulator; from here it flies a row of the batch
        w = _WorldSim(f.sim)
        f.sim = w  # type: ignore[assignment]
        f.reset()
        worlds.append(w)
    batch.reset(
        position_ned=np.array([w.position for w in worlds]),
        theta=np.array([w.theta for w in worlds]),
        psi=np.array([w.psi for w in worlds]),
        body_velocity=np.array([w.body_velocity for w in worlds]),
    )
    n = len(flights)
    controls, currents = np.zeros((n, 3)), np.array([w.current for w in worlds])
    dt_physics, n_sub = config.physics_dt, batch.n_substeps
    limit = max(f.scenario.timing.time_limit for f in flights)
    every = max(1, int(1.0 / batch.control_dt))
    t, k, active = 0.0, 0, list(range(n))
    while active:
        states = batch.states()
        still = []
        for i in active:
            w = worlds[i]
            w.now = VehicleState(t, *(float(v) for v in states[i, 1:]))
            if flights[i].step():
                still.append(i)
                controls[i] = w.controls
            else:
                controls[i] = 0.0  # an ended world drifts at rest; nobody reads it again
            currents[i] = w.current
        active = still
        if not active:
            break
        batch.set_current(currents)
        batch.step(controls)
        for _ in range(n_sub):  # mj_step's clock: time += timestep, in float64
            t += dt_physics
        for w in worlds:
            w.time = t
        active = _drop_diverged(batch, flights, active, t)
        controls[[i for i in still if i not in active]] = 0.0
        k += 1
        if progress is not None and k % every == 0:
            progress(t, limit)
    if progress is not None:
        progress(t, limit)


def _drop_diverged(
    batch: WarpBatch, flights: list[Flight], active: list[int], t: float
) -> list[int]:
    """Simulator.step's checks on the stepped worlds: non-finite, or beyond MAX_SPEED."""
    qpos, qvel = batch.qpos, batch.qvel
    finite = np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
    fast = ~(np.abs(qvel) < MAX_SPEED).all(axis=1)
    keep = []
    for i in active:
        if finite[i] and not fast[i]:
            keep.append(i)
            continue
        why = "non-finite state" if not finite[i] else f"a velocity beyond {MAX_SPEED:g}"
        cfg = batch.config
        msg = (
            f"simulation diverged at t = {t:.3f} s: {why} "
            f"(physics dt {cfg.physics_dt}, integrator {cfg.integrator}, MJWarp float32)"
        )
        flights[i].events.append(MissionEvent(t, "diverged", {"message": msg}))
        flights[i]._finish(t, "diverged")
    return keep
