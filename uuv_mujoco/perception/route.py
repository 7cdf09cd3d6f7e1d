"""Route geometry for the replanner: how far the way on is off the heading, the turn at a
waypoint, and greedy string pulling of a path to a deadline."""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from planning import PlanningProblem

FloatArray = NDArray[np.float64]


def heading_off_deg(psi: float, here: FloatArray, route: FloatArray) -> float:
    """How far (deg) the horizontal way to the route's first point is off the heading."""
    if len(route) == 0:
        return 0.0
    dx, dy = float(route[0][0] - here[0]), float(route[0][1] - here[1])
    if math.hypot(dx, dy) < 1e-9:
        return 0.0
    off = math.atan2(dy, dx) - psi
    return abs(math.degrees(math.atan2(math.sin(off), math.cos(off))))


def turn_deg(a: FloatArray, b: FloatArray, c: FloatArray) -> float:
    """The turn at b of the horizontal way a -> b -> c (deg; 0 straight on, 180 back)."""
    u, v = (b - a)[:2], (c - b)[:2]
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    return math.degrees(math.acos(max(-1.0, min(1.0, float(u @ v) / (nu * nv)))))


def shortcut(path: FloatArray, problem: PlanningProblem, deadline: float = math.inf) -> FloatArray:
    """Greedy string pulling: from each kept point, on to the farthest point of the path it
    has a valid straight motion to. At most n^2 / 2 motion checks (milliseconds), where the
    planner's own simplification took up to 0.2 s here, beyond the replan budget. Past
    ``deadline`` (``time.perf_counter``) the rest of the path is kept as it is (its motions
    are valid already), so the shortening never overruns the replan's budget."""
    out, i, last = [path[0]], 0, len(path) - 1
    while i < last:
        if time.perf_counter() >= deadline:
            out.extend(path[i + 1 :])
            break
        j = last
        while j > i + 1 and not problem.is_motion_valid(path[i], path[j]):
            j -= 1
            if time.perf_counter() >= deadline:
                j = i + 1
        out.append(path[j])
        i = j
    return np.asarray(out)
