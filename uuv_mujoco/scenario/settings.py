"""The frozen in-memory scenario: SI units, radians, NED positions (z = depth, down).

``loader.load_scenario`` builds a ``Scenario`` from a file; the settings' ``build`` methods
make the planner, controllers and surge loop they describe.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from control import FuzzyController, LOSGuidance, PDController, SurgeController
from planning import PlanningProblem
from planning.resolve import SolvesProblems, resolve_planner

from ..currents import ConstantCurrent, CurrentModel, GriddedCurrent, ProfileCurrent
from ..perception.config import PerceptionConfig
from ..sensors.config import SensorsConfig
from ..vehicle.model import VehicleConfig
from . import obstacles as obs
from .errors import ScenarioError

FloatArray = NDArray[np.float64]


def frozen_array(v: Any) -> FloatArray:
    a = np.array(v, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class InitialState:
    position: FloatArray | None  # NED; None: the route start
    psi: float | None  # rad; None: toward the first waypoint
    theta: float  # rad, > 0 nose up
    u: float  # m/s


@dataclass(frozen=True, eq=False)
class VehicleSettings:
    dof: Literal[5, 6]
    restoring: Literal["literal", "stable"] | None
    overrides: tuple[tuple[str, tuple[float, ...]], ...]  # MJCF numeric name -> data
    initial: InitialState
    model: Literal["uuv", "remus100"] = "uuv"
    actuation: Literal["torques", "fins"] = "torques"


@dataclass(frozen=True, eq=False)
class Workspace:
    bounds_min: FloatArray  # (x_min, y_min, min_depth)
    bounds_max: FloatArray  # (x_max, y_max, seabed_depth)

    @property
    def min_depth(self) -> float:
        return float(self.bounds_min[2])

    @property
    def seabed_depth(self) -> float:
        return float(self.bounds_max[2])


@dataclass(frozen=True, eq=False)
class Route:
    """start and goal; ``waypoints`` is the fixed path (start first, goal last) or None to plan."""

    start: FloatArray
    goal: FloatArray
    waypoints: FloatArray | None = None

    @property
    def planned(self) -> bool:
        return self.waypoints is None


@dataclass(frozen=True)
class PlannerSettings:
    algorithm: str  # "rrt" | "rrt_star" | "ompl:<Name>"
    time_budget_s: float
    max_iterations: int | None
    range: float
    goal_bias: float
    vehicle_radius: float
    clearance: float
    pitch_limit: float  # rad
    simplify: bool
    min_segment: float

    tilt: bool = True
    simplify_rounds: int = 3
    rewire_factor: float = 0.15

    def build(self) -> SolvesProblems:
        extra = (
            {"tilt": self.tilt, "rewire_factor": self.rewire_factor}
            if self.algorithm == "rrt_star"
            else {}
        )
        return resolve_planner(
            self.algorithm,
            range=self.range,
            goal_bias=self.goal_bias,
            max_time=self.time_budget_s,
            max_iterations=self.max_iterations,
            **extra,
        )


@dataclass(frozen=True)
class GuidanceSettings:
    mode: Literal["point", "lookahead"]
    acceptance_radius: float
    lookahead: float
    switch_on_pass: bool
    law: Literal["los", "ilos", "alos"] = "los"
    lookahead_vertical: float | None = None
    law_options: Mapping[str, Any] = field(default_factory=dict)  # control.los_laws keywords

    def build(self, waypoints: FloatArray, start: FloatArray, dt: float) -> LOSGuidance:
        """The guidance for a route flown from ``start`` and updated every ``dt``."""
        return LOSGuidance(
            waypoints,
            acceptance_radius=self.acceptance_radius,
            mode=self.mode,
            lookahead=self.lookahead,
            switch_on_pass=self.switch_on_pass,
            start=tuple(start),
            law=self.law,
            dt=dt,
            lookahead_vertical=self.lookahead_vertical,
            **dict(self.law_options),
        )


@dataclass(frozen=True)
class ControllerSettings:
    """Both controllers' resolved parameters, so ``--controller`` can switch between them."""

    type: Literal["flc", "pd"]
    flc_pitch: Mapping[str, Any]  # FuzzyController.from_params tables
    flc_yaw: Mapping[str, Any]
    pd_pitch: Mapping[str, Any]  # PDController keyword arguments
    pd_yaw: Mapping[str, Any]

    def build(self) -> tuple[FuzzyController | PDController, FuzzyController | PDController]:
        """(pitch controller, yaw controller) for ``type``."""
        if self.type == "flc":
            return (
                FuzzyController.from_params(dict(self.flc_pitch)),
                FuzzyController.from_params(dict(self.flc_yaw)),
            )
        return PDController(**self.pd_pitch), PDController(**self.pd_yaw)


@dataclass(frozen=True)
class SurgeSettings:
    cruise_speed: float
    kp: float | None
    ki: float | None

    def build(self, **plant: float) -> SurgeController:
        """The surge loop; ``plant`` passes the vehicle's tau range and drag (tau_min, ...),
        and may hold the vehicle's default gains (kp, ki), which the file's replace."""
        kw = {k: v for k, v in (("kp", self.kp), ("ki", self.ki)) if v is not None}
        return SurgeController(u_d=self.cruise_speed, **{**plant, **kw})


@dataclass(frozen=True)
class TimingSettings:
    control_dt: float
    physics_dt: float
    integrator: Literal["RK4", "Euler", "implicitfast"]
    time_limit: float

    @property
    def substeps(self) -> int:
        return round(self.control_dt / self.physics_dt)


@dataclass(frozen=True)
class NavigationSettings:
    """``[navigation]``: what guidance and control read, and the filter's initial uncertainty.

    ``source = "truth"`` (the paper's) reads the simulator's state; ``"ekf"`` the error-state
    Kalman filter on the sensors; ``"dead_reckoning"`` the DVL rotated by the heading sensor.
    """

    source: Literal["truth", "ekf", "dead_reckoning"] = "truth"
    position_sd: float = 1.0  # m
    velocity_sd: float = 0.05  # m/s
    attitude_sd: float = math.radians(0.5)  # rad, roll and pitch
    heading_sd: float = math.radians(2.0)  # rad


@dataclass(frozen=True)
class MissionSettings:
    clearance_policy: Literal["fail", "warn"] = "fail"


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    description: str
    seed: int  # planner seed
    vehicle: VehicleSettings
    current: CurrentModel  # the built model; current_model() hands out fresh copies
    workspace: Workspace
    route: Route
    obstacles: tuple[obs.Obstacle, ...]
    planner: PlannerSettings
    guidance: GuidanceSettings
    controller: ControllerSettings
    surge: SurgeSettings
    timing: TimingSettings
    mission: MissionSettings
    source: Path | None = None  # the scenario file, if loaded from one
    base_dir: Path = field(default_factory=Path.cwd)
    warnings: tuple[str, ...] = ()
    # The parsed TOML this was built from (overrides applied), and the loader that builds a
    # Scenario from such a document: an override goes through the one path a file takes.
    # [sensors] (None: no sensors are simulated) with its seed, and [navigation].
    sensors: SensorsConfig | None = None
    sensors_seed: int = 0
    navigation: NavigationSettings = field(default_factory=NavigationSettings)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)  # [perception]
    document: Mapping[str, Any] | None = field(default=None, repr=False)
    rebuild: Callable[[Mapping[str, Any]], Scenario] | None = field(default=None, repr=False)

    def with_overrides(
        self, seed: int | None = None, controller: Literal["flc", "pd"] | None = None
    ) -> Scenario:
        """A copy with the CLI's ``--seed`` / ``--controller`` applied (None keeps the file's).

        The scenario is rebuilt from its document with the overrides written in, so every
        seeded part (the planner, a Gauss-Markov current, the sensors) follows the new seed
        exactly as if the file had said it.
        """
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63
        ):
            raise ScenarioError(f"{self.label}: seed: must be an integer >= 0, got {seed!r}")
        if controller is not None and controller not in ("flc", "pd"):
            raise ScenarioError(
                f"{self.label}: controller.type: must be 'flc' or 'pd', got {controller!r}"
            )
        if (seed is None or seed == self.seed) and (
            controller is None or controller == self.controller.type
        ):
            return self
        if self.document is None or self.rebuild is None:
            raise ScenarioError(f"{self.label}: built without a document: cannot apply overrides")
        doc = copy.deepcopy(dict(self.document))
        if seed is not None:
            doc["seed"] = seed
        if controller is not None:
            doc["controller"] = {**doc.get("controller", {}), "type": controller}
        return self.rebuild(doc)

    def resolved_document(self) -> dict[str, Any] | None:
        """The document with its file references absolute: loads the same scenario anywhere."""
        from .document import with_absolute_paths

        if self.document is None:
            return None
        doc = with_absolute_paths(self.document, self.base_dir)
        doc.setdefault("name", self.name)
        return doc

    @property
    def label(self) -> str:
        return str(self.source) if self.source is not None else self.name

    def vehicle_config(self) -> VehicleConfig:
        return VehicleConfig(
            dof=self.vehicle.dof,
            physics_dt=self.timing.physics_dt,
            integrator=self.timing.integrator,
            restoring=self.vehicle.restoring,
            overrides=self.vehicle.overrides,
        )

    @property
    def current_ned(self) -> FloatArray | None:
        """The constant current's NED velocity, or None when the current varies."""
        c = self.current
        return c.velocity(0.0, self.route.start) if isinstance(c, ConstantCurrent) else None

    def current_model(self) -> CurrentModel:
        """A fresh current for one flight (a Gauss-Markov process restarts from its seed)."""
        if isinstance(self.current, ConstantCurrent | GriddedCurrent | ProfileCurrent):
            return self.current  # stateless
        model = copy.deepcopy(self.current)
        model.reset()
        return model

    def initial_position(self) -> FloatArray:
        p = self.vehicle.initial.position
        return p if p is not None else self.route.start

    def known_obstacles(self) -> tuple[obs.Obstacle, ...]:
        """The obstacles the planner is told of before the start ([perception] map)."""
        mode = self.perception.map
        if mode == "known":
            return self.obstacles
        return tuple(o for o in self.obstacles if mode == "partial" and o.charted)

    def planning_problem(
        self, clearance: float | None = None, obstacles: tuple[obs.Obstacle, ...] | None = None
    ) -> PlanningProblem:
        """The planner's problem: route start -> goal among the obstacles, in the workspace.

        The surface and the seabed are kept ``vehicle_radius`` away like an obstacle is: the
        depth bounds of the vehicle's centre are [min_depth + r, seabed_depth - r] (there is
        no free-surface model, so a hull that breaks the surface would still be buoyant).
        """
        p = self.planner
        lo, hi = self.centre_depth_bounds()
        bmin = np.array([self.workspace.bounds_min[0], self.workspace.bounds_min[1], lo])
        bmax = np.array([self.workspace.bounds_max[0], self.workspace.bounds_max[1], hi])
        return obs.planning_problem(
            self.obstacles if obstacles is None else obstacles,
            self.route.start,
            self.route.goal,
            bmin,
            bmax,
            p.vehicle_radius,
            p.clearance if clearance is None else clearance,
            p.pitch_limit,
        )

    def centre_depth_bounds(self) -> tuple[float, float]:
        """[min, max] depth of the vehicle's centre: vehicle_radius below the surface (the
        workspace's min depth) and above the seabed."""
        r = self.planner.vehicle_radius
        return self.workspace.min_depth + r, self.workspace.seabed_depth - r
