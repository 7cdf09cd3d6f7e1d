"""A uniform, steady current."""

from __future__ import annotations

import math
from collections.abc import Sequence

from .base import CurrentModel, FloatArray, Position, fmt_vec, frozen

__all__ = ["ConstantCurrent"]


class ConstantCurrent(CurrentModel):
    """The same NED velocity (m/s) everywhere, at all times."""

    def __init__(self, velocity_ned: Sequence[float] | FloatArray) -> None:
        v = frozen(velocity_ned)
        if v.shape != (3,) or not all(math.isfinite(c) for c in v):
            raise ValueError(f"velocity_ned: needs 3 finite numbers, got {velocity_ned!r}")
        self.velocity_ned = v

    def velocity(self, t: float, position: Position) -> FloatArray:
        return self.velocity_ned  # read-only, so sharing it is safe

    def max_speed_bound(self) -> float:
        return math.hypot(*self.velocity_ned)

    def describe(self) -> str:
        return (
            f"constant current {fmt_vec(self.velocity_ned)} m/s NED, "
            f"|v| = {self.max_speed_bound():.3g} m/s"
        )
