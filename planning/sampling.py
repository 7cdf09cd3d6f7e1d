"""Seeded sample batches: the goal, uniform in the box, inside the informed ellipsoid, or near
the best path so far.

A batch is drawn with a few numpy calls (not several per sample) and the draw order is fixed,
so a seed fixes every sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class Sampler:
    """Planner samples for a start, a goal and a box.

    With probability goal_bias the goal. Otherwise, once a solution of cost c_best exists and
    `informed` is set, uniform in {x in box : |x - start| + |x - goal| <= c_best} (Gammell et
    al.); with probability path_bias (then) a point of the best path so far, chosen uniformly
    along its length, plus N(0, path_sigma^2) per axis: samples where its vertices have to
    move to reach the obstacles' tangent points, as RRT*-Smart's (Nasir et al.) beacons; a
    path sample outside the ellipsoid is dropped. Else uniform in the box.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        lo: ArrayLike,
        hi: ArrayLike,
        start: ArrayLike,
        goal: ArrayLike,
        goal_bias: float = 0.0,
        informed: bool = False,
        path_bias: float = 0.0,
        path_sigma: float = 0.5,
        chunk: int = 256,
    ) -> None:
        self.rng = rng
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        self.goal_bias = float(goal_bias)
        self.informed = informed
        self.path_bias, self.path_sigma = float(path_bias), float(path_sigma)
        self.chunk = chunk
        self.c_min = float(np.linalg.norm(self.goal - self.start))
        self._pool = np.empty((0, 3))  # informed samples drawn ahead, and their sums
        self._pool_h = np.empty(0)

    def focused(self, c_best: float) -> bool:
        """Are samples drawn from the ellipsoid for this c_best (else from the whole box)?"""
        # A c_best at c_min (up to rounding) leaves a degenerate ellipsoid: nothing to gain.
        gap = 1e-9 * max(self.c_min, 1.0)
        return self.informed and math.isfinite(c_best) and c_best > self.c_min + gap

    def batch(
        self, m: int, c_best: float = math.inf, path: FloatArray | None = None
    ) -> tuple[FloatArray, list[float]]:
        """m samples (rows) for the c_best of now, and each one's |x - start| + |x - goal|.

        A planner drawing ahead re-tests the sum against its c_best of the moment: a sample
        outside the (shrunk) ellipsoid is dropped, which leaves the rest uniform in it.
        """
        goal = self.rng.random(m) < self.goal_bias
        k = m - int(goal.sum())
        if not self.focused(c_best):
            S = self.lo + (self.hi - self.lo) * self.rng.random((k, 3))
            h = self._heuristic(S)
        else:
            pool, ph = self._pool, self._pool_h
            if len(pool) and ph.max() > c_best:  # drawn for a larger ellipsoid: keep what fits
                keep = ph <= c_best
                pool, ph = pool[keep], ph[keep]
            for _ in range(1000):  # a thin ellipsoid clipped by the box can reject many chunks
                if len(pool) >= k:
                    break
                X, hx = self._draw(c_best)
                pool, ph = np.concatenate([pool, X]), np.concatenate([ph, hx])
            else:  # nothing fits: sample the box rather than hang
                X = self.lo + (self.hi - self.lo) * self.rng.random((k, 3))
                pool, ph = np.concatenate([pool, X]), np.concatenate([ph, self._heuristic(X)])
            S, h = pool[:k].copy(), ph[:k].copy()
            self._pool, self._pool_h = pool[k:], ph[k:]
            if path is not None and len(path) > 1 and self.path_bias > 0:
                near = self.rng.random(k) < self.path_bias
                P = self._near_path(path, int(near.sum()))
                S[near], h[near] = P, self._heuristic(P)
        X = np.empty((m, 3))
        X[goal] = self.goal
        X[~goal] = S
        H = np.full(m, self.c_min)
        H[~goal] = h
        return X, H.tolist()

    def _near_path(self, path: FloatArray, j: int) -> FloatArray:
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        u = self.rng.random(j) * cum[-1]
        i = np.clip(np.searchsorted(cum, u, side="right") - 1, 0, len(seg) - 1)
        t = ((u - cum[i]) / np.maximum(seg[i], 1e-12))[:, None]
        P = path[i] + t * (path[i + 1] - path[i])
        return np.clip(P + self.path_sigma * self.rng.standard_normal((j, 3)), self.lo, self.hi)

    def _heuristic(self, X: FloatArray) -> FloatArray:
        return np.linalg.norm(X - self.start, axis=1) + np.linalg.norm(X - self.goal, axis=1)

    def _draw(self, c_best: float) -> tuple[FloatArray, FloatArray]:
        """A chunk uniform in ellipsoid ∩ box: drawn from the smaller of the two, rejected."""
        c_min, m = self.c_min, self.chunk
        r1 = c_best / 2
        r2 = math.sqrt(max(c_best**2 - c_min**2, 0.0)) / 2
        if 4 / 3 * math.pi * r1 * r2 * r2 < float(np.prod(self.hi - self.lo)):
            # Start = goal makes the ellipsoid a ball: any first axis will do.
            a1 = (self.goal - self.start) / c_min if c_min > 1e-12 else np.array([1.0, 0, 0])
            # Any orthonormal frame whose first axis is a1 (the ellipsoid is symmetric about it).
            helper = np.array([0.0, 0.0, 1.0]) if abs(a1[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
            a2 = np.cross(a1, helper)
            a2 /= np.linalg.norm(a2)
            a3 = np.cross(a1, a2)
            L = np.stack([a1 * r1, a2 * r2, a3 * r2], axis=1)
            g = self.rng.standard_normal((m, 3))
            g *= (np.cbrt(self.rng.random(m)) / np.linalg.norm(g, axis=1))[:, None]
            X = (self.start + self.goal) / 2 + g @ L.T
            X = X[np.all((X >= self.lo) & (X <= self.hi), axis=1)]  # noqa: SIM300
        else:
            X = self.lo + (self.hi - self.lo) * self.rng.random((m, 3))
        h = self._heuristic(X)
        keep = h <= c_best
        return X[keep], h[keep]
