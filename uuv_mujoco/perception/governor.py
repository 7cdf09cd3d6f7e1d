"""The speed governor: fly no faster than the sonar has seen the way ahead to be free.

The fan is 120 x 20 deg: a cell 1 m above the track is in it only beyond 5.7 m, so after a
sharp turn, or round the corner of an obstacle, the corridor just ahead may never have been
looked at, and an obstacle there is first seen when the hull is nearly on it. At each ping
the governor walks the route still to fly (the vehicle, then the waypoints) and finds how
far its corridor (a tube of the planner's ``vehicle_radius``) holds only observed cells:
cells a beam carved, cells holding a return (an occupied cell blocks the route, which the
replanner handles), cells along a beam that returned nothing (open water to the fan's
maximum range: the map does not carve those, so that a dropout cannot clear a wall, but a
dropout here only lets the vehicle on at speed beside the wall its neighbouring beams mark)
and cells the hull has itself flown through. The surge set-point is then

    u_d = clip(seen / reaction_s, crawl_speed, cruise_speed)

where ``reaction_s`` is the time to notice, replan and turn away (one ping, the replan
budget and a quarter turn at the hull's yaw rate) and ``crawl_speed`` keeps the vehicle
creeping on past what the fan has not yet looked at: cells just above and below the track,
nearer than the fan opens (1 m off it, nearer than 5.7 m), no ping from here can see, and
only the hull's own passage (or a look from farther back) marks them. After a sharp turn
the vehicle so creeps the first 6 m of the new way unless it had looked along it before.
Stopping is not the bound: the surge loop stops the hull from 0.7 m/s in 0.28 m (measured:
u_d = 0 at 0.70 m/s in open water), far inside the seen distance at any speed it allows.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .occupancy import OccupancyMap

FloatArray = NDArray[np.float64]

HORIZON_M = 20.0  # m: seen farther than this along the route, the governor does not bind
QUARTER_TURN_S = 4.5  # s: a 90 deg turn at the hull's yaw rate (about 20 deg/s, measured)
CRAWL_FRACTION = 0.25  # of the cruise speed: the least the governor commands


def ball_offsets(radius_cells: float) -> NDArray[np.int64]:
    """Integer cell offsets whose centres lie within ``radius_cells`` of the origin cell's."""
    r = math.ceil(radius_cells)
    g = np.arange(-r, r + 1)
    d = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return d[(d * d).sum(axis=1) <= radius_cells * radius_cells + 1e-9]


def route_samples(here: ArrayLike, route: ArrayLike, step: float, horizon: float) -> FloatArray:
    """Points every ``step`` m along here -> route[0] -> ... up to ``horizon`` m (here first)."""
    P = np.vstack([np.asarray(here, dtype=float).reshape(1, 3), np.asarray(route, dtype=float)])
    seg = np.diff(P, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    s_end = np.concatenate([[0.0], np.cumsum(lengths)])
    s = np.arange(0.0, min(horizon, float(s_end[-1])) + 1e-9, step)
    i = np.clip(np.searchsorted(s_end, s, side="right") - 1, 0, len(seg) - 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(lengths[i] > 0, (s - s_end[i]) / lengths[i], 0.0)
    return P[i] + f[:, None] * seg[i]


class SpeedGovernor:
    """The seen-free distance along the route, and the surge speed it allows."""

    def __init__(
        self,
        grid: OccupancyMap,
        tube_radius: float,
        cruise_speed: float,
        reaction_s: float,
        crawl_fraction: float = CRAWL_FRACTION,
        horizon: float = HORIZON_M,
    ):
        if not tube_radius > 0 or not cruise_speed > 0 or not reaction_s > 0:
            raise ValueError("tube_radius, cruise_speed and reaction_s must be > 0")
        self.grid = grid
        self.tube_radius = float(tube_radius)
        self.cruise_speed = float(cruise_speed)
        self.reaction_s = float(reaction_s)
        self.crawl_speed = crawl_fraction * self.cruise_speed
        self.horizon = float(horizon)
        self._ball = ball_offsets(self.tube_radius / grid.resolution)
        self.flown = np.zeros(grid.shape, dtype=bool)  # the hull has been in them
        self.open = np.zeros(grid.shape, dtype=bool)  # a beam with no return crossed them
        self.seen_m = math.inf  # the last ping's seen distance
        self.speed = self.cruise_speed  # the last ping's allowed speed

    def _cells_near(self, points: FloatArray) -> NDArray[np.int64]:
        """(n, k, 3) cells of the tube ball about each point, clipped into the grid."""
        c = self.grid.cell_of(points)[:, None, :] + self._ball[None, :, :]
        return np.clip(c, 0, np.array(self.grid.shape) - 1)

    def mark_flown(self, p: ArrayLike) -> None:
        """The hull is at ``p``: the cells of its tube ball are free, seen or not."""
        c = self._cells_near(np.asarray(p, dtype=float).reshape(1, 3)).reshape(-1, 3)
        self.flown[tuple(c.T)] = True

    def carve_open(self, origin: ArrayLike, directions: ArrayLike, reach: float) -> None:
        """Beams from ``origin`` along ``directions`` returned nothing within ``reach`` m."""
        D = np.atleast_2d(np.asarray(directions, dtype=float))
        if len(D) == 0:
            return
        o = np.asarray(origin, dtype=float)
        ends = o + min(reach, self.horizon + 2.0 * self.tube_radius) * D
        c = np.vstack([self.grid.ray_cells(o, ends), self.grid.cell_of(ends)])
        inside = np.all((c >= 0) & (c < np.array(self.grid.shape)), axis=1)
        self.open[tuple(c[inside].T)] = True

    def seen_distance(self, here: ArrayLike, route: ArrayLike) -> float:
        """How far along the route (m) every cell of its tube has been observed."""
        step = 0.5 * self.grid.resolution
        S = route_samples(here, route, step, self.horizon)
        c = self._cells_near(S)
        idx = tuple(np.moveaxis(c, -1, 0))
        seen = (self.grid.logodds[idx] != 0) | self.flown[idx] | self.open[idx]
        ok = seen.all(axis=1)
        if ok.all():  # seen to the horizon, or to the goal
            return math.inf
        return step * max(int(np.argmin(ok)) - 1, 0)

    def update(self, here: ArrayLike, route: ArrayLike) -> float:
        """The surge set-point allowed at this ping (m/s)."""
        self.mark_flown(here)
        self.seen_m = self.seen_distance(here, route)
        v = self.seen_m / self.reaction_s
        self.speed = float(min(self.cruise_speed, max(self.crawl_speed, v)))
        return self.speed
