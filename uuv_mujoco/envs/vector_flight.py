"""The control-step loop of N sub-environments on one ``BatchSimulator`` (see vector.py).

``UUVEnv.step`` runs, per control step: the current (when it varies), the surge loop,
``sim.step``, ``sim.state()``, the navigation filter (observe="estimate"), the contact and
workspace checks. ``BatchFlight.fly`` runs the same for all sub-environments at once: one
batched physics step, ``states()`` for all, the surge loop as ``SurgeBatch``, the workspace
check on arrays; only the sub-environments with contacts this step, a varying current or a
navigation filter are visited one by one. Each is bit-identical to its scalar counterpart
(``BatchSimulator``, ``SurgeBatch`` and their tests), so a sub-environment flies as alone.

A sub-environment whose episode ends part-way through the ``frame_skip`` steps keeps its
ending state; its simulator is stepped on with the others until the env step is over
(harmless: the next thing it does is a reset, which sets the whole MjData).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from control.autopilot_compiled import surge_update
from control.surge import SurgeController
from control.surge_batch import SurgeBatch

from ..vehicle.batch import BatchSimulator
from ..vehicle.simulator import Simulator, VehicleState
from .base import UUVEnv

# Columns of BatchSimulator.states(): t, x, y, z, phi, theta, psi, u, v, w, p, q, r
_T, _POS, _U = 0, slice(1, 4), 7


class BatchFlight:
    """Physics of ``envs`` (reset ones: each has its ``world``), one batch for all.

    ``episode_started(i)`` after sub-environment ``i`` resets (a new ``World`` means the
    batch is rebuilt before the next step); ``fly(ctrl, active, frame_skip)`` steps them.
    """

    def __init__(self, envs: Sequence[UUVEnv], nthread: int | None = None) -> None:
        self.envs = list(envs)
        n = len(self.envs)
        self.nthread = nthread
        self.states = np.zeros((n, 13))  # each sub-env's state as UUVEnv._state holds it
        self._lo = np.full((n, 3), -np.inf)  # workspace bounds grown by the hull's radius
        self._hi = np.full((n, 3), np.inf)
        self._sims: list[Simulator | None] = [None] * n
        self._batch: BatchSimulator | None = None
        self._surge: SurgeBatch | None = None
        self._has_surge = np.zeros(n, dtype=bool)
        self._varying: set[int] = set()  # sub-envs whose current changes with time or place
        self._nav: set[int] = set()  # sub-envs with a navigation filter (observe="estimate")

    def close(self) -> None:
        if self._batch is not None:
            self._batch.close()
            self._batch = None

    # -- episodes ----------------------------------------------------------------------
    def episode_started(self, i: int) -> None:
        """Take in sub-environment ``i`` just after its ``reset``."""
        env = self.envs[i]
        world = env.world
        assert world is not None
        if self._sims[i] is not world.sim:  # a new scene: the batch must take the new model
            self._sims[i] = world.sim
            self.close()
        self.states[i] = env._state
        self._lo[i], self._hi[i] = world.lo, world.hi
        (self._varying.add if env._current is not None else self._varying.discard)(i)
        (self._nav.add if env._nav is not None else self._nav.discard)(i)
        self._set_surge(i, env._surge)

    def _set_surge(self, i: int, surge: SurgeController | None) -> None:
        self._has_surge[i] = surge is not None
        if surge is None:
            return
        if self._surge is None:  # its rows are overwritten as the sub-envs reset
            self._surge = SurgeBatch([surge] * len(self.envs))
        b = self._surge
        b.u_d[i], b.kp[i], b.ki[i] = surge.u_d, surge.kp, surge.ki
        b.tau_min[i], b.tau_max[i] = surge.tau_min, surge.tau_max
        b.xu[i], b.xuu[i], b.integral[i] = surge.xu, surge.xuu, surge.integral

    def _ensure_batch(self) -> BatchSimulator:
        if self._batch is None:
            if any(s is None for s in self._sims):
                raise RuntimeError("every sub-environment must be reset before stepping")
            self._batch = BatchSimulator(self._sims, nthread=self.nthread)  # type: ignore[arg-type]
        return self._batch

    # -- stepping ----------------------------------------------------------------------
    def fly(
        self, ctrl: np.ndarray, active: np.ndarray, frame_skip: int
    ) -> tuple[list[str], list[str]]:
        """``frame_skip`` control steps with ``ctrl`` (N, 3) held (its tau1 column replaced
        by the surge loop where there is one); ``active`` (N,) marks the sub-envs whose
        episode steps. Returns each sub-env's ending ("" | "contact" | "left_workspace" |
        "diverged") and its detail, as ``UUVEnv.step`` finds them."""
        batch = self._ensure_batch()
        n = len(self.envs)
        envs, sims, st = self.envs, self._sims, self.states
        ending, detail = [""] * n, [""] * n
        running = np.asarray(active, dtype=bool).copy()
        ctrl = np.array(ctrl, dtype=np.float64)
        surge = self._surge if self._has_surge.any() else None
        dt = batch.control_dt
        for _ in range(frame_skip):
            for i in self._varying:  # the water the hull meets now
                if running[i]:
                    s = st[i]
                    current = envs[i]._current.velocity(s[_T], (s[1], s[2], s[3]))  # type: ignore[union-attr]
                    sims[i].set_current(current)  # type: ignore[union-attr]
            if surge is not None:  # the autopilot's speed loop reads what it knows
                u = st[:, _U].copy()
                for i in self._nav:
                    u[i] = envs[i]._estimate.u  # type: ignore[union-attr]
                ctrl[:, 0] = np.where(self._has_surge, surge_update(surge, u, dt), ctrl[:, 0])
            diverged = batch.step(ctrl, raise_on_divergence=False) & running
            new = batch.states()
            for i in np.flatnonzero(diverged).tolist() if diverged.any() else ():
                sim = sims[i]
                assert sim is not None
                ending[i] = "diverged"
                detail[i] = sim.divergence_message(batch.divergence[i])
            running &= ~diverged
            if running.all():  # the common case, cheaper than the masked copy
                st[...] = new
            else:
                st[running] = new[running]
            for i in self._nav:
                if running[i]:  # every control step, as a mission's navigation loop
                    envs[i]._estimate = envs[i]._nav.estimate(VehicleState(*st[i].tolist()))  # type: ignore[union-attr]
            for i in np.flatnonzero(running & (batch.contact_counts > 0)).tolist():
                hit = envs[i].world.obstacle_hit(sims[i].substep_contacts)  # type: ignore[union-attr]
                if hit is not None:
                    ending[i], detail[i] = "contact", hit
                    running[i] = False
            pos = st[:, _POS]
            # World.outside: not (lo <= p <= hi) on every axis; NaN counts as outside.
            outside = running & ~np.all((self._lo <= pos) & (pos <= self._hi), axis=1)
            for i in np.flatnonzero(outside).tolist():
                x, y, z = st[i, _POS].tolist()
                ending[i], detail[i] = "left_workspace", f"at ({x:.1f}, {y:.1f}, {z:.1f})"
            running &= ~outside
            if not running.any():
                break
        return ending, detail
