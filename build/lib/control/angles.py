"""Angle helpers (the smallest signed angle, Fossen's ``ssa``).

Plain ``math`` for scalars (the per-step path); numpy only when an array is passed.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np

_PI = math.pi
_TWO_PI = 2.0 * math.pi


@overload
def wrap_angle(a: float) -> float: ...
@overload
def wrap_angle(a: np.ndarray) -> np.ndarray: ...
def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (rad) to [-pi, pi).

    ``wrap_angle(psi_d - psi)`` is the yaw error: psi_d = 179 deg, psi = -179 deg gives -2 deg,
    not 358 deg. Scalars use ``math`` (fast, returns ``float``); arrays use numpy elementwise.
    """
    if isinstance(a, np.ndarray):
        return np.mod(a + _PI, _TWO_PI) - _PI
    a = float(a)
    if -_PI <= a < _PI:
        return a
    return math.fmod(math.fmod(a + _PI, _TWO_PI) + _TWO_PI, _TWO_PI) - _PI
