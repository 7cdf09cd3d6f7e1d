"""Seeded samplers: uniform in the workspace box, and inside the informed ellipsoid.

Random numbers are drawn from the numpy Generator in chunks (one Python call per few thousand
samples instead of one per sample); the draw order is fixed, so a seed fixes every sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Sampler:
    def __init__(
        self, rng: np.random.Generator, lo: FloatArray, hi: FloatArray, chunk: int = 2048
    ) -> None:
        self.rng = rng
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.chunk = chunk
        self._box = np.empty((0, 3))
        self._ib = 0
        self._coin = np.empty(0)
        self._ic = 0
        self._ball = np.empty((0, 3))
        self._ibl = 0
        self._ellipse_key: tuple[float, ...] | None = None
        self._L = np.eye(3)
        self._center = np.zeros(3)

    def coin(self) -> float:
        if self._ic == len(self._coin):
            self._coin = self.rng.random(self.chunk)
            self._ic = 0
        self._ic += 1
        return float(self._coin[self._ic - 1])

    def uniform(self) -> FloatArray:
        if self._ib == len(self._box):
            self._box = self.lo + (self.hi - self.lo) * self.rng.random((self.chunk, 3))
            self._ib = 0
        self._ib += 1
        return self._box[self._ib - 1]

    def _unit_ball(self) -> FloatArray:
        if self._ibl == len(self._ball):
            g = self.rng.standard_normal((self.chunk, 3))
            g /= np.linalg.norm(g, axis=1)[:, None]
            self._ball = g * np.cbrt(self.rng.random(self.chunk))[:, None]
            self._ibl = 0
        self._ibl += 1
        return self._ball[self._ibl - 1]

    def informed(
        self, start: FloatArray, goal: FloatArray, c_best: float, max_tries: int = 64
    ) -> FloatArray:
        """Uniform in {x : |x - start| + |x - goal| <= c_best} within the box (Gammell et al.).

        Falls back to a uniform box sample when the ellipsoid keeps landing outside the box
        (early on it can dwarf the workspace); such samples are then heuristic-rejected.
        """
        c_min = float(np.linalg.norm(goal - start))
        if not math.isfinite(c_best) or c_best <= c_min:
            return self.uniform()
        key = (c_best, *start, *goal)
        if key != self._ellipse_key:
            a1 = (goal - start) / max(c_min, 1e-12)
            # Any orthonormal frame whose first axis is a1 (the ellipsoid is symmetric about it).
            helper = np.array([0.0, 0.0, 1.0]) if abs(a1[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            a2 = np.cross(a1, helper)
            a2 /= np.linalg.norm(a2)
            a3 = np.cross(a1, a2)
            r1 = c_best / 2
            r2 = math.sqrt(max(c_best**2 - c_min**2, 0.0)) / 2
            self._L = np.stack([a1 * r1, a2 * r2, a3 * r2], axis=1)
            self._center = (start + goal) / 2
            self._ellipse_key = key
        lo, hi = self.lo, self.hi
        for _ in range(max_tries):
            x = self._center + self._L @ self._unit_ball()
            if np.all(x >= lo) and np.all(x <= hi):
                return x
        for _ in range(max_tries):
            x = self.uniform()
            if np.linalg.norm(x - start) + np.linalg.norm(x - goal) <= c_best:
                return x
        return self.uniform()
