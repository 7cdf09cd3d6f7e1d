"""``uuv_mujoco/ObstacleMission-v0``: fly an RRT* route through an obstacle field.

By default each episode seeds the scenario format's own ``random_field`` in a corridor across
the straight line from start to goal, so the route has to bend, and plans it with the
project's RRT* (an iteration budget, so a seed gives one plan on any machine). Given
``reset(options={"scenario": ...})`` it flies that scenario instead, planned as ``uuv-sim run``
plans it (its own seed), with its own guidance, surge, timing and current.
"""

from __future__ import annotations

import os
from collections.abc import Hashable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from planning import PlanStatus

from ..errors import UserInputError
from ..mission.routing import RoutePlan, plan_route
from ..scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict
from .base import UUVEnv, _append_tables
from .navigation import navigation_tables
from .sonar_observation import SonarObserver, sonar_config
from .world import vehicle_tables

_TRIES = 20  # fields drawn before giving up on a plannable one
# observe -> (what the state entries are made from, whether the sonar ranges follow them)
OBSERVE_MODES = {"truth": ("truth", False), "estimate": ("estimate", False),
                 "sonar": ("truth", True), "estimate+sonar": ("estimate", True)}  # fmt: skip


class ObstacleMissionEnv(UUVEnv):
    """Fly a planned route through a random obstacle field, or through a scenario file.

    Args (besides ``UUVEnv``'s):
        size: (length, width, depth) of the workspace [m]: x in [0, length], y in
            +-width/2, depth in [0, depth] (the seabed).
        obstacles: counts of the random field's ``spheres``, ``boxes`` and ``columns``
            (default 4, 2, 3), placed in the middle 60 % of the length within +-corridor/2 of
            the centre line.
        corridor: width [m] of the band the obstacles are placed in.
        planner_iterations: the RRT* iteration budget per episode.
        start_speed: initial surge speed [m/s] of the random missions.
        observe: besides ``UUVEnv``'s ``"truth"`` and ``"estimate"``, ``"sonar"`` (or
            ``"estimate+sonar"``) appends the forward-looking sonar's ranges, beams_h x
            beams_v azimuth-major, each range / max range, 1.0 for no return within range
            (``sonar_observation``): the observation is then Box(low = -1 for the state
            entries and 0 for the ranges, high = 1).
        sonar: the fan for ``observe="sonar"``: a dict of ``SonarConfig`` fields over the
            defaults of perception/config.py at 16 x 4 beams, or a ``SonarConfig``. Without
            it a scenario given at reset uses its own ``[perception] sonar`` when it has one
            (whose beam count must then match the observation's).

    ``reset(options={"scenario": PATH | dict | Scenario})`` flies that scenario: a TOML path,
    a parsed scenario dict, or a loaded ``Scenario``. Its plan is made once and kept.
    """

    def __init__(
        self,
        *,
        size: Sequence[float] = (90.0, 50.0, 20.0),
        obstacles: Mapping[str, int] | None = None,
        corridor: float = 16.0,
        planner_iterations: int = 1500,
        start_speed: float = 0.5,
        observe: str = "truth",
        sonar: Mapping[str, Any] | None = None,
        **kwargs: Any,
    ):
        if not isinstance(observe, str) or observe not in OBSERVE_MODES:
            names = ", ".join(map(repr, OBSERVE_MODES))
            raise ValueError(f"observe: one of {names}, got {observe!r}")
        state_from, with_sonar = OBSERVE_MODES[observe]
        if sonar is not None and not with_sonar:
            raise ValueError(f"sonar: needs observe='sonar' or 'estimate+sonar', got {observe!r}")
        super().__init__(observe=state_from, **kwargs)
        self.observation_mode = observe
        self._sonar = SonarObserver(sonar_config(sonar), sonar is not None) if with_sonar else None
        if self._sonar is not None:  # the state entries in [-1, 1], then the ranges in [0, 1]
            n, low = self.observation_space.shape[0], np.zeros(self._sonar.size, np.float32)
            low = np.concatenate([np.full(n, -1.0, np.float32), low])
            self.observation_space = spaces.Box(low, np.ones_like(low), dtype=np.float32)
        length, width, depth = (float(v) for v in size)
        counts = {"spheres": 4, "boxes": 2, "columns": 3, **(obstacles or {})}
        if set(counts) != {"spheres", "boxes", "columns"} or min(counts.values()) < 0:
            raise ValueError(f"obstacles: counts of spheres, boxes, columns, got {obstacles!r}")
        if not (length >= 40 and width >= 20 and depth >= 10 and planner_iterations >= 1):
            raise ValueError(
                "ObstacleMissionEnv: needs size >= (40, 20, 10) and planner_iterations >= 1"
            )
        self.size = (length, width, depth)
        self.counts = {k: int(v) for k, v in counts.items()}
        self.corridor = float(corridor)
        self.planner_iterations = int(planner_iterations)
        self.start_speed = float(start_speed)
        self._plans: dict[Hashable, tuple[Scenario, RoutePlan]] = {}
        self.plan: RoutePlan | None = None

    def _episode(
        self, rng: np.random.Generator, options: dict[str, Any]
    ) -> tuple[Scenario, np.ndarray, Hashable | None]:
        given = options.pop("scenario", None)
        if given is not None:
            key, scenario, plan = self._given(given)
            self.plan = plan
            return scenario, np.asarray(plan.waypoints, dtype=float), key
        for _ in range(_TRIES):
            data = self._field_dict(rng)
            try:
                scenario = scenario_from_dict(data, label="ObstacleMission-v0")
            except ScenarioError:  # an obstacle could not be placed clear of the ends
                continue
            plan = plan_route(scenario, int(data["seed"]))
            if plan.status is PlanStatus.EXACT_SOLUTION:
                self.plan = plan
                return scenario, np.asarray(plan.waypoints, dtype=float), None
        raise RuntimeError(f"ObstacleMission-v0: no plannable field in {_TRIES} draws")

    def _field_dict(self, rng: np.random.Generator) -> dict[str, Any]:
        L, W, D = self.size
        ends = rng.uniform((-5.0, 4.0, -5.0, 4.0), (5.0, D - 6.0, 5.0, D - 6.0))
        c = self.corridor / 2
        return {
            "name": "obstacle_mission",
            "seed": int(rng.integers(2**31)),
            "workspace": {"x": [0.0, L], "y": [-W / 2, W / 2], "depth": [0.0, D]},
            "route": {"start": [5.0, float(ends[0]), float(ends[1])],
                      "goal": [L - 5.0, float(ends[2]), float(ends[3])]},
            "random_field": {
                "seed": int(rng.integers(2**31)), **self.counts, "radius": [2.0, 4.0],
                "box_size": [3.0, 6.0], "keep_out": 6.0, "x": [0.2 * L, 0.8 * L], "y": [-c, c],
                "depth": [2.0, D - 2.0],
            },
            # The iteration budget binds (the time cap is only a safety net), so a seed gives
            # the same plan on any machine.
            "planner": {"algorithm": "rrt_star", "max_iterations": self.planner_iterations,
                        "time_budget_s": 120.0, "min_segment": 10.0},
            **vehicle_tables(self.vehicle, self.start_speed),
            "guidance": self.guidance,
            # observe="estimate": the default sensors on the EKF (reset sets their seed)
            **(navigation_tables() if self.observe == "estimate" else {}),
        }  # fmt: skip

    def _given(self, given: Any) -> tuple[Hashable, Scenario, RoutePlan]:
        if isinstance(given, Scenario):
            key: Hashable = ("scenario", given)  # held by the key, so its id stays its own
            scenario = given
        elif isinstance(given, str | os.PathLike):
            path = Path(given).resolve()
            key = ("file", str(path), path.stat().st_mtime_ns if path.exists() else 0)
            scenario = self._plans[key][0] if key in self._plans else load_scenario(given)
        elif isinstance(given, Mapping):
            key, scenario = None, scenario_from_dict(given, label="options['scenario']")
        else:
            raise ValueError(f"scenario: needs a path, a dict or a Scenario, got {type(given)}")
        if key is not None and key in self._plans:
            return key, *self._plans[key]
        plan = plan_route(scenario)
        if plan.status is not PlanStatus.EXACT_SOLUTION or len(plan.waypoints) < 2:
            raise UserInputError(f"{scenario.label}: no plan: {plan.status.name}")
        if key is not None:
            self._plans[key] = (scenario, plan)
        return key, scenario, plan

    def _observe(
        self, effort: float = 0.0, ending: str = "", detail: str = ""
    ) -> tuple[np.ndarray, float, dict[str, Any]]:
        obs, reward, info = super()._observe(effort, ending, detail)
        if self._sonar is None:
            return obs, reward, info
        assert self.world is not None
        if not self._elapsed:  # the reset: a sonar seeded by the episode (after its draws)
            self._sonar.begin(self.world, int(self.np_random.integers(2**63 - 1)))
        ranges = self._sonar.observe(self._state, self._elapsed * self.frame_skip)
        return np.concatenate([obs, ranges]), reward, info


_append_tables(ObstacleMissionEnv)
