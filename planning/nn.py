"""Exact nearest and k-nearest neighbours over a growing point set.

Distances are Euclidean on scaled points (x wx, y wy, z wz). Nearest queries come in batches
(a planner draws its samples ahead): one cKDTree query over a snapshot of the points, one
matrix product over the points added since the snapshot, then a plain-Python look at the
few added after the batch was planned. Batching is the point: scipy's fixed cost per call is
~12 us, its cost per extra query ~0.5 us.

k-nearest queries use a uniform grid whose cells keep their points' indices in a fixed-width
row of one 2-D array: inserting is O(1), and a query is a handful of numpy calls on the 3^3
cells around the point, growing the block until the k-th distance found is no larger than the
distance to the block's faces, so the answer is exact. The cell size follows the k-th
distances observed, re-bucketing all points each time their number doubles.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_MAX_CELLS = 1 << 18
KNN_CELL = 1.0  # cell size / mean k-th distance


class _Buckets:
    """One grid over the scaled box, one padding cell each side so blocks never wrap."""

    def __init__(self, slo: FloatArray, span: FloatArray, h: float, S: FloatArray) -> None:
        h = max(h, float(np.cbrt(np.prod(span) / _MAX_CELLS)))
        self.h, self.inv = h, 1.0 / h
        inner = np.maximum(np.ceil(span / h).astype(np.int64), 1)
        self.inner = tuple(int(v) for v in inner)
        nx, ny, nz = (int(v) + 2 for v in inner)
        self.ny, self.nz = ny, nz
        self.lo = tuple(float(v) for v in slo)
        c = np.clip(np.floor((S - slo) * self.inv).astype(np.int64) + 1, 1, inner)
        f = (c[:, 0] * ny + c[:, 1]) * nz + c[:, 2]
        counts = np.bincount(f, minlength=nx * ny * nz)
        top = int(counts.max(initial=0))
        self.slots = max(8, 1 << (max(top, 1) - 1).bit_length())
        order = np.argsort(f, kind="stable")
        fs = f[order]
        self.cells = np.full((nx * ny * nz, self.slots), -1, dtype=np.int32)
        self.cells[fs, np.arange(len(S)) - np.searchsorted(fs, fs)] = order
        self.cells4 = self.cells.reshape(nx, ny, nz, self.slots)
        self.cnt: list[int] = counts.tolist()
        self.maxc = top
        self.dist_sum, self.dist_count = 0.0, 0  # distances found, for the next cell size

    def cell(self, sx: float, sy: float, sz: float) -> tuple[int, int, int]:
        inv, (ix, iy, iz), (lx, ly, lz) = self.inv, self.inner, self.lo
        return (
            min(max(int((sx - lx) * inv) + 1, 1), ix),
            min(max(int((sy - ly) * inv) + 1, 1), iy),
            min(max(int((sz - lz) * inv) + 1, 1), iz),
        )

    def insert(self, idx: int, sx: float, sy: float, sz: float) -> None:
        i, j, c = self.cell(sx, sy, sz)
        f = (i * self.ny + j) * self.nz + c
        m = self.cnt[f]
        if m == self.slots:
            self.cells = np.concatenate([self.cells, np.full_like(self.cells, -1)], axis=1)
            self.slots *= 2
            self.cells4 = self.cells.reshape(*self.cells4.shape[:3], self.slots)
        self.cells[f, m] = idx
        self.cnt[f] = m + 1
        if m >= self.maxc:
            self.maxc = m + 1

    def block(self, sx: float, sy: float, sz: float, r: int) -> tuple[NDArray[np.int32], float]:
        """Indices in the (2r+1)^3 cells around the point, and the distance to the block's
        faces (inf along an axis where the block reaches the grid's edge: nothing lies beyond).
        """
        inv, (ix, iy, iz), (lx, ly, lz) = self.inv, self.inner, self.lo
        i = min(max(int((sx - lx) * inv) + 1, 1), ix)  # self.cell, inlined: once per query
        j = min(max(int((sy - ly) * inv) + 1, 1), iy)
        c = min(max(int((sz - lz) * inv) + 1, 1), iz)
        blk = self.cells4[
            max(i - r, 0) : i + r + 1,
            max(j - r, 0) : j + r + 1,
            max(c - r, 0) : c + r + 1,
            : self.maxc,
        ]
        h, m = self.h, math.inf
        if i - r > 1:
            m = sx - (lx + (i - r - 1) * h)
        if i + r < ix:
            m = min(m, lx + (i + r) * h - sx)
        if j - r > 1:
            m = min(m, sy - (ly + (j - r - 1) * h))
        if j + r < iy:
            m = min(m, ly + (j + r) * h - sy)
        if c - r > 1:
            m = min(m, sz - (lz + (c - r - 1) * h))
        if c + r < iz:
            m = min(m, lz + (c + r) * h - sz)
        return blk[blk >= 0], m


class GridIndex:
    def __init__(
        self,
        lo: ArrayLike,
        hi: ArrayLike,
        weights: ArrayLike = (1.0, 1.0, 1.0),
        capacity: int = 4096,
        knn: bool = True,
    ) -> None:
        w = np.asarray(weights, dtype=float).reshape(3)
        self.wx, self.wy, self.wz = (float(v) for v in w)
        self._slo = np.asarray(lo, dtype=float) * w
        self._span = np.maximum((np.asarray(hi, float) - np.asarray(lo, float)) * w, 1e-9)
        self.P: FloatArray = np.empty((capacity, 3))  # points as given
        self.S: FloatArray = np.empty((capacity, 3))  # scaled
        # The same coordinates as Python floats: scalar reads in planner loops cost ~30 ns
        # from a list and ~100 ns from an array.
        self.px: list[float] = []
        self.py: list[float] = []
        self.pz: list[float] = []
        self.n = 0
        self._next_regrid = 64
        self._q = np.zeros(3)
        self._ones = np.ones(3)
        self._w = w
        self._sx: list[float] = []  # scaled coordinates as Python floats
        self._sy: list[float] = []
        self._sz: list[float] = []
        self._kd: cKDTree | None = None  # snapshot of the first _n_kd points, for batches
        self._n_kd = 0
        self._plan: tuple[list[int], list[float], int] = ([], [], 0)
        h0 = float(np.cbrt(np.prod(self._span) / 64))
        self._knn = _Buckets(self._slo, self._span, h0, self.S[:0]) if knn else None

    def __len__(self) -> int:
        return self.n

    def add(self, x: float, y: float, z: float) -> int:
        i = self.n
        if i == len(self.P):
            self.P = np.concatenate([self.P, np.empty_like(self.P)])
            self.S = np.concatenate([self.S, np.empty_like(self.S)])
        sx, sy, sz = x * self.wx, y * self.wy, z * self.wz
        self.P[i] = (x, y, z)
        self.S[i] = (sx, sy, sz)
        self.px.append(x)
        self.py.append(y)
        self.pz.append(z)
        self._sx.append(sx)
        self._sy.append(sy)
        self._sz.append(sz)
        self.n = i + 1
        if self._knn is not None:
            if self.n >= self._next_regrid:
                self._regrid()
            else:
                self._knn.insert(i, sx, sy, sz)
        return i

    def _regrid(self) -> None:
        self._next_regrid = 2 * self.n
        g = self._knn
        assert g is not None
        h = KNN_CELL * g.dist_sum / g.dist_count if g.dist_count else g.h
        self._knn = _Buckets(self._slo, self._span, h, self.S[: self.n])

    def _gather(self, g: _Buckets, sx: float, sy: float, sz: float, r: int) -> tuple:
        if r == 0:
            ids = np.arange(self.n, dtype=np.int32)
            T = self.S[: self.n] - self._q
            m = math.inf
        else:
            ids, m = g.block(sx, sy, sz, r)
            T = self.S.take(ids, axis=0)
            T -= self._q
        return ids, T, (T * T) @ self._ones, m

    def _scaled(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        sx, sy, sz = x * self.wx, y * self.wy, z * self.wz
        q = self._q
        q[0], q[1], q[2] = sx, sy, sz
        return sx, sy, sz

    def plan_nearest(self, Q: FloatArray) -> None:
        """Find the nearest point to each row of Q now, for `nearest_planned` to finish later.

        One batched cKDTree query over a snapshot of the points, plus one matrix product over
        the points added since; the snapshot is rebuilt once those outgrow ~8 sqrt(n). Batching
        is the point: scipy's fixed cost per call is ~12 us, per extra query ~0.5 us.
        """
        n = self.n
        if n - self._n_kd > max(512, 8 * int(math.sqrt(n))):
            self._kd, self._n_kd = cKDTree(self.S[:n]), n
        Qs = Q * self._w
        m = len(Qs)
        if self._kd is not None:
            d, best = self._kd.query(Qs)
            d2 = d * d
        else:
            d2, best = np.full(m, math.inf), np.zeros(m, dtype=np.int64)
        if n > self._n_kd:
            B = self.S[self._n_kd : n]
            # |b - q|^2 by expansion: one matrix product for the whole batch.
            D = ((B * B) @ self._ones)[None, :] - 2.0 * (Qs @ B.T)
            D += ((Qs * Qs) @ self._ones)[:, None]
            j = D.argmin(axis=1)
            dj = D[np.arange(m), j]
            closer = dj < d2
            best = np.where(closer, j + self._n_kd, best)
            d2 = np.where(closer, dj, d2)
        self._plan = (best.tolist(), d2.tolist(), n)

    def nearest_planned(self, b: int, x: float, y: float, z: float) -> int:
        """Nearest point to row b of the last `plan_nearest` batch (x, y, z), as of now."""
        best, d2, n0 = self._plan
        i, dmin = best[b], d2[b]
        if self.n > n0:
            sx, sy, sz = x * self.wx, y * self.wy, z * self.wz
            SX, SY, SZ = self._sx, self._sy, self._sz
            for j in range(n0, self.n):
                dx, dy, dz = SX[j] - sx, SY[j] - sy, SZ[j] - sz
                d = dx * dx + dy * dy + dz * dz
                if d < dmin:
                    i, dmin = j, d
        return i

    def nearest(self, x: float, y: float, z: float) -> int:
        """Index of the point nearest to (x, y, z) in the scaled metric (one-off queries)."""
        self.plan_nearest(np.array([[x, y, z]]))
        return self.nearest_planned(0, x, y, z)

    def knn(self, x: float, y: float, z: float, k: int) -> tuple[IntArray, FloatArray]:
        """The k nearest points to (x, y, z): indices and scaled offsets (point - query).

        Unsorted; ties at the k-th distance go by storage order, so results are reproducible.
        """
        k = min(k, self.n)
        if k <= 0:
            return np.empty(0, dtype=np.int64), np.empty((0, 3))
        sx, sy, sz = self._scaled(x, y, z)
        g = self._knn
        assert g is not None, "built with knn=False"
        for r in (1, 2, 3, 0):
            ids, T, d2, m = self._gather(g, sx, sy, sz, r)
            if len(ids) == self.n and len(ids) == k:
                return ids, T
            if len(ids) >= k:
                part = d2.argpartition(k - 1)
                kth = float(d2[part[k - 1]])
                if kth <= m * m:
                    if r:
                        g.dist_sum += math.sqrt(kth)
                        g.dist_count += 1
                    sel = part[:k]
                    return ids.take(sel), T.take(sel, axis=0)
        raise AssertionError("unreachable: the last pass scans every point")
