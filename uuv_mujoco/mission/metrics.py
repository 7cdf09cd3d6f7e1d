"""Mission metrics from the log, the plan and the events."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..scenario.obstacles import planning_world
from .log import MissionLog
from .result import MissionEvent

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .routing import RoutePlan

SATURATION_TOL = 1e-6


def mission_metrics(
    scenario: Scenario,
    plan: RoutePlan,
    log: MissionLog,
    events: list[MissionEvent],
    ctrl_limits: tuple[float, float, float],
) -> dict[str, Any]:
    data = log.data
    n_wp = len(plan.waypoints) - 1
    reached = [
        {"index": int(e.detail["index"]), "time": float(e.time)}
        for e in events
        if e.kind == "waypoint"
    ]
    contacts = [
        {"time": float(e.time), "geom": e.detail["geom"]} for e in events if e.kind == "contact"
    ]
    ending = next(
        (e.kind for e in reversed(events) if e.kind in ("done", "time_limit", "diverged")),
        "time_limit",
    )
    pos = data[:, 1:4]
    flown = float(np.linalg.norm(np.diff(pos, axis=0), axis=1).sum()) if len(pos) > 1 else 0.0
    xte = distance_to_polyline(pos, plan.waypoints)
    tau5, tau6 = data[:, 12], data[:, 13]
    sat = (np.abs(tau5) >= ctrl_limits[1] - SATURATION_TOL) | (
        np.abs(tau6) >= ctrl_limits[2] - SATURATION_TOL
    )
    clearance = min_clearance(scenario, pos)
    success = ending == "done" and len(reached) == n_wp and not contacts
    failure = None
    if not success:
        if contacts:
            failure = f"contact with {contacts[0]['geom']} at t = {contacts[0]['time']:.2f} s"
        elif ending == "diverged":
            failure = "simulation diverged"
        elif ending == "time_limit":
            failure = f"time limit: {len(reached)} of {n_wp} waypoints reached"
        else:
            failure = f"{len(reached)} of {n_wp} waypoints reached"
    return {
        "success": bool(success),
        "failure": failure,
        "ending": ending,
        "waypoints_total": n_wp,
        "waypoints_reached": reached,
        "mission_time": float(data[-1, 0]) if len(data) else 0.0,
        "path_length_flown": flown,
        "path_length_planned": float(plan.cost),
        "cross_track_rms": float(np.sqrt(np.mean(xte**2))) if len(xte) else 0.0,
        "cross_track_max": float(np.max(xte)) if len(xte) else 0.0,
        "min_clearance": clearance,
        "contacts": len(contacts),
        "contact_events": contacts,
        "torque_saturation_fraction": float(np.mean(sat)) if len(sat) else 0.0,
        "torque_saturation_fraction_pitch": float(
            np.mean(np.abs(tau5) >= ctrl_limits[1] - SATURATION_TOL)
        )
        if len(sat)
        else 0.0,
        "torque_saturation_fraction_yaw": float(
            np.mean(np.abs(tau6) >= ctrl_limits[2] - SATURATION_TOL)
        )
        if len(sat)
        else 0.0,
        "theta_max_abs": float(np.max(np.abs(data[:, 4]))) if len(data) else 0.0,
        "control_steps": len(data),
    }


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Cross-track error: each point's distance to the nearest segment of the planned path.

    (The guidance's own cross_track column is to the active segment only, which jumps by up
    to the acceptance radius at each waypoint switch.)
    """
    if len(points) == 0 or len(polyline) < 2:
        return np.zeros(len(points))
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    t = np.einsum("nmk,mk->nm", points[:, None, :] - a[None], ab) / np.maximum(
        np.einsum("mk,mk->m", ab, ab), 1e-12
    )
    closest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)


def min_clearance(scenario: Scenario, positions: np.ndarray, stride: int = 5) -> float | None:
    """Least distance from the hull's bounding sphere to any obstacle along the flown path.

    The bounding sphere (the planner's vehicle radius) encloses the hull at any attitude,
    so a positive value is a guarantee, not an estimate. Every ``stride``-th step is
    checked, plus the last.
    """
    if not scenario.obstacles or len(positions) == 0:
        return None
    world = planning_world(scenario.obstacles)
    idx = np.unique(np.concatenate([np.arange(0, len(positions), stride), [len(positions) - 1]]))
    d = world.distances(positions[idx])
    return float(np.min(d) - scenario.planner.vehicle_radius)
