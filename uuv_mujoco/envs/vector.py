"""A native Gymnasium vector environment: N sub-environments' physics on one batch.

``gymnasium.make_vec("uuv_mujoco/WaypointTracking-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` (or ObstacleMission-v0) gives a ``UUVVectorEnv``.
It holds N single environments (the unwrapped ``UUVEnv`` of the id) for their episode logic,
resets and observations, and flies all their control steps through one ``BatchSimulator``
(vector_flight.py). Each sub-environment's episode equals ``gymnasium.make(id)``'s with the
same seed and actions bit for bit, and the batched results (observations, rewards,
terminations, the TimeLimit's truncations, the infos merged as ``SyncVectorEnv`` merges them)
equal those of a ``SyncVectorEnv`` of such environments in either autoreset mode.

Observations, rewards and infos of a step come from ``BatchObserver`` (vector_observe.py:
the scalar ``_observe`` on arrays, bit for bit) where it covers the set-up, else from each
sub-env's ``_observe``; resets stay per sub-env (open water reuses the compiled model).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..vehicle.simulator import VehicleState
from .base import UUVEnv
from .obstacle import ObstacleMissionEnv
from .vector_flight import BatchFlight
from .vector_observe import BatchObserver, batched_infos, row_info, supports
from .waypoint import WaypointTrackingEnv

AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def _autoreset_mode(value: Any) -> AutoresetMode:
    try:
        mode = AutoresetMode(value)
    except ValueError:
        mode = None
    if mode not in AUTORESET_MODES:
        names = ", ".join(repr(m.value) for m in AUTORESET_MODES)
        raise ValueError(f"autoreset_mode: one of {names}, got {value!r}")
    return mode


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name}: needs an integer >= 1, got {value!r}")
    return int(value)


class UUVVectorEnv(VectorEnv):
    """N sub-environments of ``env_class`` stepped as one (see the module docstring).

    Args:
        env_class: the single environment (``WaypointTrackingEnv``, ``ObstacleMissionEnv``).
        num_envs: sub-environments (>= 1).
        max_episode_steps: truncation after this many steps of an episode (the single env's
            TimeLimit); None for none.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (Gymnasium's default: the step after an
            episode ends resets that sub-env and ignores its action) or ``SAME_STEP`` (reset at
            once; the last observation and info are in ``info["final_obs"]`` /
            ``info["final_info"]``).
        nthread: threads stepping the physics (default one per CPU).
        **env_kwargs: the single environment's constructor arguments, for every sub-env.
    """

    def __init__(
        self,
        env_class: type[UUVEnv],
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        nthread: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        self.num_envs = _positive_int(num_envs, "num_envs")
        if max_episode_steps is not None:
            max_episode_steps = _positive_int(max_episode_steps, "max_episode_steps")
        self.max_episode_steps = max_episode_steps
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        if nthread is not None:
            _positive_int(nthread, "nthread")
        if env_kwargs.get("vehicle", "uuv") != "uuv":  # BatchSimulator is the uuv's
            raise ValueError(
                f"vehicle: the vector environments fly the uuv only, not "
                f"{env_kwargs['vehicle']!r} (gymnasium.make one environment per REMUS)"
            )
        self.envs: list[UUVEnv] = [env_class(**env_kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.frame_skip = first.frame_skip
        self._flight = BatchFlight(self.envs, nthread)
        # Observations, rewards and infos on arrays where that equals the scalar _observe.
        self._observer = BatchObserver(self.envs) if all(map(supports, self.envs)) else None
        n = self.num_envs
        self._obs = np.zeros((n, *self.single_observation_space.shape), dtype=np.float32)
        self._steps = np.zeros(n, dtype=np.int64)  # the TimeLimit's count per sub-env
        self._autoreset = np.zeros(n, dtype=bool)
        self._started = np.zeros(n, dtype=bool)
        lo, hi = first.action_limits
        self._act_lo, self._act_hi = np.array(lo), np.array(hi)

    # -- Gymnasium API -------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the sub-environments: ``seed`` None, an int s (sub-env i gets s + i, as
        ``SyncVectorEnv``) or a list of one seed (or None) per sub-env; ``options`` go to every
        sub-env, but ``options["reset_mask"]`` ((N,) bool) resets only the ones marked."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, Sequence) and len(seed) == n:
            seeds = list(seed)
        else:
            raise ValueError(f"seed: needs None, an int or {n} seeds, got {seed!r}")
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (n,)):
            raise ValueError(f"options['reset_mask']: needs a ({n},) bool array, got {mask!r}")
        elif not mask.any():
            raise ValueError("options['reset_mask']: needs at least one True entry")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask).tolist():
            infos = self._add_info(infos, self._reset_one(i, seeds[i], opts), i)
        return self._obs.copy(), infos

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._started.all():
            raise RuntimeError("reset() every sub-environment before step()")
        n, shape = self.num_envs, self.action_space.shape
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != shape or not np.all(np.isfinite(a)):
            raise ValueError(f"actions: needs a {shape} array of finite values, got {actions!r}")
        a = np.clip(a, -1.0, 1.0)
        lo, hi = self._act_lo, self._act_hi
        taus = lo + (a + 1.0) * 0.5 * (hi - lo)  # UUVEnv.step's mapping, element by element
        ctrl = np.zeros((n, 3))
        ctrl[:, 3 - taus.shape[1] :] = taus  # without control_surge tau1 is the surge loop's
        next_step = self.autoreset_mode is AutoresetMode.NEXT_STEP
        active = ~self._autoreset if next_step else np.ones(n, dtype=bool)
        endings, details = self._flight.fly(ctrl, active, self.frame_skip)
        if self._observer is not None:
            return self._step_batched(a, active, endings, details)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        states = self._flight.states
        infos: dict[str, Any] = {}
        for i in range(n):
            if not active[i]:  # NEXT_STEP: the step after the episode's end resets it
                info = self._reset_one(i, None, {})
            else:
                env = self.envs[i]
                env._state = VehicleState(*states[i].tolist())
                env._elapsed += 1
                effort = -env.weights.effort * float(np.mean(a[i] * a[i])) * env.dt
                obs, reward, info = env._observe(effort, endings[i], details[i])
                env._ended = bool(info["ending"])
                self._steps[i] += 1
                self._obs[i] = obs
                rewards[i] = reward
                terminated[i] = env._ended
                truncated[i] = self.max_episode_steps is not None and bool(
                    self._steps[i] >= self.max_episode_steps
                )
                if not next_step and (terminated[i] or truncated[i]):
                    final = {"final_obs": obs, "final_info": info}
                    infos = self._add_info(infos, final, i)
                    info = self._reset_one(i, None, {})
            infos = self._add_info(infos, info, i)
        if next_step:
            self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray | None, ...] | None:  # type: ignore[override]
        """Each sub-environment's frame (``render_mode="rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        if self._observer is not None:  # the batch holds the states between resets
            for env, s in zip(self.envs, self._flight.states.tolist(), strict=True):
                env._state = VehicleState(*s)
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        self._flight.close()
        for env in self.envs:
            env.close()

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        return tuple(env.np_random_seed for env in self.envs)

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:  # type: ignore[override]
        return tuple(env.np_random for env in self.envs)

    # -- internals -----------------------------------------------------------------------
    def _reset_one(self, i: int, seed: int | None, options: dict[str, Any]) -> dict[str, Any]:
        obs, info = self.envs[i].reset(seed=seed, options=dict(options))
        self._obs[i] = obs
        self._steps[i] = 0
        self._autoreset[i] = False
        self._started[i] = True
        self._flight.episode_started(i)
        if self._observer is not None:
            self._observer.episode_started(i)
        return info

    def _step_batched(
        self, a: np.ndarray, active: np.ndarray, endings: list[str], details: list[str]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """``step``'s outputs from ``BatchObserver``: every sub-env's ``_observe`` on arrays,
        then the (rare) resets one by one, merged as the scalar loop merges them."""
        assert self._observer is not None
        obs, rewards, columns = self._observer.observe(self._flight.states, a, endings)
        terminated = (columns["ending"] != "") & active
        self._steps += active
        limit = self.max_episode_steps
        truncated = np.zeros(self.num_envs, dtype=bool)
        if limit is not None:
            truncated = active & (self._steps >= limit)
        next_step = self.autoreset_mode is AutoresetMode.NEXT_STEP
        reset_now = np.zeros_like(active) if next_step else terminated | truncated
        # SAME_STEP: an ended sub-env's info goes into final_info; its reset's info replaces it.
        shown = [d if not r else "" for d, r in zip(details, reset_now.tolist(), strict=True)]
        infos = batched_infos(columns, shown)
        self._obs[active] = obs[active]
        rewards[~active] = 0.0
        for i in np.flatnonzero(~active).tolist():  # NEXT_STEP: the step after an end resets
            infos = self._add_info(infos, self._reset_one(i, None, {}), i)
        if next_step:
            self._autoreset = terminated | truncated
        else:
            for i in np.flatnonzero(reset_now).tolist():
                final = {"final_obs": obs[i].copy(), "final_info": row_info(columns, details[i], i)}
                infos = self._add_info(infos, final, i)
                infos = self._add_info(infos, self._reset_one(i, None, {}), i)
        return self._obs.copy(), rewards, terminated, truncated, infos


class WaypointTrackingVectorEnv(UUVVectorEnv):
    """``uuv_mujoco/WaypointTracking-v0`` vectorised (``WaypointTrackingEnv``'s arguments)."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        kwargs.setdefault("max_episode_steps", _registered_steps("WaypointTracking-v0"))
        super().__init__(WaypointTrackingEnv, num_envs, **kwargs)


class ObstacleMissionVectorEnv(UUVVectorEnv):
    """``uuv_mujoco/ObstacleMission-v0`` vectorised (``ObstacleMissionEnv``'s arguments).

    Each sub-env flies its own obstacle field, so the batch holds different models."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        kwargs.setdefault("max_episode_steps", _registered_steps("ObstacleMission-v0"))
        super().__init__(ObstacleMissionEnv, num_envs, **kwargs)


def _registered_steps(name: str) -> int:
    from . import ENV_IDS

    return ENV_IDS[f"uuv_mujoco/{name}"][1]
