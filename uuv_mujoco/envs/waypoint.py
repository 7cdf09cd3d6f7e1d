"""``uuv_mujoco/WaypointTracking-v0``: follow a random 3D waypoint route in open water."""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

from ..scenario import Scenario, scenario_from_dict
from .base import UUVEnv, _append_tables
from .navigation import navigation_tables
from .world import vehicle_tables


def random_route(
    rng: np.random.Generator,
    n_waypoints: int,
    segment_length: tuple[float, float],
    max_turn_deg: float,
    max_climb_deg: float,
    depth: tuple[float, float],
) -> np.ndarray:
    """(n_waypoints + 1, 3) NED: a start at (0, 0, depth) and n legs of bounded turn and climb.

    A leg that would leave the depth band climbs the other way instead.
    """
    z0 = rng.uniform(*depth)
    pts = [np.array([0.0, 0.0, z0])]
    course = rng.uniform(-math.pi, math.pi)
    for _ in range(n_waypoints):
        course += math.radians(rng.uniform(-max_turn_deg, max_turn_deg))
        length = rng.uniform(*segment_length)
        climb = math.radians(rng.uniform(-max_climb_deg, max_climb_deg))
        horiz, dz = length * math.cos(climb), length * math.sin(climb)
        z = pts[-1][2] + dz
        if not depth[0] <= z <= depth[1]:
            z = pts[-1][2] - dz
        pts.append(pts[-1] + (horiz * math.cos(course), horiz * math.sin(course), 0.0))
        pts[-1][2] = z
    return np.array(pts)


class WaypointTrackingEnv(UUVEnv):
    """Follow a random 3D waypoint route: no obstacles but the seabed, optionally a current.

    Each episode draws a route of ``n_waypoints`` legs from a start at (0, 0, depth), and
    the workspace is its bounding box grown by ``margin`` horizontally, from the surface to
    ``margin_depth`` below the deepest waypoint (where the seabed lies).

    Args (besides ``UUVEnv``'s):
        n_waypoints: legs per route.
        segment_length: (min, max) leg length [m].
        max_turn_deg: largest course change from one leg to the next.
        max_climb_deg: largest climb or dive angle of a leg.
        depth: (min, max) depth of the waypoints [m].
        margin, margin_depth: workspace margins [m].
        start_speed: initial surge speed [m/s].

    ``reset(options={"waypoints": [[x, y, z], ...]})`` flies a given route (NED, start first).
    """

    def __init__(
        self,
        *,
        n_waypoints: int = 3,
        segment_length: Sequence[float] = (15.0, 25.0),
        max_turn_deg: float = 90.0,
        max_climb_deg: float = 15.0,
        depth: Sequence[float] = (3.0, 20.0),
        margin: float = 15.0,
        margin_depth: float = 10.0,
        start_speed: float = 0.5,
        **kwargs: Any,
    ):
        super().__init__(**kwargs)
        lo, hi = (float(v) for v in segment_length)
        dlo, dhi = (float(v) for v in depth)
        if not (n_waypoints >= 1 and 0 < lo <= hi and 0 <= dlo <= dhi and margin > 0):
            raise ValueError("WaypointTrackingEnv: needs n_waypoints >= 1, 0 < segment_length, "
                             "0 <= depth[0] <= depth[1] and margin > 0")  # fmt: skip
        self.route_args = (int(n_waypoints), (lo, hi), float(max_turn_deg),
                           float(max_climb_deg), (dlo, dhi))  # fmt: skip
        self.margin, self.margin_depth = float(margin), float(margin_depth)
        self.start_speed = float(start_speed)

    def _episode(
        self, rng: np.random.Generator, options: dict[str, Any]
    ) -> tuple[Scenario, np.ndarray, Hashable | None]:
        given = options.pop("waypoints", None)
        route = random_route(rng, *self.route_args)
        if given is not None:
            route = np.asarray(given, dtype=float)
            if route.ndim != 2 or route.shape[1] != 3 or len(route) < 2:
                raise ValueError(f"waypoints: needs (N >= 2, 3) NED points, got {route.shape}")
        lo, hi = route.min(axis=0) - self.margin, route.max(axis=0) + self.margin
        scenario = scenario_from_dict(
            {
                "name": "waypoint_tracking",
                "workspace": {
                    "x": [float(lo[0]), float(hi[0])],
                    "y": [float(lo[1]), float(hi[1])],
                    "depth": [0.0, float(route[:, 2].max()) + self.margin_depth],
                },
                "route": {"waypoints": route.tolist()},
                **vehicle_tables(self.vehicle, self.start_speed),
                "guidance": self.guidance,
                # observe="estimate": the default sensors on the EKF (reset sets their seed)
                **(navigation_tables() if self.observe == "estimate" else {}),
            },
            label="WaypointTracking-v0",
        )
        return scenario, route, None


_append_tables(WaypointTrackingEnv)
