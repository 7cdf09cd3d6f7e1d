"""Scenario files (TOML): load, validate, and freeze into a ``Scenario``.

The file schema is ``scenario_schema.ScenarioFile`` (pydantic). Loading then resolves what
the schema cannot check alone: mesh files (relative to the scenario file), the seeded random
field, the FLC parameter file, and that the start, goal and waypoints are valid states.
Every failure is a ``ScenarioError`` whose message is one line naming the file and field.
In memory everything is SI with angles in radians and positions in NED (z = depth, down).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError

from control import FuzzyController, PDController, SurgeController
from planning import RRT, PlanningProblem, RRTStar

from . import obstacles as obs
from .model import VehicleConfig
from .scenario_schema import ScenarioFile

FloatArray = NDArray[np.float64]
__all__ = [
    "ControllerSettings",
    "GuidanceSettings",
    "InitialState",
    "PlannerSettings",
    "Route",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "SurgeSettings",
    "TimingSettings",
    "VehicleSettings",
    "Workspace",
    "load_scenario",
    "scenario_from_dict",
]


class ScenarioError(ValueError):
    """Bad scenario input. ``str()`` is one line: ``<file>: <field path>: <what is wrong>``."""


class ScenarioWarning(UserWarning):
    """Something in a scenario that works but is probably not what was meant."""


def _arr(v: Any) -> FloatArray:
    a = np.array(v, dtype=float)
    a.setflags(write=False)
    return a


# ---- frozen in-memory settings -------------------------------------------------------------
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
    algorithm: Literal["rrt", "rrt_star"]
    time_budget_s: float
    max_iterations: int | None
    range: float
    goal_bias: float
    vehicle_radius: float
    clearance: float
    pitch_limit: float  # rad
    simplify: bool
    min_segment: float

    def build(self) -> RRT | RRTStar:
        cls = RRTStar if self.algorithm == "rrt_star" else RRT
        return cls(
            range=self.range,
            goal_bias=self.goal_bias,
            max_time=self.time_budget_s,
            max_iterations=self.max_iterations,
        )


@dataclass(frozen=True)
class GuidanceSettings:
    mode: Literal["point", "lookahead"]
    acceptance_radius: float
    lookahead: float
    switch_on_pass: bool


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
        """The surge loop; ``plant`` passes the vehicle's tau range and drag (tau_min, ...)."""
        kw = {k: v for k, v in (("kp", self.kp), ("ki", self.ki)) if v is not None}
        return SurgeController(u_d=self.cruise_speed, **kw, **plant)


@dataclass(frozen=True)
class TimingSettings:
    control_dt: float
    physics_dt: float
    integrator: Literal["RK4", "Euler", "implicitfast"]
    time_limit: float

    @property
    def substeps(self) -> int:
        return round(self.control_dt / self.physics_dt)


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    description: str
    seed: int  # planner seed
    vehicle: VehicleSettings
    current_ned: FloatArray
    workspace: Workspace
    route: Route
    obstacles: tuple[obs.Obstacle, ...]
    planner: PlannerSettings
    guidance: GuidanceSettings
    controller: ControllerSettings
    surge: SurgeSettings
    timing: TimingSettings
    source: Path | None = None  # the scenario file, if loaded from one
    base_dir: Path = field(default_factory=Path.cwd)
    warnings: tuple[str, ...] = ()

    def with_overrides(
        self, seed: int | None = None, controller: Literal["flc", "pd"] | None = None
    ) -> Scenario:
        """A copy with the CLI's ``--seed`` / ``--controller`` applied (None keeps the file's)."""
        out = self
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
                raise ScenarioError(f"{self.label}: seed: must be an integer >= 0, got {seed!r}")
            out = dataclasses.replace(out, seed=seed)
        if controller is not None:
            if controller not in ("flc", "pd"):
                raise ScenarioError(
                    f"{self.label}: controller.type: must be 'flc' or 'pd', got {controller!r}"
                )
            out = dataclasses.replace(
                out, controller=dataclasses.replace(out.controller, type=controller)
            )
        return out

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

    def initial_position(self) -> FloatArray:
        p = self.vehicle.initial.position
        return p if p is not None else self.route.start

    def planning_problem(self, clearance: float | None = None) -> PlanningProblem:
        """The planner's problem: route start -> goal among the obstacles, in the workspace."""
        p = self.planner
        return obs.planning_problem(
            self.obstacles,
            self.route.start,
            self.route.goal,
            self.workspace.bounds_min,
            self.workspace.bounds_max,
            p.vehicle_radius,
            p.clearance if clearance is None else clearance,
            p.pitch_limit,
        )


# ---- loading --------------------------------------------------------------------------------
def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a TOML scenario; raise ``ScenarioError`` (one line) on bad input."""
    p = Path(path)
    label = str(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{label}: file not found") from None
    except OSError as exc:
        raise ScenarioError(f"{label}: cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ScenarioError(f"{label}: not a UTF-8 text file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{label}: invalid TOML: {_one_line(str(exc))}") from None
    return _build(data, p.resolve().parent, label, source=p, default_name=p.stem)


def scenario_from_dict(
    data: Mapping[str, Any], base_dir: str | Path = ".", label: str = "<scenario>"
) -> Scenario:
    """Validate a scenario given as a dict (the parsed TOML); mesh paths relative to base_dir."""
    return _build(data, Path(base_dir).resolve(), label, source=None, default_name="scenario")


def _build(
    data: Any, base_dir: Path, label: str, source: Path | None, default_name: str
) -> Scenario:
    try:
        f = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(f"{label}: {_format_validation(exc)}") from None
    try:
        return _resolve(f, base_dir, label, source, default_name)
    except obs.ObstacleError as exc:
        raise ScenarioError(f"{label}: {exc.loc}: {exc.message}") from None
    except RecursionError:
        raise ScenarioError(f"{label}: input nested too deeply") from None


def _resolve(
    f: ScenarioFile, base_dir: Path, label: str, source: Path | None, default_name: str
) -> Scenario:
    ws = Workspace(
        _arr([f.workspace.x[0], f.workspace.y[0], f.workspace.depth[0]]),
        _arr([f.workspace.x[1], f.workspace.y[1], f.workspace.depth[1]]),
    )
    ini = f.vehicle.initial
    initial = InitialState(
        position=None if ini.position is None else _arr(ini.position),
        psi=None if ini.psi_deg is None else math.radians(ini.psi_deg),
        theta=math.radians(ini.theta_deg),
        u=float(ini.u),
    )
    if f.route.waypoints is not None:
        wps = [np.array(w, dtype=float) for w in f.route.waypoints]
        if initial.position is not None:
            wps.insert(0, np.array(initial.position))
        if len(wps) < 2:
            raise obs.ObstacleError(
                "route.waypoints", "needs at least 2 points (or 1 with vehicle.initial.position)"
            )
        path = _arr(wps)
        route = Route(start=path[0], goal=path[-1], waypoints=path)
    else:
        route = Route(start=_arr(f.route.start), goal=_arr(f.route.goal))

    found_warnings: list[str] = []
    records = [
        obs.resolve_obstacle(i, o, base_dir, f"obstacles[{i}]", found_warnings)
        for i, o in enumerate(f.obstacles)
    ]
    if f.random_field is not None:
        keep = [route.start, route.goal] + (
            [] if route.waypoints is None else list(route.waypoints)
        )
        records += obs.random_field(
            f.random_field, len(records), ws.bounds_min, ws.bounds_max, keep
        )

    pl = f.planner
    planner = PlannerSettings(
        algorithm=pl.algorithm,
        time_budget_s=float(pl.time_budget_s),
        max_iterations=pl.max_iterations,
        range=float(pl.range),
        goal_bias=float(pl.goal_bias),
        vehicle_radius=float(pl.vehicle_radius),
        clearance=float(pl.clearance),
        pitch_limit=math.radians(pl.pitch_limit_deg),
        simplify=pl.simplify,
        min_segment=float(pl.min_segment),
    )
    overrides = tuple(
        (name, tuple(float(x) for x in (v if isinstance(v, list) else [v])))
        for name, v in sorted(f.vehicle.overrides.items())
    )
    scenario = Scenario(
        name=f.name or default_name,
        description=f.description,
        seed=f.seed,
        vehicle=VehicleSettings(f.vehicle.dof, f.vehicle.restoring, overrides, initial),
        current_ned=_arr(f.current.velocity_ned),
        workspace=ws,
        route=route,
        obstacles=tuple(records),
        planner=planner,
        guidance=GuidanceSettings(
            f.guidance.mode,
            float(f.guidance.acceptance_radius),
            float(f.guidance.lookahead),
            f.guidance.switch_on_pass,
        ),
        controller=_controller(f, base_dir),
        surge=SurgeSettings(float(f.surge.cruise_speed), f.surge.kp, f.surge.ki),
        timing=TimingSettings(
            float(f.timing.control_dt),
            float(f.timing.physics_dt),
            f.timing.integrator,
            float(f.timing.time_limit),
        ),
        source=source,
        base_dir=base_dir,
        warnings=tuple(found_warnings),
    )
    _check_vehicle(scenario)
    _check_states(scenario, f)
    for w in found_warnings:
        warnings.warn(f"{label}: {w}", ScenarioWarning, stacklevel=4)
    return scenario


def _controller(f: ScenarioFile, base_dir: Path) -> ControllerSettings:
    c = f.controller
    if c.params_file is not None:
        path = base_dir / c.params_file
        loc = "controller.params_file"
        try:
            tables = json.loads(path.read_text())
        except FileNotFoundError:
            raise obs.ObstacleError(loc, f"file not found: {path}") from None
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise obs.ObstacleError(loc, f"cannot read {path}: {_one_line(str(exc))}") from None
        if not (
            isinstance(tables, dict)
            and all(isinstance(tables.get(k), dict) for k in ("pitch", "yaw"))
        ):
            raise obs.ObstacleError(
                loc, f"{path} must be a JSON object with 'pitch' and 'yaw' tables"
            )
        base = {"pitch": tables["pitch"], "yaw": tables["yaw"]}
        base_loc = loc
    else:
        make = {
            "calibrated": (FuzzyController.calibrated_pitch, FuzzyController.calibrated_yaw),
            "paper": (FuzzyController.paper_pitch, FuzzyController.paper_yaw),
        }[c.preset]
        base = {"pitch": make[0]().to_params(), "yaw": make[1]().to_params()}
        base_loc = "controller.preset"
    flc: dict[str, Mapping[str, Any]] = {}
    for axis in ("pitch", "yaw"):
        extra = getattr(c.flc, axis)
        params = {**base[axis], **extra}
        try:
            flc[axis] = MappingProxyType(FuzzyController.from_params(params).to_params())
        except (ValueError, TypeError) as exc:
            where = f"controller.flc.{axis}" if extra else f"{base_loc} ({axis})"
            raise obs.ObstacleError(where, _one_line(str(exc))) from None
    pd_defaults = {"pitch": PDController.paper_pitch(), "yaw": PDController.paper_yaw()}
    pd: dict[str, Mapping[str, Any]] = {}
    for axis, d in pd_defaults.items():
        given = getattr(c.pd, axis)
        pd[axis] = MappingProxyType(
            {
                "kp": d.kp if given.kp is None else float(given.kp),
                "kd": d.kd if given.kd is None else float(given.kd),
                "limit": d.limit if given.limit is None else float(given.limit),
                "wrap_error": d.wrap_error,
                "name": f"pd_{axis}",
            }
        )
    return ControllerSettings(c.type, flc["pitch"], flc["yaw"], pd["pitch"], pd["yaw"])


def _check_vehicle(s: Scenario) -> None:
    # Overrides must still give a physical vehicle (positive added mass, damping >= 0).
    from .model import load_spec, read_params_from_spec

    if not s.vehicle.overrides:
        return
    spec = load_spec(scene=False)
    for name, data in s.vehicle.overrides:
        spec.numeric(name).data = list(data)
    try:
        read_params_from_spec(spec, s.vehicle_config())
    except ValueError as exc:
        raise obs.ObstacleError("vehicle.overrides", _one_line(str(exc))) from None


def _check_states(s: Scenario, f: ScenarioFile) -> None:
    """Start, goal, waypoints and initial position must be valid states (planner's checker)."""
    planned = s.route.planned
    # Fixed waypoints are not planned, so only the vehicle itself (no clearance) must fit.
    problem = s.planning_problem(clearance=None if planned else 0.0)
    points: list[tuple[str, FloatArray]]
    if planned:
        points = [("route.start", s.route.start), ("route.goal", s.route.goal)]
    else:
        assert s.route.waypoints is not None
        off = 1 if f.vehicle.initial.position is not None else 0
        points = [(f"route.waypoints[{i - off}]", p) for i, p in enumerate(s.route.waypoints)]
        if off:
            points[0] = ("vehicle.initial.position", s.route.waypoints[0])
    if planned and s.vehicle.initial.position is not None:
        points.append(("vehicle.initial.position", s.vehicle.initial.position))
    for loc, p in points:
        why = problem.explain_invalid_state(p)
        if why is not None:
            raise obs.ObstacleError(loc, f"{_fmt_point(p)} is {_name_obstacles(why, s)}")


def _fmt_point(p: FloatArray) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _name_obstacles(why: str, s: Scenario) -> str:
    def sub(m: re.Match[str]) -> str:
        i = int(m.group(1))
        ob = s.obstacles[i] if 0 <= i < len(s.obstacles) else None
        return m.group(0) + (f" {ob.name!r} [{ob.source}]" if ob is not None else "")

    return re.sub(r"obstacle (\d+) \(\w+\)", sub, why)


# ---- error formatting -------------------------------------------------------------------
_TYPE_NAMES = {
    "float_type": "a number",
    "float_parsing": "a number",
    "int_type": "an integer",
    "int_from_float": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "dict_type": "a table",
    "model_type": "a table",
    "model_attributes_type": "a table",
    "tuple_type": "a list",
}


def _one_line(text: str) -> str:
    return " ".join(text.split())


_UNION_MEMBER_NAMES = ("float", "int", "str", "bool", "constrained-float", "constrained-int")


def _loc_path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        # pydantic adds union members (discriminator tags, type names) to the location.
        if part in ("sphere", "box", "cylinder", "capsule", "mesh") and out.endswith("]"):
            continue
        if any(ch in part for ch in "[]()") or part in _UNION_MEMBER_NAMES:
            continue
        out += f".{part}" if out else part
    return out


def _short(value: Any) -> str:
    r = repr(value)
    return r if len(r) <= 40 else r[:37] + "..."


def _format_error(err: Mapping[str, Any]) -> str:
    kind = err["type"]
    ctx = err.get("ctx") or {}
    value = err.get("input")
    if kind == "missing":
        return "missing required key"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
        bound = next(iter(ctx.values()), "?")
        return f"must be {op} {bound}, got {_short(value)}"
    if kind == "finite_number":
        return f"must be a finite number, got {_short(value)}"
    if kind in _TYPE_NAMES:
        return (
            f"wrong type: expected {_TYPE_NAMES[kind]}, got {type(value).__name__} {_short(value)}"
        )
    if kind == "literal_error":
        return f"must be {ctx.get('expected', '?')}, got {_short(value)}"
    if kind in ("too_short", "too_long"):
        n = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        got = ctx.get("actual_length")
        return f"must have {'at least' if kind == 'too_short' else 'at most'} {n} items, got {got}"
    if kind == "union_tag_invalid":
        return f"unknown type {_short(ctx.get('tag'))} (expected {ctx.get('expected_tags')})"
    if kind == "union_tag_not_found":
        return "missing key 'type'"
    msg = str(err.get("msg", kind))
    return msg.removeprefix("Value error, ")


def _format_validation(exc: ValidationError) -> str:
    errors = exc.errors()
    # A value failing every member of a union reports once per member: the member whose type
    # matched and failed deeper (a bound, an item) says the most.
    err = min(errors, key=lambda e: (e["type"] in _TYPE_NAMES, -len(e["loc"])))
    path = _loc_path(tuple(err["loc"]))
    msg = _format_error(err)
    if ": " in msg and err["type"] == "value_error":
        # Validators name their sub-field first ("overrides.x: ..."): join it onto the path.
        sub, _, rest = msg.partition(": ")
        if re.fullmatch(r"[\w.\[\]]+", sub):
            path, msg = (f"{path}.{sub}" if path else sub), rest
    extra = len({_loc_path(tuple(e["loc"])) for e in errors}) - 1
    more = f" (and {extra} more)" if extra > 0 else ""
    return _one_line(f"{path}: {msg}{more}" if path else f"{msg}{more}")
