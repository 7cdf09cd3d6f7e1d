"""One episode's world: the scenario's composed scene in a ``Simulator``, its route, its rules.

The same pieces as a mission's ``Flight``: ``compose_spec`` puts the obstacles and the seabed
into the scene, every static colliding geom counts as an obstacle, and the workspace is left
once the hull's bounding sphere is wholly outside the box.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from ..errors import UserInputError
from ..scenario import Scenario
from ..scenario.scene import compose_spec
from ..vehicle.hydrodynamics import HydroParams
from ..vehicle.model import (
    ACTUATORS,
    VehicleConfig,
    hull_bounding_radius,
    load_spec,
    read_params_from_spec,
)
from ..vehicle.remus_simulator import RemusSimulator, allocator_from_model, load_remus_spec
from ..vehicle.simulator import Simulator

# MJCF numerics that the coefficient randomisation rewrites (see ``scaled_overrides``).
_SCALED = ("hydro_mass_total", "hydro_damping_linear", "hydro_damping_quadratic")


class World:
    """The simulator and route of one scenario; ``waypoints`` is (N, 3) NED, the start first."""

    def __init__(
        self,
        scenario: Scenario,
        waypoints: np.ndarray,
        config: VehicleConfig,
        sim: Simulator | None = None,
    ):
        """``sim``: a simulator that already holds this scenario's scene (scene_reuse.py);
        by default the scene is composed and compiled."""
        self.scenario = scenario
        try:
            if sim is None and scenario.vehicle.model == "remus100":  # through its fins
                spec = compose_spec(scenario, spec=load_remus_spec())
                sim = RemusSimulator(config, scenario.timing.control_dt, spec=spec)
            elif sim is None:
                sim = Simulator(config, scenario.timing.control_dt, spec=compose_spec(scenario))
            self.sim = sim
        except ValueError as exc:  # MuJoCo's compiler on what the scenario put in the scene
            msg = " ".join(str(exc).split())
            raise UserInputError(
                f"{scenario.label}: MuJoCo cannot build the scene: {msg}"
            ) from None
        model = self.sim.model
        static = (model.geom_bodyid == 0) & (
            (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        )
        self.obstacle_geoms = frozenset(int(g) for g in np.flatnonzero(static))
        self.radius = hull_bounding_radius(model)
        ws = scenario.workspace
        self.lo = tuple(float(v) - self.radius for v in ws.bounds_min)
        self.hi = tuple(float(v) + self.radius for v in ws.bounds_max)
        self.depth_range = (ws.min_depth, ws.seabed_depth)
        self.points = np.asarray(waypoints, dtype=float)
        seg = self._seg = np.diff(self.points, axis=0)
        self._len2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12)
        self.lengths = np.linalg.norm(seg, axis=1)
        # Route length still ahead after the end of segment i (the segments past it).
        self.after = np.concatenate([np.cumsum(self.lengths[::-1])[::-1][1:], [0.0]])
        horiz = np.hypot(seg[:, 0], seg[:, 1])
        self.courses = np.where(horiz > 1e-9, np.arctan2(seg[:, 1], seg[:, 0]), 0.0)

    @property
    def length(self) -> float:
        return float(self.lengths.sum())

    def close(self) -> None:
        self.sim.close()

    def outside(self, x: float, y: float, z: float) -> bool:
        lo, hi = self.lo, self.hi
        return not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2])

    def obstacle_hit(self, contacts: list[tuple[float, int, int]]) -> str | None:
        """The name of the first obstacle geom among the substep contacts, or None."""
        for _, g1, g2 in contacts:
            for g in (g1, g2):
                if g in self.obstacle_geoms:
                    return self.sim.model.geom(g).name or f"geom {g}"
        return None

    def remaining(self, pos: tuple[float, float, float], segment: int) -> float:
        """Route length left past ``pos``'s projection on ``segment`` (0 at the goal)."""
        a, b = self.points[segment], self.points[segment + 1]
        d = b - a
        L2 = float(d @ d)
        u = 0.0 if L2 <= 0.0 else float(np.clip((np.asarray(pos) - a) @ d / L2, 0.0, 1.0))
        return (1.0 - u) * float(self.lengths[segment]) + float(self.after[segment])

    def cross_track(self, pos: tuple[float, float, float]) -> float:
        """Distance to the nearest segment of the route, as ``distance_to_polyline`` (the
        mission metrics) measures it; inlined for one point, several times faster."""
        a, d = self.points[:-1], self._seg
        rel = np.asarray(pos) - a
        t = np.clip(np.einsum("ij,ij->i", rel, d) / self._len2, 0.0, 1.0)
        off = rel - t[:, None] * d
        return math.sqrt(float(np.min(np.einsum("ij,ij->i", off, off))))

    def initial_heading(self) -> float:
        d = self.points[1] - self.points[0]
        return math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 1e-9 else 0.0


VEHICLES = ("uuv", "remus100")
REMUS_CRUISE = 1.5  # m/s: the REMUS's environments cruise here; its action ranges hold here


def check_vehicle(vehicle: object) -> str:
    if not isinstance(vehicle, str) or vehicle not in VEHICLES:
        raise ValueError(f"vehicle: one of 'uuv', 'remus100', got {vehicle!r}")
    return vehicle


def check_episode(scenario: Scenario, vehicle: str, damping: float, added_mass: float) -> None:
    """The episode's scenario flies the environment's vehicle (its action ranges are that
    vehicle's); the REMUS's coefficients are not randomised."""
    if scenario.vehicle.model != vehicle:
        raise UserInputError(
            f"{scenario.label}: vehicle.model: {scenario.vehicle.model!r}, but this environment "
            f"flies vehicle={vehicle!r} (make it with vehicle={scenario.vehicle.model!r})"
        )
    if vehicle == "remus100" and (damping, added_mass) != (1.0, 1.0):
        raise ValueError(
            "coefficient_range, coefficient_scale: the remus100's coefficients are not "
            "randomised (leave them at 0 and None)"
        )


def vehicle_tables(vehicle: str, start_speed: float) -> dict[str, Any]:
    """An environment's own episodes' scenario tables for ``vehicle``: the REMUS cruises at
    ``REMUS_CRUISE`` (at the paper's 0.7 m/s its fins give a fifth of the moment)."""
    initial = {"initial": {"u": start_speed}}
    if vehicle == "uuv":
        return {"vehicle": initial}
    return {"vehicle": {"model": vehicle, **initial}, "surge": {"cruise_speed": REMUS_CRUISE}}


def action_ranges(vehicle: str = "uuv") -> tuple[tuple[float, float], ...]:
    """(min, max) of the surge force, pitch and yaw moment an action spans: the uuv's
    actuator ranges; on the REMUS the propeller's force range at rest and the largest
    moments its fins give at ``REMUS_CRUISE`` (the allocation turns them into fin angles)."""
    return actuator_ranges() if vehicle == "uuv" else remus_ranges()


@lru_cache(maxsize=1)
def remus_ranges() -> tuple[tuple[float, float], ...]:
    alloc = allocator_from_model(load_remus_spec().compile())
    pitch, yaw = alloc.moment_limits(REMUS_CRUISE)
    lo, hi = alloc.surge_limits(0.0)
    return ((float(lo), float(hi)), (-float(pitch), float(pitch)), (-float(yaw), float(yaw)))


def surge_loop(scenario: Scenario, sim: Simulator | RemusSimulator, config: VehicleConfig):
    """The autopilot's speed loop for ``sim``: on fins the propeller's plant (its force range
    follows the speed: ``sim.surge_limits``), else the nominal drag of ``config``."""
    if isinstance(sim, RemusSimulator):
        return scenario.surge.build(**sim.surge_plant())
    p = nominal_params(config)  # the loop knows the nominal drag, not the drawn one
    lo, hi = sim.ctrl_range[0]
    xu, xuu = p.damping_linear[0], p.damping_quadratic[0]
    return scenario.surge.build(tau_min=float(lo), tau_max=float(hi), xu=xu, xuu=xuu)


@lru_cache(maxsize=1)
def actuator_ranges() -> tuple[tuple[float, float], ...]:
    """(min, max) of the surge force, pitch torque and yaw torque, as the MJCF declares them."""
    spec = load_spec(scene=False)
    return tuple((float(a), float(b)) for a, b in (spec.actuator(n).ctrlrange for n in ACTUATORS))


@lru_cache(maxsize=32)
def nominal_params(config: VehicleConfig) -> HydroParams:
    """The coefficients ``config`` builds (its overrides applied), without compiling."""
    spec = load_spec(scene=False)
    for name, data in config.overrides:
        spec.numeric(name).data = list(data)
    return read_params_from_spec(spec, config)


def scaled_overrides(
    config: VehicleConfig, damping: float, added_mass: float
) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """``config``'s overrides with the damping and the translational added mass scaled.

    Both damping rows (linear and quadratic) are multiplied by ``damping``; the added mass
    m11 - m, m22 - m, m33 - m by ``added_mass``. The rotational added inertia lives in the
    hull's MJCF inertia (see the model card) and is left as it is.
    """
    if damping == 1.0 and added_mass == 1.0:
        return config.overrides
    p = nominal_params(config)
    total = tuple(
        r + (added_mass if i < 3 else 1.0) * a
        for i, (r, a) in enumerate(zip(p.rigid, p.added_mass, strict=True))
    )
    new = {
        "hydro_mass_total": total,
        "hydro_damping_linear": tuple(damping * c for c in p.damping_linear),
        "hydro_damping_quadratic": tuple(damping * c for c in p.damping_quadratic),
    }
    kept = tuple((k, v) for k, v in config.overrides if k not in _SCALED)
    return tuple(sorted(kept + tuple((k, tuple(float(x) for x in v)) for k, v in new.items())))
