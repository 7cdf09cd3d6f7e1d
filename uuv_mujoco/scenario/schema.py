"""The scenario file's schema (pydantic v2), exactly as written in TOML: degrees, lists.

``loader.py`` and ``settings.py`` turn a validated ``ScenarioFile`` into the frozen in-memory
``Scenario`` (radians, numpy arrays, resolved obstacles). Every model forbids unknown keys and
is strict (no string -> number coercion, no bool as a number); floats must be finite.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..currents.base import MAX_SPEED
from ..currents.config import ConstantCurrentFile, CurrentFile
from ..perception.schema import PerceptionFile
from .navigation_schema import NavigationFile, SensorsFile

# Coordinates and sizes are bounded, so no workspace overflows float arithmetic or MuJoCo.
MAX_COORD = 1e6  # m
Finite = Annotated[float, Field(allow_inf_nan=False)]
Coord = Annotated[float, Field(allow_inf_nan=False, ge=-MAX_COORD, le=MAX_COORD)]
Positive = Annotated[float, Field(allow_inf_nan=False, gt=0)]
Length = Annotated[float, Field(allow_inf_nan=False, gt=0, le=MAX_COORD)]
NonNegative = Annotated[float, Field(allow_inf_nan=False, ge=0)]
Vec3 = Annotated[list[Coord], Field(min_length=3, max_length=3)]
PosVec3 = Annotated[list[Length], Field(min_length=3, max_length=3)]
Range = Annotated[list[Coord], Field(min_length=2, max_length=2)]
PosRange = Annotated[list[Length], Field(min_length=2, max_length=2)]
# Names reach MuJoCo geom names and terminals: printable characters only.
Name = Annotated[str, Field(min_length=1, max_length=200, pattern=r"^[^\x00-\x1f\x7f]+$")]
Count = Annotated[int, Field(ge=0, le=10_000)]

# File paths: printable too (a NUL would otherwise surface from the OS as a traceback).
FilePath = Annotated[str, Field(min_length=1, max_length=4096, pattern=r"^[^\x00-\x1f\x7f]+$")]

# MJCF <numeric> names of models/uuv/uuv.xml that a scenario may override, with their lengths
# and physical ranges (masses kg / kg m^2, damping per unit of velocity, water density
# kg/m^3, displaced volume m^3, lengths m).
OVERRIDABLE = {
    "hydro_mass_total": 6,
    "hydro_damping_linear": 6,
    "hydro_damping_quadratic": 6,
    "hydro_density": 1,
    "hydro_volume": 1,
    "hydro_z_gravity": 1,
    "hydro_z_buoyancy": 1,
    "hydro_stable_bg": 1,
}
OVERRIDE_RANGES = {
    "hydro_mass_total": (0.0, 1e6),
    "hydro_damping_linear": (0.0, 1e7),
    "hydro_damping_quadratic": (0.0, 1e7),
    "hydro_density": (0.0, 1e5),
    "hydro_volume": (0.0, 1e6),
    "hydro_z_gravity": (-10.0, 10.0),
    "hydro_z_buoyancy": (-10.0, 10.0),
    "hydro_stable_bg": (-10.0, 10.0),
}


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


def _ordered(r: list[float], what: str) -> None:
    if not r[0] < r[1]:
        raise ValueError(f"{what}: must be [min, max] with min < max, got {r}")


class InitialFile(_Model):
    position: Vec3 | None = None
    psi_deg: Finite | None = None
    theta_deg: Annotated[float, Field(allow_inf_nan=False, ge=-89, le=89)] = 0.0
    u: Finite = 0.0


class VehicleFile(_Model):
    # "uuv": the paper's vehicle (models/uuv); "remus100": the REMUS 100 (models/remus100).
    model: Literal["uuv", "remus100"] = "uuv"
    # "torques": the controllers' moments act directly (the paper's UUV); "fins": allocated
    # to the rudder and stern planes and a propeller speed (control.allocation). None: the
    # model's own (torques for the uuv, fins for the remus100).
    actuation: Literal["torques", "fins"] | None = None
    dof: Literal[5, 6] | None = None  # None: 5 for the uuv, 6 for the remus100 (free)
    restoring: Literal["literal", "stable"] | None = None
    overrides: dict[str, Finite | list[Finite]] = Field(default_factory=dict)
    initial: InitialFile = Field(default_factory=InitialFile)

    @model_validator(mode="after")
    def _check_model(self) -> VehicleFile:
        if self.model == "uuv" and self.actuation == "fins":
            raise ValueError(
                'actuation: "fins" needs a vehicle with fins; the uuv has none '
                '(model = "remus100" has)'
            )
        if self.model == "remus100":
            if self.actuation == "torques":
                raise ValueError(
                    'actuation: the remus100 is driven by its fins and propeller only: "fins"'
                )
            if self.dof == 5:
                raise ValueError("dof: the remus100 flies free in 6 DOF: 6 (or leave it out)")
            for key in ("restoring", "overrides"):
                if getattr(self, key):
                    raise ValueError(f"{key}: the uuv's coefficients; the remus100 has none")
        return self

    @model_validator(mode="after")
    def _check_overrides(self) -> VehicleFile:
        for name, value in self.overrides.items():
            if name not in OVERRIDABLE:
                raise ValueError(
                    f"overrides.{name}: unknown coefficient (known: {', '.join(OVERRIDABLE)})"
                )
            n = 1 if isinstance(value, float | int) else len(value)
            if n != OVERRIDABLE[name]:
                raise ValueError(f"overrides.{name}: needs {OVERRIDABLE[name]} number(s), got {n}")
            lo, hi = OVERRIDE_RANGES[name]
            for x in [value] if isinstance(value, float | int) else value:
                if not lo <= x <= hi:
                    raise ValueError(f"overrides.{name}: must be in [{lo:g}, {hi:g}], got {x:g}")
        return self


class WorkspaceFile(_Model):
    x: Range
    y: Range
    depth: Range  # [min_depth, seabed_depth], metres, positive down

    @model_validator(mode="after")
    def _check(self) -> WorkspaceFile:
        for key in ("x", "y", "depth"):
            _ordered(getattr(self, key), key)
        return self


class RouteFile(_Model):
    start: Vec3 | None = None
    goal: Vec3 | None = None
    waypoints: Annotated[list[Vec3], Field(min_length=1, max_length=1000)] | None = None

    @model_validator(mode="after")
    def _check(self) -> RouteFile:
        if self.waypoints is not None:
            if self.start is not None or self.goal is not None:
                raise ValueError("waypoints: give either start and goal, or waypoints, not both")
        elif self.start is None or self.goal is None:
            raise ValueError("needs start and goal (to plan), or waypoints (no planning)")
        return self


class _ObstacleBase(_Model):
    name: Name | None = None
    position: Vec3
    orientation_deg: Vec3 = Field(default_factory=lambda: [0.0, 0.0, 0.0])
    # false: on no chart, so with [perception] map = "partial" the planner is not told of it.
    charted: bool = True


class SphereFile(_ObstacleBase):
    type: Literal["sphere"]
    radius: Length


class BoxFile(_ObstacleBase):
    type: Literal["box"]
    size: PosVec3  # full edge lengths


class CylinderFile(_ObstacleBase):
    type: Literal["cylinder"]
    radius: Length
    length: Length  # along the obstacle's local z


class CapsuleFile(_ObstacleBase):
    type: Literal["capsule"]
    radius: Length
    length: Length  # of the cylindrical part, along local z


class MeshFile(_ObstacleBase):
    type: Literal["mesh"]
    file: FilePath
    scale: Length | PosVec3 = 1.0
    # coacd concavity threshold (relative to the mesh size): lower follows the surface closer.
    convex_threshold: Annotated[float, Field(allow_inf_nan=False, ge=0.005, le=1)] = 0.05


ObstacleFile = Annotated[
    SphereFile | BoxFile | CylinderFile | CapsuleFile | MeshFile, Field(discriminator="type")
]


class RandomFieldFile(_Model):
    seed: Annotated[int, Field(ge=0)] = 0
    spheres: Count = 0
    boxes: Count = 0
    columns: Count = 0  # vertical cylinders spanning the whole depth range
    radius: PosRange = Field(default_factory=lambda: [1.0, 3.0])
    box_size: PosRange = Field(default_factory=lambda: [2.0, 5.0])
    keep_out: NonNegative = 5.0
    x: Range | None = None  # sub-region for the obstacle centres; default the workspace
    y: Range | None = None
    depth: Range | None = None

    @model_validator(mode="after")
    def _check(self) -> RandomFieldFile:
        for key in ("x", "y", "depth"):
            r = getattr(self, key)
            if r is not None:
                _ordered(r, key)
        for key in ("radius", "box_size"):
            r = getattr(self, key)
            if not r[0] <= r[1]:
                raise ValueError(f"{key}: must be [min, max] with min <= max, got {r}")
        return self


class PlannerFile(_Model):
    # "rrt" | "rrt_star" (ours), or "ompl:<Name>": any OMPL geometric planner through the
    # same exact checks (the ompl extra), e.g. "ompl:BITstar".
    algorithm: Annotated[str, Field(pattern=r"^(rrt|rrt_star|ompl:[A-Za-z][A-Za-z0-9_]*)$")] = (
        "rrt_star"
    )
    time_budget_s: Annotated[float, Field(allow_inf_nan=False, gt=0, le=3600)] = 1.0
    max_iterations: Annotated[int, Field(ge=1)] | None = None
    range: Length = 10.0
    goal_bias: Annotated[float, Field(allow_inf_nan=False, ge=0, le=1)] = 0.05
    # None: 1.1 m for the uuv, the hull's bounding radius for the remus100.
    vehicle_radius: Length | None = None
    clearance: NonNegative = 1.0
    pitch_limit_deg: Annotated[float, Field(allow_inf_nan=False, gt=0, le=90)] = 20.0
    simplify: bool = True
    # Rounds of shortcut, tighten and perturb passes; each after the first few gains ~0.1 %.
    simplify_rounds: Annotated[int, Field(ge=1, le=50)] = 3
    min_segment: NonNegative = 0.0
    # rrt_star: lean samples steeper than the pitch limit onto it rather than drop them, so
    # every iteration grows the tree (what a fixed iteration budget needs).
    tilt: bool = True
    # rrt_star: scale of the rewiring neighbourhood k (planning.RRTStar's rewire_factor). With
    # tilt every iteration adds a node, and half the benchmark's 0.3 plans as well, faster.
    rewire_factor: Annotated[float, Field(allow_inf_nan=False, gt=0, le=10)] = 0.15


class GuidanceFile(_Model):
    # "los": the lookahead/point law of control/los.py; "ilos" (Borhaug et al. 2008) and
    # "alos" (Fossen and Aguiar 2024) reject an unknown current and need mode "lookahead".
    law: Literal["los", "ilos", "alos"] = "los"
    mode: Literal["point", "lookahead"] | None = None  # None: point for los, else lookahead
    acceptance_radius: Length = 3.0
    lookahead: Length = 6.0
    lookahead_vertical: Length | None = None  # default: lookahead
    switch_on_pass: bool = True
    # ILOS integral gains (m/s) and ALOS adaptation gains (rad/(m s)); None: the defaults of
    # control.los_laws (critically damped on the design speed).
    sigma: Annotated[float, Field(allow_inf_nan=False, gt=0, le=100)] | None = None
    sigma_vertical: Annotated[float, Field(allow_inf_nan=False, gt=0, le=100)] | None = None
    gamma: Annotated[float, Field(allow_inf_nan=False, gt=0, le=100)] | None = None
    gamma_vertical: Annotated[float, Field(allow_inf_nan=False, gt=0, le=100)] | None = None
    beta_max_deg: Annotated[float, Field(allow_inf_nan=False, gt=0, lt=90)] | None = None
    alpha_max_deg: Annotated[float, Field(allow_inf_nan=False, gt=0, lt=90)] | None = None
    on_switch: Literal["project", "keep", "reset"] | None = None

    @model_validator(mode="after")
    def _check(self) -> GuidanceFile:
        if self.law != "los" and self.mode == "point":
            raise ValueError(f'mode: law "{self.law}" steers along segments: use "lookahead"')
        return self


class PDAxisFile(_Model):
    kp: NonNegative | None = None
    kd: NonNegative | None = None
    limit: Positive | None = None


class PDFile(_Model):
    pitch: PDAxisFile = Field(default_factory=PDAxisFile)
    yaw: PDAxisFile = Field(default_factory=PDAxisFile)


class FLCFile(_Model):
    # Free-form tables: checked by control.FuzzyController.from_params at load time.
    pitch: dict[str, object] = Field(default_factory=dict)
    yaw: dict[str, object] = Field(default_factory=dict)


class ControllerFile(_Model):
    type: Literal["flc", "pd"] = "flc"
    preset: Literal["calibrated", "paper"] = "calibrated"
    params_file: FilePath | None = None
    flc: FLCFile = Field(default_factory=FLCFile)
    pd: PDFile = Field(default_factory=PDFile)


class SurgeFile(_Model):
    cruise_speed: Annotated[float, Field(allow_inf_nan=False, gt=0, le=MAX_SPEED)] = 0.7
    kp: NonNegative | None = None
    ki: NonNegative | None = None


class TimingFile(_Model):
    control_dt: Positive = 0.01
    physics_dt: Positive = 0.01
    integrator: Literal["RK4", "Euler", "implicitfast"] = "RK4"
    time_limit: Positive = 400.0

    @model_validator(mode="after")
    def _check(self) -> TimingFile:
        if self.physics_dt > self.control_dt:
            raise ValueError(
                f"physics_dt: must be <= control_dt = {self.control_dt}, got {self.physics_dt}"
            )
        ratio = self.control_dt / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                f"control_dt: must be a whole multiple of physics_dt = {self.physics_dt}, "
                f"got {self.control_dt}"
            )
        if self.time_limit / self.control_dt > 1e8:
            raise ValueError("time_limit: more than 1e8 control steps")
        return self


class MissionFile(_Model):
    # "fail": a broken clearance (the hull's bounding sphere inside an obstacle) fails the
    # mission; "warn": it is only reported in metrics.json.
    clearance_policy: Literal["fail", "warn"] = "fail"


class ScenarioFile(_Model):
    name: Name | None = None
    description: str = ""
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    vehicle: VehicleFile = Field(default_factory=VehicleFile)
    current: CurrentFile = Field(default_factory=ConstantCurrentFile)
    workspace: WorkspaceFile
    route: RouteFile
    obstacles: Annotated[list[ObstacleFile], Field(max_length=10_000)] = Field(default_factory=list)
    random_field: RandomFieldFile | None = None
    planner: PlannerFile = Field(default_factory=PlannerFile)
    guidance: GuidanceFile = Field(default_factory=GuidanceFile)
    controller: ControllerFile = Field(default_factory=ControllerFile)
    surge: SurgeFile = Field(default_factory=SurgeFile)
    timing: TimingFile = Field(default_factory=TimingFile)
    mission: MissionFile = Field(default_factory=MissionFile)
    sensors: SensorsFile | None = None
    navigation: NavigationFile = Field(default_factory=NavigationFile)
    perception: PerceptionFile = Field(default_factory=PerceptionFile)
