"""Scenario files (TOML): load, validate, and freeze into a ``Scenario``.

The file schema is ``schema.ScenarioFile`` (pydantic). Loading then resolves what the schema
cannot check alone: mesh files (relative to the scenario file), the seeded random field, the
FLC parameter file, and that the start, goal and waypoints are valid states. Every failure
is a ``ScenarioError`` whose message is one line naming the file and field.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import re
import tomllib
import warnings
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from pydantic import ValidationError

from control import FuzzyController, PDController

from ..currents import CurrentError, CurrentModel, build_current
from ..perception.config import PerceptionConfig
from ..perception.schema import perception_config_from_file
from ..vehicle.model import load_spec, read_params_from_spec
from . import obstacles as obs
from . import settings as st
from .errors import FieldError, ScenarioError, ScenarioWarning, format_validation, one_line
from .navigation_schema import sensors_config_from_file, sensors_seed
from .schema import ScenarioFile
from .settings import FloatArray, Scenario, frozen_array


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
        raise ScenarioError(f"{label}: invalid TOML: {one_line(str(exc))}") from None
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
        raise ScenarioError(f"{label}: {format_validation(exc)}") from None
    try:
        scenario = _resolve(f, base_dir, label, source, default_name)
    except FieldError as exc:
        raise ScenarioError(f"{label}: {exc.loc}: {exc.message}") from None
    except RecursionError:
        raise ScenarioError(f"{label}: input nested too deeply") from None
    return dataclasses.replace(
        scenario,
        document=MappingProxyType(copy.deepcopy(dict(data))),
        rebuild=functools.partial(
            _build, base_dir=base_dir, label=label, source=source, default_name=default_name
        ),
    )


def _resolve(
    f: ScenarioFile, base_dir: Path, label: str, source: Path | None, default_name: str
) -> Scenario:
    ws = st.Workspace(
        frozen_array([f.workspace.x[0], f.workspace.y[0], f.workspace.depth[0]]),
        frozen_array([f.workspace.x[1], f.workspace.y[1], f.workspace.depth[1]]),
    )
    ini = f.vehicle.initial
    initial = st.InitialState(
        position=None if ini.position is None else frozen_array(ini.position),
        psi=None if ini.psi_deg is None else math.radians(ini.psi_deg),
        theta=math.radians(ini.theta_deg),
        u=float(ini.u),
    )
    if f.route.waypoints is not None:
        wps = [np.array(w, dtype=float) for w in f.route.waypoints]
        if initial.position is not None:
            wps.insert(0, np.array(initial.position))
        if len(wps) < 2:
            raise FieldError(
                "route.waypoints", "needs at least 2 points (or 1 with vehicle.initial.position)"
            )
        path = frozen_array(wps)
        route = st.Route(start=path[0], goal=path[-1], waypoints=path)
    else:
        route = st.Route(start=frozen_array(f.route.start), goal=frozen_array(f.route.goal))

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
    _check_planner(pl.algorithm)
    planner = st.PlannerSettings(
        algorithm=pl.algorithm,
        time_budget_s=float(pl.time_budget_s),
        max_iterations=pl.max_iterations,
        range=float(pl.range),
        goal_bias=float(pl.goal_bias),
        vehicle_radius=_vehicle_radius(f),
        clearance=float(pl.clearance),
        pitch_limit=math.radians(pl.pitch_limit_deg),
        simplify=pl.simplify,
        min_segment=float(pl.min_segment),
        tilt=pl.tilt,
        simplify_rounds=pl.simplify_rounds,
        rewire_factor=float(pl.rewire_factor),
    )
    overrides = tuple(
        (name, tuple(float(x) for x in (v if isinstance(v, list) else [v])))
        for name, v in sorted(f.vehicle.overrides.items())
    )
    scenario = Scenario(
        name=f.name or default_name,
        description=f.description,
        seed=f.seed,
        vehicle=_vehicle(f, overrides, initial),
        current=_current(f, base_dir, ws),
        workspace=ws,
        route=route,
        obstacles=tuple(records),
        planner=planner,
        guidance=_guidance(f),
        controller=_controller(f, base_dir),
        surge=st.SurgeSettings(float(f.surge.cruise_speed), f.surge.kp, f.surge.ki),
        timing=st.TimingSettings(
            float(f.timing.control_dt),
            float(f.timing.physics_dt),
            f.timing.integrator,
            float(f.timing.time_limit),
        ),
        mission=st.MissionSettings(f.mission.clearance_policy),
        source=source,
        base_dir=base_dir,
        warnings=tuple(found_warnings),
        **_navigation(f, ws),
        perception=_perception(f),
    )
    _check_vehicle(scenario)
    _check_states(scenario, f)
    for w in found_warnings:
        warnings.warn(f"{label}: {w}", ScenarioWarning, stacklevel=4)
    return scenario


def _vehicle(f: ScenarioFile, overrides: tuple, initial: st.InitialState) -> st.VehicleSettings:
    """``[vehicle]`` with the model's defaults: the uuv 5-DOF on torques, the REMUS 6-DOF on
    fins (the schema has refused the combinations a model cannot fly)."""
    v = f.vehicle
    remus = v.model == "remus100"
    dof = v.dof if v.dof is not None else (6 if remus else 5)
    actuation = v.actuation or ("fins" if remus else "torques")
    return st.VehicleSettings(dof, v.restoring, overrides, initial, v.model, actuation)


def _vehicle_radius(f: ScenarioFile) -> float:
    """The planner's radius: the file's, else 1.1 m for the uuv (the paper's set-up) and the
    REMUS hull's bounding radius (its drawn hull and fins about the body origin)."""
    if f.planner.vehicle_radius is not None:
        return float(f.planner.vehicle_radius)
    if f.vehicle.model == "remus100":
        from ..vehicle.remus_simulator import hull_radius

        return hull_radius()
    return 1.1


def _navigation(f: ScenarioFile, ws: st.Workspace) -> dict[str, Any]:
    """The sensors (simulated when [sensors] is given or the navigation needs them), their
    seed (the scenario's by default, as the current's) and the navigation settings."""
    nav = f.navigation
    try:
        sensors = sensors_config_from_file(f.sensors)
    except ValueError as exc:  # the config's own checks: "sensors.imu.grade: ..."
        loc, _, message = str(exc).partition(": ")
        raise FieldError(loc, message) from None
    if nav.source == "ekf" and sensors.imu is None:
        raise FieldError("navigation.source", '"ekf" needs an IMU ([sensors] imu)')
    if nav.source == "dead_reckoning" and (sensors.dvl is None or sensors.heading is None):
        raise FieldError(
            "navigation.source", '"dead_reckoning" needs a DVL and a heading sensor ([sensors])'
        )
    simulated = f.sensors is not None or nav.source != "truth"
    imu = sensors.imu
    if imu is not None and simulated:
        ratio = (1.0 / imu.rate_hz) / f.timing.control_dt
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise FieldError(
                "sensors.imu.rate_hz",
                f"the IMU period 1/{imu.rate_hz:g} s must be a whole multiple of "
                f"timing.control_dt {f.timing.control_dt:g} s",
            )
    fix = sensors.fix
    if fix is not None and fix.kind == "usbl":
        p = np.asarray(fix.transceiver, dtype=float)
        lo, hi = ws.bounds_min, ws.bounds_max
        if np.any(p < lo) or np.any(p > hi):
            raise FieldError(
                "sensors.fix.transceiver",
                f"{_fmt_point(p)} is outside the workspace {_fmt_point(lo)}..{_fmt_point(hi)}",
            )
    sd = nav.initial_sd
    return {
        "sensors": sensors if simulated else None,
        "sensors_seed": sensors_seed(f.sensors, f.seed),
        "navigation": st.NavigationSettings(
            nav.source,
            float(sd.position),
            float(sd.velocity),
            math.radians(sd.attitude_deg),
            math.radians(sd.heading_deg),
        ),
    }


def _perception(f: ScenarioFile) -> PerceptionConfig:
    """``[perception]``; the config's own checks name the field (``perception.resolution``)."""
    try:
        config = perception_config_from_file(f.perception)
    except ValueError as exc:
        loc, _, message = str(exc).partition(": ")
        raise FieldError(loc, message) from None
    if config.active and f.route.waypoints is not None:
        raise FieldError("perception.map", f'"{config.map}" needs a planned route (start, goal)')
    return config


def _check_planner(algorithm: str) -> None:
    if not algorithm.startswith("ompl:"):
        return
    from planning.ompl_backend import check_name

    try:
        check_name(algorithm.removeprefix("ompl:"))
    except (ImportError, ValueError) as exc:  # OMPL missing (names the extra), or no such planner
        raise FieldError("planner.algorithm", one_line(str(exc))) from None


def _guidance(f: ScenarioFile) -> st.GuidanceSettings:
    g = f.guidance
    options = {k: getattr(g, k) for k in ("sigma", "sigma_vertical", "gamma", "gamma_vertical",
               "on_switch") if getattr(g, k) is not None}  # fmt: skip
    for key in ("beta_max", "alpha_max"):
        deg = getattr(g, f"{key}_deg")
        if deg is not None:
            options[key] = math.radians(deg)
    mode = g.mode or ("point" if g.law == "los" else "lookahead")
    return st.GuidanceSettings(
        mode,
        float(g.acceptance_radius),
        float(g.lookahead),
        g.switch_on_pass,
        law=g.law,
        lookahead_vertical=None if g.lookahead_vertical is None else float(g.lookahead_vertical),
        law_options=MappingProxyType(options),
    )


def _current(f: ScenarioFile, base_dir: Path, ws: st.Workspace) -> CurrentModel:
    try:
        return build_current(f.current, base_dir, ws.bounds_min, ws.bounds_max, f.seed,
                             time_limit=float(f.timing.time_limit))  # fmt: skip
    except CurrentError as exc:
        raise FieldError(exc.loc, exc.message) from None


def _controller(f: ScenarioFile, base_dir: Path) -> st.ControllerSettings:
    c = f.controller
    if c.params_file is not None:
        path = base_dir / c.params_file
        loc = "controller.params_file"
        try:
            tables = json.loads(path.read_text())
        except FileNotFoundError:
            raise FieldError(loc, f"file not found: {path}") from None
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise FieldError(loc, f"cannot read {path}: {one_line(str(exc))}") from None
        if not (
            isinstance(tables, dict)
            and all(isinstance(tables.get(k), dict) for k in ("pitch", "yaw"))
        ):
            raise FieldError(loc, f"{path} must be a JSON object with 'pitch' and 'yaw' tables")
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
            raise FieldError(where, one_line(str(exc))) from None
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
    return st.ControllerSettings(c.type, flc["pitch"], flc["yaw"], pd["pitch"], pd["yaw"])


def _check_vehicle(s: Scenario) -> None:
    # Overrides must still give a physical vehicle (positive added mass, damping >= 0).

    if not s.vehicle.overrides:
        return
    spec = load_spec(scene=False)
    for name, data in s.vehicle.overrides:
        spec.numeric(name).data = list(data)
    try:
        read_params_from_spec(spec, s.vehicle_config())
    except ValueError as exc:
        raise FieldError("vehicle.overrides", one_line(str(exc))) from None


def _check_states(s: Scenario, f: ScenarioFile) -> None:
    """Start, goal, waypoints and initial position must be valid states (planner's checker)."""
    planned = s.route.planned
    lo, hi = s.centre_depth_bounds()
    if lo > hi:
        raise FieldError(
            "workspace.depth",
            f"{s.workspace.min_depth:g}..{s.workspace.seabed_depth:g} m leaves no depth for a "
            f"vehicle of planner.vehicle_radius {s.planner.vehicle_radius:g} m",
        )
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
    r = s.planner.vehicle_radius
    ws = s.workspace
    for loc, p in points:
        if ws.min_depth <= float(p[2]) <= ws.seabed_depth and not lo <= float(p[2]) <= hi:
            edge = "surface" if p[2] < lo else "seabed"
            raise FieldError(
                loc,
                f"{_fmt_point(p)} is within planner.vehicle_radius {r:g} m of the {edge} "
                f"(the centre must be at depth {lo:g}..{hi:g} m)",
            )
        why = problem.explain_invalid_state(p)
        if why is not None and float(p[2]) < ws.min_depth:
            why = (
                f"outside bounds: depth {p[2]:.3f} m shallower than minimum depth {ws.min_depth:g}"
            )
        elif why is not None and float(p[2]) > ws.seabed_depth:
            why = f"outside bounds: depth {p[2]:.3f} m below seabed depth {ws.seabed_depth:g}"
        if why is not None:
            raise FieldError(loc, f"{_fmt_point(p)} is {_name_obstacles(why, s)}")


def _fmt_point(p: FloatArray) -> str:
    return "(" + ", ".join(f"{v:g}" for v in p) + ")"


def _name_obstacles(why: str, s: Scenario) -> str:
    def sub(m: re.Match[str]) -> str:
        i = int(m.group(1))
        ob = s.obstacles[i] if 0 <= i < len(s.obstacles) else None
        return m.group(0) + (f" {ob.name!r} [{ob.source}]" if ob is not None else "")

    return re.sub(r"obstacle (\d+) \(\w+\)", sub, why)
