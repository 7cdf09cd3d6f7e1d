"""The two ways the hydrodynamic forces reach MuJoCo, behind one small interface.

``PluginHydro``: the model's own ``uuv.hydrodynamics`` engine plugin. The forces are part of
``mj_step``; the current and a test force live in the plugin's per-MjData state, so any
number of simulators step in parallel threads.

``PythonHydro``: the plain-float kernels of ``kernels.py`` through the process-wide
``mjcb_passive`` dispatcher (``callbacks.py``). Every simulator of a process is serialised
under its lock. It is the oracle the plugin is tested against, and it runs the 5-DOF
``paper-exact`` option.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Sequence

import mujoco

from . import callbacks
from .hydrodynamics import HydroParams
from .kernels import make_kernel_5dof, make_kernel_5dof_paper_exact, make_kernel_6dof

NSTATE = 6  # plugin state: current NED (3), external body force FRD (3)


class PluginHydro:
    """Forces from the engine plugin declared on the hull body."""

    name = "plugin"

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, hull_id: int) -> None:
        instance = int(model.body_plugin[hull_id])
        if instance < 0:
            raise ValueError("the hull body carries no uuv.hydrodynamics plugin instance")
        adr = int(model.plugin_stateadr[instance])
        self.model, self.data = model, data
        self._state = memoryview(data.plugin_state)[adr : adr + NSTATE]
        self._values = [0.0] * NSTATE

    def step(self, n: int) -> None:
        mujoco.mj_step(self.model, self.data, n)

    def forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    def set_current(self, ned: Sequence[float]) -> None:
        state, values = self._state, self._values
        for k in range(3):
            state[k] = values[k] = float(ned[k])

    def set_external(self, frd: Sequence[float]) -> None:
        state, values = self._state, self._values
        for k in range(3):
            state[3 + k] = values[3 + k] = float(frd[k])

    def after_reset(self) -> None:
        # mj_resetData reruns the plugin's reset, which restores its configured current.
        for k, v in enumerate(self._values):
            self._state[k] = v

    def close(self) -> None:
        pass


class PythonHydro:
    """Forces from the Python kernels, run by the global passive callback."""

    name = "python"

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        params: HydroParams,
        dynamics: str,
        dof: int,
        actuator_ids: Sequence[int],
        ctrl_range: Sequence[tuple[float, float]],
    ) -> None:
        self.model, self.data = model, data
        self._current = [0.0, 0.0, 0.0]
        self._external = [0.0, 0.0, 0.0]
        self._paper_exact = dynamics == "paper-exact"
        ctrl = memoryview(data.ctrl)
        (l1, h1), (l5, h5), (l6, h6) = ((float(a), float(b)) for a, b in ctrl_range)
        i1, i5, i6 = actuator_ids

        def ctrl_surge() -> float:
            return min(max(ctrl[i1], l1), h1)

        def ctrl_all() -> tuple[float, float, float]:
            return (
                min(max(ctrl[i1], l1), h1),
                min(max(ctrl[i5], l5), h5),
                min(max(ctrl[i6], l6), h6),
            )

        make: Callable[..., Callable[[], None]]
        if self._paper_exact:
            if dof != 5:
                raise ValueError("the paper-exact dynamics exist for the 5-DOF set-up only")
            make, ctrl_fn = make_kernel_5dof_paper_exact, ctrl_all
        else:
            make = make_kernel_5dof if dof == 5 else make_kernel_6dof
            ctrl_fn = ctrl_surge  # type: ignore[assignment]
        g = model.opt.gravity
        gravity = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])  # as the plugin does
        kernel = make(
            params,
            gravity,
            memoryview(data.qpos),
            memoryview(data.qvel),
            memoryview(data.qfrc_passive),
            ctrl_fn,
            self._current,
            self._external,
        )
        key = callbacks.register(data, kernel)
        self._finalizer = weakref.finalize(self, callbacks.unregister, key)

    def step(self, n: int) -> None:
        callbacks.step(self.model, self.data, n)

    def forward(self) -> None:
        callbacks.forward(self.model, self.data)

    def set_current(self, ned: Sequence[float]) -> None:
        values = (float(ned[0]), float(ned[1]), float(ned[2]))
        if self._paper_exact and any(values):
            raise ValueError("the paper-exact option has no water current (Eq. 13 has none)")
        self._current[:] = values

    def set_external(self, frd: Sequence[float]) -> None:
        self._external[:] = (float(frd[0]), float(frd[1]), float(frd[2]))

    def after_reset(self) -> None:
        pass

    def close(self) -> None:
        self._finalizer()
