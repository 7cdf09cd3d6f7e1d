"""The process-wide ``mjcb_passive`` dispatcher shared by every simulator.

MuJoCo's callbacks are global to the process, and with one installed MuJoCo's own model
compiler fails (it runs passive forces on an internal MjData that Python cannot wrap). So
the dispatcher is installed only while one of our simulators steps, under one lock, and
routes each MjData to the kernel registered for it; data no simulator owns gets no forces.
A callback that someone else installed is put back afterwards.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import mujoco

_kernels: dict[int, Callable[[], None]] = {}
_lock = threading.RLock()


def _dispatch(model: mujoco.MjModel, data: mujoco.MjData, _get=_kernels.get) -> None:
    kernel = _get(id(data))
    if kernel is not None:
        kernel()


def register(data: mujoco.MjData, kernel: Callable[[], None]) -> int:
    """Apply ``kernel`` whenever MuJoCo computes passive forces for ``data``."""
    with _lock:
        _kernels[id(data)] = kernel
    return id(data)


def unregister(key: int) -> None:
    with _lock:
        _kernels.pop(key, None)


def step(model: mujoco.MjModel, data: mujoco.MjData, nstep: int) -> None:
    """``mj_step`` ``nstep`` times with the hydrodynamic kernels active."""
    with _lock:
        previous = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(_dispatch)
        try:
            mujoco.mj_step(model, data, nstep)
        finally:
            mujoco.set_mjcb_passive(previous)


def forward(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """``mj_forward`` with the hydrodynamic kernels active (fills qacc, sensors)."""
    with _lock:
        previous = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(_dispatch)
        try:
            mujoco.mj_forward(model, data)
        finally:
            mujoco.set_mjcb_passive(previous)


def active_count() -> int:
    return len(_kernels)
