"""Path simplification: shortcuts, vertex tightening and pruning down to few waypoints.

Every change replaces some segments by new ones that pass the exact motion check (swept
sphere + pitch limit) and is kept only if it does not lengthen the path, so simplification
never worsens cost, validity or flyability. Segments shorter than min_segment (the LOS
acceptance radius) are then removed by dropping a vertex where that is valid; dropping a
vertex never lengthens the path (triangle inequality).
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planning.problem import PlanningProblem
from planning.validity import ValidityChecker

FloatArray = NDArray[np.float64]
_EPS = 1e-9
# The simplifier pulls vertices until they touch an obstacle or the pitch limit; it checks
# its moves against a slightly stricter problem so that what it returns is not balanced on
# the boundary, where fcl's rounding (or subdividing a segment) can flip the verdict.
RADIUS_MARGIN = 1e-3  # m
PITCH_MARGIN = 1e-6  # rad


def _seg_len(a: FloatArray, b: FloatArray) -> float:
    return float(np.linalg.norm(b - a))


def _length(P: list[FloatArray]) -> float:
    return sum(_seg_len(P[i], P[i + 1]) for i in range(len(P) - 1))


class _Simplifier:
    def __init__(
        self, problem: PlanningProblem, rng: np.random.Generator, min_segment: float
    ) -> None:
        strict = ValidityChecker(
            problem.world,
            problem.bounds_min,
            problem.bounds_max,
            problem.inflated_radius + RADIUS_MARGIN,
            max(problem.pitch_limit - PITCH_MARGIN, 1e-9),
        )
        self.ok = strict.motion_from_valid
        self.rng = rng
        self.min_seg = float(min_segment)

    def long_enough(self, *segs: tuple[FloatArray, FloatArray]) -> bool:
        """New segments must respect min_segment, so later pruning has less to undo."""
        return all(_seg_len(a, b) >= self.min_seg for a, b in segs)

    def dedupe(self, P: list[FloatArray]) -> list[FloatArray]:
        out = [P[0]]
        for p in P[1:-1]:
            if _seg_len(out[-1], p) > _EPS:
                out.append(p)
        if len(P) > 1:
            if len(out) > 1 and _seg_len(out[-1], P[-1]) <= _EPS:
                out.pop()
            out.append(P[-1])
        return out

    def short_ok(self, a: FloatArray, p: FloatArray, q: FloatArray, c: FloatArray) -> bool:
        """Moving vertex p to q must not make a segment newly shorter than min_segment."""
        m = self.min_seg
        return (_seg_len(a, q) >= min(m, _seg_len(a, p))) and (
            _seg_len(q, c) >= min(m, _seg_len(p, c))
        )

    def reduce_vertices(self, P: list[FloatArray]) -> list[FloatArray]:
        """Greedy: from each kept vertex jump to the farthest vertex it can see directly."""
        out = [P[0]]
        i = 0
        while i < len(P) - 1:
            j = len(P) - 1
            while j > i + 1 and not self.ok(P[i], P[j]):
                j -= 1
            out.append(P[j])
            i = j
        return out

    def partial_shortcuts(self, P: list[FloatArray], attempts: int) -> list[FloatArray]:
        """OMPL-style partial shortcuts between random points on two different segments."""
        for _ in range(attempts):
            n = len(P)
            if n < 3:
                break
            s1, s2 = sorted(self.rng.integers(0, n - 1, size=2))
            if s2 - s1 < 1:
                continue
            t1, t2 = self.rng.random(2)
            a = P[s1] + t1 * (P[s1 + 1] - P[s1])
            b = P[s2] + t2 * (P[s2 + 1] - P[s2])
            old = _seg_len(a, P[s1 + 1]) + _length(P[s1 + 1 : s2 + 1]) + _seg_len(P[s2], b)
            if _seg_len(a, b) >= old - _EPS:
                continue
            if not self.long_enough((P[s1], a), (a, b), (b, P[s2 + 1])):
                continue
            # a and b lie on valid segments, so their spheres are free: check the new edge.
            if self.ok(a, b) and self.ok(P[s1], a) and self.ok(b, P[s2 + 1]):
                P = [*P[: s1 + 1], a, b, *P[s2 + 1 :]]
                P = self.dedupe(P)
        return P

    def tighten(self, P: list[FloatArray], rounds: int = 30) -> list[FloatArray]:
        """Pull each interior vertex toward the chord of its neighbours while still valid."""
        for _ in range(rounds):
            gain = 0.0
            for i in range(1, len(P) - 1):
                a, p, c = P[i - 1], P[i], P[i + 1]
                ac = c - a
                t = float(np.clip(np.dot(p - a, ac) / max(np.dot(ac, ac), _EPS), 0, 1))
                m = a + t * ac
                old = _seg_len(a, p) + _seg_len(p, c)
                alpha = 1.0
                while alpha > 1 / 128:
                    q = p + alpha * (m - p)
                    new = _seg_len(a, q) + _seg_len(q, c)
                    if (
                        new < old - _EPS
                        and self.short_ok(a, p, q, c)
                        and self.ok(a, q)
                        and self.ok(q, c)
                    ):
                        P[i] = q
                        gain += old - new
                        break
                    alpha *= 0.5
            if gain < 1e-5:
                break
        return P

    def perturb(
        self,
        P: list[FloatArray],
        scales: tuple[float, ...] = (1.0, 0.3, 0.1, 0.03, 0.01),
        tries: int = 12,
    ) -> list[FloatArray]:
        """Random local moves of interior vertices (OMPL's perturbPath), shrinking the step.

        Pulling toward the chord cannot slide a vertex along an obstacle; random moves can.
        """
        for scale in scales:
            for i in range(1, len(P) - 1):
                for _ in range(tries):
                    a, p, c = P[i - 1], P[i], P[i + 1]
                    q = p + scale * self.rng.standard_normal(3)
                    old = _seg_len(a, p) + _seg_len(p, c)
                    shorter = _seg_len(a, q) + _seg_len(q, c) < old - _EPS
                    if shorter and self.short_ok(a, p, q, c) and self.ok(a, q) and self.ok(q, c):
                        P[i] = q
        return P

    def subdivide(self, P: list[FloatArray], min_len: float) -> list[FloatArray]:
        out = [P[0]]
        for a, b in itertools.pairwise(P):
            if _seg_len(a, b) > max(min_len, 1e-6):
                out.append((a + b) / 2)
            out.append(b)
        return out

    def _merge(self, P: list[FloatArray], i: int) -> bool:
        """Replace interior vertices i, i+1 by one point on their segment, if no longer."""
        a, p, q, c = P[i - 1], P[i], P[i + 1], P[i + 2]
        old = _seg_len(a, p) + _seg_len(p, q) + _seg_len(q, c)
        for t in (0.5, 0.25, 0.75, 0.1, 0.9):
            m = p + t * (q - p)
            if _seg_len(a, m) + _seg_len(m, c) <= old + _EPS and self.ok(a, m) and self.ok(m, c):
                P[i : i + 2] = [m]
                return True
        return False

    def enforce_min_segment(self, P: list[FloatArray], min_segment: float) -> list[FloatArray]:
        """Drop vertices that make a segment shorter than min_segment, where that is valid."""
        changed = True
        while changed and len(P) > 2:
            changed = False
            for i in range(len(P) - 1):
                if _seg_len(P[i], P[i + 1]) >= min_segment:
                    continue
                # Try dropping either end of the short segment (never the start or goal).
                for k in (i + 1, i) if i + 1 < len(P) - 1 else (i,):
                    if 0 < k < len(P) - 1 and self.ok(P[k - 1], P[k + 1]):
                        del P[k]
                        changed = True
                        break
                if not changed and i > 0 and i + 1 < len(P) - 1:
                    changed = self._merge(P, i)
                if changed:
                    break
        return P


def simplify_path(
    path: ArrayLike,
    problem: PlanningProblem,
    min_segment: float = 0.0,
    rng: np.random.Generator | None = None,
    max_rounds: int = 8,
    shortcut_attempts: int = 60,
) -> FloatArray:
    """A shorter path with few waypoints, same start and goal, no worse in cost or validity.

    min_segment: segments shorter than this are removed where a valid shortcut exists; a short
    segment that cannot be removed without an invalid edge is kept (validity comes first).
    """
    P0 = np.asarray(path, dtype=float)
    if P0.ndim != 2 or P0.shape[1] != 3:
        raise ValueError("path must be (N, 3)")
    if len(P0) <= 2:
        return P0.copy()
    rng = rng if rng is not None else np.random.default_rng(0)
    s = _Simplifier(problem, rng, min_segment)
    P = s.dedupe([p.copy() for p in P0])
    best = _length(P)
    best_P = list(P)
    P = s.reduce_vertices(P)
    for _ in range(max_rounds):
        P = s.partial_shortcuts(P, shortcut_attempts)
        P = s.tighten(P)
        # Midpoints give the taut path room to bend around curved obstacles; the ones that
        # end up unnecessary are pruned again right after.
        P = s.tighten(s.subdivide(P, 2 * min_segment))
        P = s.reduce_vertices(P)
        P = s.tighten(s.perturb(P))
        L = _length(P)
        if best - 1e-4 < L:
            if best >= L:
                best, best_P = L, list(P)
            break
        best, best_P = L, list(P)
    P = s.enforce_min_segment(s.reduce_vertices(list(best_P)), min_segment)
    out = np.array(P)
    # Guard the promise: never return something longer than what came in.
    if _length(P) > float(np.linalg.norm(np.diff(P0, axis=0), axis=1).sum()) + 1e-9:
        return P0.copy()
    return out
