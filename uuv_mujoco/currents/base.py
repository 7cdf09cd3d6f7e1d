"""The interface every current model implements, and the package's error type.

A model answers ``velocity(t, position)``: the water velocity in NED (north, east, down;
m/s) at simulation time ``t`` (s) and NED position ``position`` (m, z = depth, down).
Models are cheap enough to call at every control step.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Position = Sequence[float] | FloatArray

__all__ = ["MAX_SPEED", "CurrentError", "CurrentModel", "FloatArray", "Position"]


MAX_SPEED = 10.0  # m/s: beyond any ocean current (and 4x the hull's top speed)


class CurrentError(ValueError):
    """Bad current input. ``loc`` is the field path (``current.file``); ``message`` one line.

    ``str()`` is ``"<loc>: <message>"``, so a scenario loader can prefix its file name.
    """

    def __init__(self, loc: str, message: str) -> None:
        self.loc = loc
        self.message = " ".join(message.split())
        super().__init__(f"{loc}: {self.message}")


class CurrentModel(ABC):
    """Water velocity in NED at a time and a NED position."""

    @abstractmethod
    def velocity(self, t: float, position: Position) -> FloatArray:
        """NED water velocity (m/s), shape (3,), at time ``t`` (s) and NED ``position`` (m).

        The returned array may be shared and read-only: copy it before writing to it.
        """

    @abstractmethod
    def max_speed_bound(self) -> float:
        """An upper bound of |velocity| over all times and positions (may be ``inf``)."""

    @abstractmethod
    def describe(self) -> str:
        """A one-line human description."""

    def reset(self) -> None:  # noqa: B027 - stateless models need nothing
        """Return to the initial state (stochastic models); stateless models do nothing."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__}: {self.describe()}>"


def frozen(v: Sequence[float] | FloatArray) -> FloatArray:
    """A read-only float64 copy."""
    a = np.array(v, dtype=float)
    a.setflags(write=False)
    return a


def fmt_vec(v: Sequence[float] | FloatArray, digits: int = 3) -> str:
    return "(" + ", ".join(f"{float(c):.{digits}g}" for c in v) + ")"
