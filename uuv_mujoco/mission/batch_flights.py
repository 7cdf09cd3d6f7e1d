"""Missions flown in lockstep: K scenarios planned one by one, then flown on one BatchSimulator.

Every mission is a ``Flight`` built as ``run_mission`` builds it (its own C simulator, scene,
sensors, perception), so its per-step logic is ``Flight.step`` itself. Only the physics
moves: the flight's simulator is swapped for a stand-in whose ``step`` just records the
controls; then one ``BatchSimulator.step`` advances every live vehicle (a thread pool, each
vehicle bit-identical to ``Simulator.step``), and the contacts and divergences it reports are
handed back to each flight exactly where ``Flight.step`` would have handled them. So every
mission's log, events, metrics (but ``wall_time_s``), plan, sensors and map equal
``run_mission(scenario, seed)``'s.

Missions ``batch_fast.takes`` (truth navigation, no perception, a constant current, the uuv)
skip ``Flight.step``: ``batch_fast.fly_fast`` flies them with the compiled autopilot and the
log as arrays, to the same bits.

What one batch cannot take is flown anyway, never refused: a mission on the ``python``
hydrodynamics backend (one global callback serialises it) flies alone with ``Flight.fly``;
missions with different ``timing.control_dt`` fly in one batch per control period.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from planning import PlanStatus

from ..errors import UserInputError
from ..scenario import Scenario
from ..vehicle.batch import BatchSimulator
from ..vehicle.simulator import Simulator
from . import metrics
from .batch_fast import fly_fast, takes
from .flight import Flight, flight_result
from .result import MissionEvent, MissionResult
from .routing import RoutePlan, plan_key, plan_route

ProgressFn = Callable[[float, float], None]


class _DeferredSim:
    """A flight's ``Simulator`` whose ``step`` only records the controls: the batch steps."""

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        self.controls = (0.0, 0.0, 0.0)
        self.state, self.set_current = sim.state, sim.set_current  # hot: no __getattr__
        # Empty while Flight.step looks at it; the batch's contacts are recorded afterwards.
        self.substep_contacts: list[tuple[float, int, int]] = []

    def __getattr__(self, name: str) -> Any:  # state, set_current, time, model, data, ...
        return getattr(self.sim, name)

    @property
    def time(self) -> float:
        return self.sim.data.time

    def step(self, tau1: float, tau5: float, tau6: float) -> None:
        self.controls = (tau1, tau5, tau6)


def _check(scenarios: Sequence[Scenario], seeds: Sequence[int | None] | None) -> list:
    scs = list(scenarios)
    for i, sc in enumerate(scs):
        if not isinstance(sc, Scenario):
            raise ValueError(f"scenarios[{i}]: expected a Scenario, got {type(sc).__name__}")
        if sc.vehicle.model != "uuv":  # the BatchSimulator is the uuv's
            raise UserInputError(
                f"{sc.label}: vehicle.model: the batched flights fly the uuv only, not "
                f"{sc.vehicle.model!r} (fly it alone: uuv-sim run)"
            )
    if seeds is None:
        return [None] * len(scs)
    got = list(seeds)
    if len(got) != len(scs):
        raise ValueError(f"seeds: {len(got)} seeds for {len(scs)} scenarios")
    for i, s in enumerate(got):
        if s is not None and (isinstance(s, bool) or not isinstance(s, int | np.integer)):
            raise ValueError(f"seeds[{i}]: expected an int or None, got {s!r}")
    return [None if s is None else int(s) for s in got]


def run_missions(
    scenarios: Sequence[Scenario],
    seeds: Sequence[int | None] | None = None,
    nthread: int | None = None,
    progress: ProgressFn | None = None,
    plans: Sequence[RoutePlan | None] | None = None,
) -> list[MissionResult]:
    """``[run_mission(sc, seed, plan=plan) for ...]`` over ``scenarios``, ``seeds`` and
    ``plans`` (each None by default: the scenario's seed, a new plan), flown together.

    Planning is sequential, once per distinct ``plan_key``; the flights share one
    ``BatchSimulator`` (``nthread`` threads, the caller's included; default one per CPU, at
    most one per flight).
    ``progress(t, limit)`` follows the batch's clock against the longest time limit.
    ``wall_time_s`` of a mission: its own planning and scoring plus an equal share of the
    batch's flying time.
    """
    got = _check(scenarios, seeds)
    given = [None] * len(got) if plans is None else list(plans)
    if len(given) != len(got):
        raise ValueError(f"plans: {len(given)} plans for {len(got)} scenarios")
    scs, routes, plan_s = [], [], []
    planned: dict[str, RoutePlan] = {}  # plan_key -> the plan, planned once per batch
    for sc, seed, plan in zip(scenarios, got, given, strict=True):
        t0 = time.perf_counter()
        if seed is not None and seed != sc.seed and sc.document is not None:
            sc = sc.with_overrides(seed=seed)  # as run_mission does
        seed = sc.seed if seed is None else seed
        scs.append((sc, seed))
        routes.append(plan if plan is not None else _shared_plan(sc, seed, planned))
        plan_s.append(time.perf_counter() - t0)
    flights: dict[int, Flight] = {}
    build_s = [0.0] * len(scs)
    for i, ((sc, _), plan) in enumerate(zip(scs, routes, strict=True)):
        if plan.status is PlanStatus.EXACT_SOLUTION:
            t0 = time.perf_counter()
            flights[i] = Flight(sc, plan)
            build_s[i] = time.perf_counter() - t0
    t0 = time.perf_counter()
    _fly_all(list(flights.values()), nthread, progress)
    fly_share = (time.perf_counter() - t0) / max(1, len(flights))
    out: list[MissionResult] = []
    for i, ((sc, seed), plan) in enumerate(zip(scs, routes, strict=True)):
        t0 = time.perf_counter()
        if i not in flights:  # run_mission's result of a mission without a plan
            m = metrics.empty_metrics(f"no plan: {plan.status.name}")
            m["hit_time_cap"] = plan.hit_time_cap
            result = MissionResult(sc, seed, plan, None, [], m)
        else:
            result = flight_result(flights[i], seed)
        own = plan_s[i] + build_s[i] + (time.perf_counter() - t0)
        result.metrics["wall_time_s"] = own + (fly_share if i in flights else 0.0)
        out.append(result)
    return out


def _shared_plan(sc: Scenario, seed: int, planned: dict[str, RoutePlan]) -> RoutePlan:
    """``plan_route(sc, seed)``, planned once for all the batch's missions with the same
    ``plan_key`` (a campaign's common seeds: each controller, law and current flies the
    same route); each mission gets its own copy. A plan cut by the planner's clock depends
    on timing, not only on its inputs, so it is never shared."""
    key = plan_key(sc, seed)
    if key is not None and key in planned:
        return copy.deepcopy(planned[key])
    plan = plan_route(sc, seed)
    if key is not None and not plan.hit_time_cap:
        planned[key] = copy.deepcopy(plan)
    return plan


def _fly_all(flights: list[Flight], nthread: int | None, progress: ProgressFn | None) -> None:
    """One batch per control period; python-backend flights alone (see the module)."""
    groups: dict[float, list[Flight]] = {}
    for f in flights:
        if f.sim.config.hydro_backend != "plugin":
            f.fly()
        else:
            groups.setdefault(f.dt, []).append(f)
    for group in groups.values():
        fast = [takes(f) for f in group]  # the compiled autopilot, the log as arrays
        fly_fast([f for f, y in zip(group, fast, strict=True) if y], nthread, progress)
        fly_batch([f for f, y in zip(group, fast, strict=True) if not y], nthread, progress)


def fly_batch(
    flights: Sequence[Flight], nthread: int | None = None, progress: ProgressFn | None = None
) -> None:
    """Fly fresh flights (built, not yet stepped; plugin backend, one control_dt) together.

    Each ends as ``Flight.fly`` would end it; the batch shrinks to the live ones whenever a
    flight ends, so a finished vehicle is stepped no more.
    """
    if not flights:
        return
    proxies = [_DeferredSim(f.sim) for f in flights]
    for f, p in zip(flights, proxies, strict=True):
        f.sim = p  # type: ignore[assignment]
    if nthread is None:
        nthread = os.cpu_count() or 1
    limit = max(f.scenario.timing.time_limit for f in flights)
    every = max(1, int(1.0 / flights[0].dt))
    live = list(range(len(flights)))
    batch: BatchSimulator | None = None
    k = 0
    try:
        while True:
            stepping = [i for i in live if flights[i].step()]
            if not stepping:
                break
            if batch is None or stepping != live:  # a flight ended: the batch shrinks
                if batch is not None:
                    batch.close()
                sims = [proxies[i].sim for i in stepping]
                batch = BatchSimulator(sims, nthread=max(1, min(nthread, len(sims))))
            live = stepping
            batch.step([proxies[i].controls for i in live], raise_on_divergence=False)
            for j, why in batch.divergence.items():  # Flight.step's except branch
                f, sim = flights[live[j]], batch.sims[j]
                msg = sim.divergence_message(why)
                f.events.append(MissionEvent(sim.time, "diverged", {"message": msg}))
                f._finish(sim.time, "diverged")
            for j, sim in enumerate(batch.sims):
                if sim.substep_contacts and j not in batch.divergence:
                    flights[live[j]]._record_contacts(sim.substep_contacts)
            k += 1
            if progress is not None and k % every == 0:
                progress(max(proxies[i].time for i in live), limit)
    finally:
        if batch is not None:
            batch.close()
        for f, p in zip(flights, proxies, strict=True):
            f.sim = p.sim  # the flight keeps its own simulator, as after run_mission
    if progress is not None:
        progress(max(p.time for p in proxies), limit)


__all__ = ["fly_batch", "run_missions"]
