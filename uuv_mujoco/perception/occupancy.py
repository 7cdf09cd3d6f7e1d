"""A log-odds occupancy map of sonar returns, with free space carved along each beam.

A dense numpy grid over the workspace (grown by two cells): the workspace is bounded and
known before the flight, so a flat array indexed by cell is the cheapest voxel set there is
(the paper mission's 120 x 80 x 15 m at 0.5 m is 1.2 M cells, 4.6 MB of float32).
docs/perception.md compares it with OctoMap.

The update is OctoMap's ``insertPointCloud``: per scan, every cell a beam passes through
before its return gets the miss log-odds once, every cell holding a return the hit log-odds
once (a hit wins over a miss in the same scan), clamped. Beams that return nothing carve
nothing: a dropout must not clear a wall. Returns the planner already knows of (the seabed
and the water surface; the caller says which) are kept apart (``boundary``).

Traversal is exact (Amanatides-Woo, vectorised): the crossings of each ray with the grid
planes, sorted per ray; the cell between two successive crossings is the one the ray is in.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planning import World

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# OctoMap's defaults: P(hit) 0.7, P(miss) 0.4, clamped to [0.12, 0.97].
L_HIT = math.log(0.7 / 0.3)
L_MISS = math.log(0.4 / 0.6)
L_MIN = math.log(0.12 / 0.88)
L_MAX = math.log(0.97 / 0.03)
MARGIN_CELLS = 2
MAX_GROUPS = 32  # map meshes in the World before they are merged into one


class OccupancyMap:
    """Cells of edge ``resolution`` over [bounds_min, bounds_max] (NED), grown by two cells."""

    def __init__(self, bounds_min: ArrayLike, bounds_max: ArrayLike, resolution: float):
        if not resolution > 0:
            raise ValueError(f"resolution must be > 0, got {resolution}")
        self.resolution = float(resolution)
        lo = np.asarray(bounds_min, dtype=float) - MARGIN_CELLS * self.resolution
        hi = np.asarray(bounds_max, dtype=float) + MARGIN_CELLS * self.resolution
        self.origin = lo
        self.shape = tuple(int(v) for v in np.ceil((hi - lo) / self.resolution))
        self.logodds = np.zeros(self.shape, dtype=np.float32)
        self.obstacle = np.zeros(self.shape, dtype=bool)  # hit by an obstacle's return
        self.boundary = np.zeros(self.shape, dtype=bool)  # hit by the seabed's or surface's
        self._strides = np.array([self.shape[1] * self.shape[2], self.shape[2], 1])
        self.scans = 0
        self.pending: list[IntArray] = []  # flat indices of cells newly occupied, per scan

    # ---- cells --------------------------------------------------------------------------
    def cell_of(self, points: ArrayLike) -> IntArray:
        """(n, 3) integer cell indices of NED points (may lie outside the grid)."""
        return np.floor((np.asarray(points, dtype=float) - self.origin) / self.resolution).astype(
            np.int64
        )

    def centres(self, cells: IntArray) -> FloatArray:
        return self.origin + (np.asarray(cells) + 0.5) * self.resolution

    def _flat(self, cells: IntArray) -> IntArray:
        """Flat indices of the cells inside the grid (the others dropped)."""
        inside = np.all((cells >= 0) & (cells < np.array(self.shape)), axis=1)
        return cells[inside] @ self._strides

    def ray_cells(self, origin: ArrayLike, ends: ArrayLike) -> IntArray:
        """(m, 3) cells each segment origin -> end passes through before its end cell."""
        g0 = (np.asarray(origin, dtype=float) - self.origin) / self.resolution
        g1 = (np.atleast_2d(np.asarray(ends, dtype=float)) - self.origin) / self.resolution
        g0 = np.broadcast_to(g0, g1.shape)
        if len(g1) == 0:
            return np.zeros((0, 3), dtype=np.int64)
        d = g1 - g0
        c0, c1 = np.floor(g0), np.floor(g1)
        count = np.abs(c1 - c0).astype(np.int64)
        k_max = int(count.max(initial=0))
        if k_max == 0:
            return np.zeros((0, 3), dtype=np.int64)
        k = np.arange(1, k_max + 1)
        ts = [np.zeros((len(g1), 1)), np.ones((len(g1), 1))]
        with np.errstate(divide="ignore", invalid="ignore"):
            for a in range(3):
                step = np.sign(d[:, a : a + 1])
                # Planes crossed: c0 + 1, c0 + 2, ... going up; c0, c0 - 1, ... going down.
                planes = c0[:, a : a + 1] + np.where(step > 0, k, 1 - k)
                t = (planes - g0[:, a : a + 1]) / d[:, a : a + 1]
                ts.append(np.where(k[None, :] <= count[:, a : a + 1], t, np.inf))
        t = np.sort(np.concatenate(ts, axis=1), axis=1)
        t0, t1 = t[:, :-1], t[:, 1:]
        # Segments before the one that ends at t = 1 (the end cell), none of zero length.
        with np.errstate(invalid="ignore"):  # inf - inf past a ray's last crossing
            keep = (t1 < 1.0) & (t1 - t0 > 1e-12)
        rows, cols = np.nonzero(keep)
        mid = 0.5 * (t0[rows, cols] + t1[rows, cols])
        return np.floor(g0[rows] + mid[:, None] * d[rows]).astype(np.int64)

    # ---- updates ------------------------------------------------------------------------
    def insert(
        self, origin: ArrayLike, points: ArrayLike, boundary: ArrayLike | None = None
    ) -> int:
        """One scan from ``origin``: NaN rows are beams with no return. Returns the number of
        cells that became occupied obstacle cells."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        ok = ~np.isnan(P).any(axis=1)
        is_boundary = (np.zeros(len(P), bool) if boundary is None else np.asarray(boundary, bool))[
            ok
        ]
        P = P[ok]
        self.scans += 1
        cells = self.cell_of(P)
        inside = np.all((cells >= 0) & (cells < np.array(self.shape)), axis=1)
        hit = cells[inside] @ self._strides
        occ = np.unique(hit)
        free = np.setdiff1d(self._flat(self.ray_cells(origin, P)), occ)
        flat, obst = self.logodds.reshape(-1), self.obstacle.reshape(-1)
        was = (flat[occ] > 0) & obst[occ]
        flat[free] = np.maximum(flat[free] + L_MISS, L_MIN)
        flat[occ] = np.minimum(flat[occ] + L_HIT, L_MAX)
        b = is_boundary[inside]
        self.obstacle.reshape(-1)[hit[~b]] = True
        self.boundary.reshape(-1)[hit[b]] = True
        new = occ[(flat[occ] > 0) & obst[occ] & ~was]
        self.pending.append(new)
        return len(new)

    # ---- queries ------------------------------------------------------------------------
    def occupied(self) -> NDArray[np.bool_]:
        return self.logodds > 0

    def free(self) -> NDArray[np.bool_]:
        return self.logodds < 0

    def occupied_obstacles(self) -> NDArray[np.bool_]:
        """Occupied cells that an obstacle's return hit (the seabed's and surface's aside)."""
        return (self.logodds > 0) & self.obstacle

    def occupied_centres(self, obstacles_only: bool = True) -> FloatArray:
        mask = self.occupied_obstacles() if obstacles_only else self.occupied()
        return self.centres(np.argwhere(mask))

    def to_npz_fields(self) -> dict[str, np.ndarray]:
        """What ``map.npz`` holds: occupied cell centres (NED) by kind, and the resolution."""
        occ = self.occupied()
        return {
            "occupied_centres": self.centres(np.argwhere(occ & self.obstacle)),
            "boundary_centres": self.centres(np.argwhere(occ & self.boundary & ~self.obstacle)),
            "free_cells": np.array(int(self.free().sum())),
            "resolution": np.array(self.resolution),
            "origin": self.origin.copy(),
            "shape": np.array(self.shape),
        }


def surface_mesh(mask: NDArray[np.bool_]) -> tuple[IntArray, IntArray]:
    """The faces of ``mask``'s cells that no other cell of it covers, as triangles.

    Returns (vertices in cell units, (m, 3) faces). Vertices are not shared between cell
    faces, so the mesh never reads as closed: fcl tests it as a surface, which is what a
    sonar sees (a region's inside is unknown, and every path from outside crosses the
    surface first).
    """
    pad = np.pad(mask, 1)
    quads = []
    for axis in range(3):
        for step in (-1, 1):
            nb = np.roll(pad, -step, axis=axis)
            cells = np.argwhere(pad & ~nb) - 1  # back to unpadded indices
            if len(cells) == 0:
                continue
            u, v = [a for a in range(3) if a != axis]
            base = cells.astype(np.int64).copy()
            base[:, axis] += 1 if step > 0 else 0  # the face's plane
            corners = np.repeat(base[:, None, :], 4, axis=1)
            corners[:, 1, u] += 1
            corners[:, 2, u] += 1
            corners[:, 2, v] += 1
            corners[:, 3, v] += 1
            quads.append(corners)
    if not quads:
        return np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64)
    q = np.concatenate(quads)
    n = len(q)
    vertices = q.reshape(-1, 3)
    i = 4 * np.arange(n)[:, None]
    faces = np.concatenate([i + np.array([0, 1, 2]), i + np.array([0, 2, 3])])
    return vertices, faces


class MapWorld:
    """A planner World: the obstacles known before the start plus the map's obstacle cells.

    The occupied cells' exposed faces are one fcl triangle mesh (``surface_mesh``), so the
    planner's swept-capsule checks stay exact against the cells and run in fcl's own BVH:
    as separate boxes, a capsule met ~100 broad-phase candidates, each a Python callback.
    A cell once added stays (static obstacles: a later miss through it is more likely a
    grazing beam than a wall that left).
    """

    def __init__(self, grid: OccupancyMap, base: Callable[[], World] = World):
        self.grid = grid
        self.base = base
        self.world = base()
        self.committed = np.zeros(grid.shape, dtype=bool)
        self.triangles = 0
        self.groups = 0  # meshes added since the last whole-map merge

    def sync(self) -> int:
        """Add the newly occupied obstacle cells; returns how many were added."""
        g = self.grid
        if not g.pending:
            return 0
        flat = np.unique(np.concatenate(g.pending))
        g.pending.clear()
        now = (g.logodds.reshape(-1)[flat] > 0) & g.obstacle.reshape(-1)[flat]
        flat = flat[now & ~self.committed.reshape(-1)[flat]]
        if len(flat) == 0:
            return 0
        self.committed.reshape(-1)[flat] = True
        # The new cells join as one mesh of their own (the union of the groups' surfaces
        # bounds the union of the cells); every MAX_GROUPS syncs the whole map is merged into
        # one mesh again, so a swept capsule meets few broad-phase candidates.
        if self.groups >= MAX_GROUPS:
            self.world, self.groups, self.triangles = self.base(), 0, 0
            idx = np.argwhere(self.committed)
        else:
            idx = np.column_stack(np.unravel_index(flat, g.shape))
        lo, hi = idx.min(axis=0), idx.max(axis=0) + 1
        sub = np.zeros(tuple(hi - lo), dtype=bool)
        sub[tuple((idx - lo).T)] = True
        V, F = surface_mesh(sub)
        self.world.add_mesh(g.origin + (V + lo) * g.resolution, F)
        self.world.setup()
        self.groups += 1
        self.triangles += len(F)
        return len(flat)

    def nearest_cell(self, a: ArrayLike, b: ArrayLike) -> FloatArray | None:
        """The added cell nearest to the segment a -> b (the one that blocks it)."""
        C = self.grid.centres(np.argwhere(self.committed))
        if len(C) == 0:
            return None
        a, b = np.asarray(a, float), np.asarray(b, float)
        ab = b - a
        t = np.clip((C - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        d = np.linalg.norm(C - (a + t[:, None] * ab), axis=1)
        return C[int(np.argmin(d))]
