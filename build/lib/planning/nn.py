"""Nearest neighbours over a growing point set: a cKDTree plus a brute-force buffer.

Rebuilding a KD-tree per insertion is O(n log n); scanning everything in Python is O(n) per
query. So the tree is rebuilt only when the buffer of recent points outgrows ~sqrt(n), and the
buffer is scanned with one vectorised numpy expression.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class NearestNeighbors:
    def __init__(
        self,
        dim: int = 3,
        capacity: int = 4096,
        min_buffer: int = 64,
        weights: FloatArray | None = None,
    ) -> None:
        # points are stored as given; distances are measured on points * weights (a scaled
        # Euclidean metric, e.g. to prefer flyable, shallow neighbours).
        self.points: FloatArray = np.empty((capacity, dim))
        self._w = np.ones(dim) if weights is None else np.asarray(weights, dtype=float)
        self._scaled: FloatArray = np.empty((capacity, dim))
        self.n = 0
        self._tree: cKDTree | None = None
        self._n_tree = 0
        self._min_buffer = min_buffer

    def __len__(self) -> int:
        return self.n

    def add(self, p: FloatArray) -> int:
        if self.n == len(self.points):
            self.points = np.concatenate([self.points, np.empty_like(self.points)])
            self._scaled = np.concatenate([self._scaled, np.empty_like(self._scaled)])
        self.points[self.n] = p
        self._scaled[self.n] = p * self._w
        self.n += 1
        if self.n - self._n_tree > max(self._min_buffer, 4 * int(self.n**0.5)):
            self._tree = cKDTree(self._scaled[: self.n])
            self._n_tree = self.n
        return self.n - 1

    def _buffer_d2(self, p: FloatArray) -> FloatArray:
        d = self._scaled[self._n_tree : self.n] - p
        return np.einsum("ij,ij->i", d, d)

    def nearest(self, p: FloatArray) -> int:
        """Index of the point nearest to p (ties: lowest index in tree, then buffer)."""
        p = p * self._w
        best, best_d2 = -1, np.inf
        if self._tree is not None:
            d, i = self._tree.query(p)
            best, best_d2 = int(i), float(d) ** 2
        if self.n > self._n_tree:
            d2 = self._buffer_d2(p)
            j = int(np.argmin(d2))
            if d2[j] < best_d2:
                best = self._n_tree + j
        return best

    def k_nearest(self, p: FloatArray, k: int) -> tuple[IntArray, FloatArray]:
        """Indices and (scaled) distances of the k nearest points, sorted by distance."""
        p = p * self._w
        k = min(k, self.n)
        if k <= 0:
            return np.empty(0, dtype=np.int64), np.empty(0)
        idx_parts: list[IntArray] = []
        d_parts: list[FloatArray] = []
        if self._tree is not None:
            kk = min(k, self._n_tree)
            d, i = self._tree.query(p, k=kk)
            idx_parts.append(np.atleast_1d(i).astype(np.int64))
            d_parts.append(np.atleast_1d(d))
        if self.n > self._n_tree:
            d2 = self._buffer_d2(p)
            idx_parts.append(np.arange(self._n_tree, self.n, dtype=np.int64))
            d_parts.append(np.sqrt(d2))
        idx = np.concatenate(idx_parts) if len(idx_parts) > 1 else idx_parts[0]
        dist = np.concatenate(d_parts) if len(d_parts) > 1 else d_parts[0]
        if len(idx) > k:
            sel = np.argpartition(dist, k - 1)[:k]
            idx, dist = idx[sel], dist[sel]
        order = np.argsort(dist, kind="stable")
        return idx[order], dist[order]
