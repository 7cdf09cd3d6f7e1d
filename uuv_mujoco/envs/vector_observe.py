"""``UUVEnv._observe`` for N sub-environments at once: observations, rewards, infos (vector.py).

The vector env calls it once per step for every sub-environment instead of N scalar
``_observe`` calls. Each output equals the scalar one bit for bit, by doing the same
operations in the same order on (N,) arrays:

* the LOS command: ``control.los_batch.LOSBatch`` (bit-identical to ``LOSGuidance``), whose
  vehicle i is replaced by sub-env i's own guidance at each of its resets (the reset's
  ``_observe`` has advanced it; the batch flies it on from there);
* ``World.remaining``'s projection ``(p - a) @ d`` as a stacked ``np.matmul`` of (1, 3) by
  (3, 1), which numpy computes with the same inner-product kernel as the 1-D ``@``;
  ``World.cross_track``'s einsums on the (N * S, 3) rows of all routes, the same
  ``"ij,ij->i"`` kernel the scalar runs on its (S, 3) rows (padded segments are masked out of
  the minimum); ``math.dist`` per sub-env (CPython's own algorithm);
* ``observation.observe`` column by column, with ``wrap_angle_like_math`` for ``wrap_angle``,
  the same division, depth map, NaN/clip and float32 cast;
* the infos as ``SyncVectorEnv``'s ``_add_info`` merges the scalar infos: the same keys,
  dtypes and ``_key`` masks, built from the arrays directly.

Only the plain set-up is batched (``supports``): truth observations (no navigation filter,
no sonar), and reward weights of Python numbers (the scalar info's dtypes follow their types).
The sub-env objects keep their episode logic and resets; between resets their ``_guidance``,
``_remaining``, ``_state`` and ``_elapsed`` are not kept up to date (the batch holds them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from control.batch_math import wrap_angle_like_math
from control.los_batch import LOSBatch

from . import observation as ob
from .base import UUVEnv
from .obstacle import ObstacleMissionEnv

# Columns of BatchSimulator.states(): t, x, y, z, phi, theta, psi, u, v, w, p, q, r
_T, _Z, _PHI, _THETA, _PSI, _U, _R = 0, 3, 4, 5, 6, 7, 12
_SCALAR_OBSERVE = (UUVEnv._observe, ObstacleMissionEnv._observe)
_STEP_FLOAT_KEYS = ("cross_track", "cross_track_horizontal", "cross_track_vertical",
                    "reward_progress", "reward_cross_track", "reward_effort",
                    "reward_terminal")  # fmt: skip


def supports(env: UUVEnv) -> bool:
    """Whether ``BatchObserver`` reproduces ``env._observe`` (else the vector env loops)."""
    w = env.weights
    return (
        type(env)._observe in _SCALAR_OBSERVE
        and env.observe == "truth"
        and getattr(env, "_sonar", None) is None
        and all(type(v) in (int, float) for v in w)
        and type(w.goal) is float
        and type(w.failure) is float
    )


class BatchObserver:
    """The step outputs of ``envs`` (all ``supports``-ed, the same weights) as arrays."""

    def __init__(self, envs: Sequence[UUVEnv]) -> None:
        self.envs = list(envs)
        n = self.n = len(self.envs)
        self.weights = self.envs[0].weights
        self._rows = np.arange(n)
        self._los: LOSBatch | None = None
        self._dt = np.zeros(n)
        self._remaining = np.zeros(n)  # UUVEnv._remaining of each sub-env
        self._n_seg = np.ones(n, dtype=np.int64)
        self._depth_lo, self._depth_hi = np.zeros(n), np.ones(n)
        self._alloc(1)

    def _alloc(self, width: int) -> None:
        """Route tables for routes of up to ``width`` segments (the old rows kept)."""
        n, old = self.n, getattr(self, "_width", 0)
        self._width = width

        def grow(name: str, shape: tuple[int, ...], fill: float) -> None:
            table = np.full((n, *shape), fill)
            if old:
                prev = getattr(self, name)
                table[:, : prev.shape[1]] = prev
            setattr(self, name, table)

        grow("_points", (width + 1, 3), 0.0)  # World.points
        grow("_seg", (width, 3), 0.0)  # World._seg (d of each segment)
        grow("_len2", (width,), 1.0)  # World._len2 (cross_track's divisor)
        grow("_dd", (width,), 0.0)  # float(d @ d) of each segment (remaining's L2)
        grow("_lengths", (width,), 0.0)
        grow("_after", (width,), 0.0)
        grow("_courses", (width,), 0.0)
        grow("_pad", (width,), 1.0)  # 1.0 where no segment: masked out of the minimum
        self._pad = self._pad.astype(bool)

    # -- episodes ----------------------------------------------------------------------
    def episode_started(self, i: int) -> None:
        """Take in sub-environment ``i`` just after its ``reset`` (its ``_observe`` run)."""
        env = self.envs[i]
        world = env.world
        assert world is not None
        n_seg = len(world.lengths)
        if n_seg > self._width:
            self._alloc(n_seg)
        self._points[i] = 0.0
        self._points[i, : n_seg + 1] = world.points
        for name, values in (("_seg", world._seg), ("_len2", world._len2),
                             ("_lengths", world.lengths), ("_after", world.after),
                             ("_courses", world.courses)):  # fmt: skip
            table = getattr(self, name)
            table[i] = 1.0 if name == "_len2" else 0.0
            table[i, :n_seg] = values
        self._dd[i] = 0.0
        self._dd[i, :n_seg] = [float(d @ d) for d in world._seg]  # World.remaining's L2
        self._pad[i] = True
        self._pad[i, :n_seg] = False
        self._n_seg[i] = n_seg
        self._depth_lo[i], self._depth_hi[i] = world.depth_range
        self._dt[i] = env.dt
        self._remaining[i] = env._remaining
        if self._los is None:  # every vehicle starts as this one; the others replace theirs
            self._los = LOSBatch([env._guidance] * self.n)
        else:
            self._los.set_vehicle(i, env._guidance)

    # -- a step ------------------------------------------------------------------------
    def observe(
        self, states: np.ndarray, actions: np.ndarray, endings: Sequence[str]
    ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Every sub-env's ``_observe(effort, ending, detail)`` after a step to ``states``
        (N, 13) with the clipped ``actions`` (N, k): (obs (N, obs) float32, rewards (N,),
        the columns of the infos by key, ``ending`` an object array)."""
        assert self._los is not None
        w, dt = self.weights, self._dt
        effort = -w.effort * np.mean(actions * actions, axis=1) * dt
        pos = states[:, 1:4]
        cmd = self._los.update(pos, dt=dt)
        seg = np.minimum(cmd.waypoint_index, self._n_seg - 1)
        done = cmd.done
        ending = np.array(endings, dtype=object)
        failed = ending != ""
        goal = done & ~failed
        ending[goal] = "goal"
        remaining = np.where(done, 0.0, self._remaining_on(pos, seg))
        xte = self._cross_track(pos)
        progress = w.progress * (self._remaining - remaining)
        xte_term = -w.cross_track * np.minimum(xte, w.cross_track_cap) * dt
        terminal = np.where(goal, w.goal, np.where(failed, -w.failure, 0.0))
        self._remaining = remaining
        reward = progress + xte_term + effort + terminal
        obs = self._observation(states, cmd.psi_d, cmd.theta_d, cmd.cross_track_horizontal,
                                cmd.cross_track_vertical, seg)  # fmt: skip
        columns = {
            "t": states[:, _T].copy(),
            "position_ned": pos.copy(),
            "cross_track": xte,
            "cross_track_horizontal": cmd.cross_track_horizontal,
            "cross_track_vertical": cmd.cross_track_vertical,
            "waypoint_index": np.minimum(cmd.waypoint_index + done, self._n_seg).astype(np.int64),
            "waypoints_total": self._n_seg.copy(),
            "success": goal,
            "ending": ending,
            "reward_progress": progress,
            "reward_cross_track": xte_term,
            "reward_effort": effort,
            "reward_terminal": terminal,
        }
        return obs, reward, columns

    def _remaining_on(self, pos: np.ndarray, seg: np.ndarray) -> np.ndarray:
        """``World.remaining(pos, seg)`` per sub-env."""
        rows = self._rows
        rel = pos - self._points[rows, seg]
        d = self._seg[rows, seg]
        dd = self._dd[rows, seg]
        proj = np.matmul(rel[:, None, :], d[:, :, None])[:, 0, 0]  # the 1-D @'s kernel
        flat = dd <= 0.0
        u = np.clip(proj / np.where(flat, 1.0, dd), 0.0, 1.0)
        u[flat] = 0.0
        return (1.0 - u) * self._lengths[rows, seg] + self._after[rows, seg]

    def _cross_track(self, pos: np.ndarray) -> np.ndarray:
        """``World.cross_track(pos)`` per sub-env, all routes' segments in one einsum."""
        n, width = self.n, self._width
        d = self._seg.reshape(n * width, 3)
        rel = (pos[:, None, :] - self._points[:, :-1]).reshape(n * width, 3)
        t = np.clip(np.einsum("ij,ij->i", rel, d) / self._len2.reshape(-1), 0.0, 1.0)
        off = rel - t[:, None] * d
        q = np.einsum("ij,ij->i", off, off).reshape(n, width)
        q[self._pad] = np.inf
        return np.sqrt(np.min(q, axis=1))

    def _observation(
        self,
        st: np.ndarray,
        psi_d: np.ndarray,
        theta_d: np.ndarray,
        ye: np.ndarray,
        ze: np.ndarray,
        seg: np.ndarray,
    ) -> np.ndarray:
        """``observation.observe`` per sub-env (the distance to the active waypoint too)."""
        rows = self._rows
        targets = self._points[rows, seg + 1].tolist()
        dist = [math.dist(p, q) for p, q in zip(st[:, 1:4].tolist(), targets, strict=True)]
        theta, psi, r = st[:, _THETA], st[:, _PSI], st[:, _R]
        ct = np.cos(theta)
        raw = np.empty((self.n, ob.SIZE))
        raw[:, 0] = wrap_angle_like_math(psi_d - psi)
        with np.errstate(divide="ignore", invalid="ignore"):
            raw[:, 1] = np.where(np.abs(ct) > 1e-6, -r / ct, 0.0)
        raw[:, 2] = theta_d - theta
        raw[:, 3] = -st[:, 11]
        raw[:, 4], raw[:, 5], raw[:, 6] = ye, ze, dist
        raw[:, 7:13] = st[:, _U : _R + 1]
        raw[:, 13], raw[:, 14] = st[:, _PHI], theta
        raw[:, 15] = wrap_angle_like_math(psi - self._courses[rows, seg])
        raw[:, 16] = 0.0
        out = raw / ob.SCALES
        lo, hi = self._depth_lo, self._depth_hi
        out[:, -1] = 2.0 * (st[:, _Z] - lo) / (hi - lo) - 1.0
        return np.clip(np.nan_to_num(out, nan=0.0), -1.0, 1.0).astype(np.float32)


def batched_infos(columns: dict[str, np.ndarray], details: Sequence[str]) -> dict[str, Any]:
    """The infos of a step as ``SyncVectorEnv`` merges N scalar infos with these values."""
    n = len(details)
    infos: dict[str, Any] = {}
    for key, values in columns.items():
        infos[key] = values
        infos[f"_{key}"] = np.ones(n, dtype=bool)
    has = np.array([bool(d) for d in details])
    if has.any():
        detail = np.full(n, None, dtype=object)
        detail[has] = np.array(details, dtype=object)[has]
        infos["ending_detail"], infos["_ending_detail"] = detail, has
    return infos


def row_info(columns: dict[str, np.ndarray], detail: str, i: int) -> dict[str, Any]:
    """Sub-env ``i``'s scalar info (Python types as ``_observe`` makes them)."""
    info: dict[str, Any] = {"t": float(columns["t"][i]),
                            "position_ned": columns["position_ned"][i].copy()}  # fmt: skip
    for key in _STEP_FLOAT_KEYS[:3]:
        info[key] = float(columns[key][i])
    info["waypoint_index"] = int(columns["waypoint_index"][i])
    info["waypoints_total"] = int(columns["waypoints_total"][i])
    info["success"] = bool(columns["success"][i])
    info["ending"] = str(columns["ending"][i])
    for key in _STEP_FLOAT_KEYS[3:]:
        info[key] = float(columns[key][i])
    if detail:
        info["ending_detail"] = detail
    return info
