"""A depth profile: a horizontal current in a fixed direction whose speed varies with depth.

Two classical shapes, with ``H`` the seabed depth and ``z`` the depth (m, positive down),
``z`` clamped to ``[0, H]``:

* ``power`` (the 1/7 power law of a boundary layer over the seabed, with height above
  the bed ``H - z``)::

      V(z) = V_surface * ((H - z) / H) ** exponent          (exponent = 1/7 by default)

  so ``V(0) = V_surface`` and ``V(H) = 0``.
* ``linear`` (a uniform shear)::

      V(z) = V_surface + (V_bottom - V_surface) * z / H

The velocity is ``V(z) * (cos beta, sin beta, 0)`` in NED, with ``beta`` the direction the
water flows toward, measured from north toward east.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from .base import CurrentModel, FloatArray, Position

__all__ = ["ProfileCurrent"]

Shape = Literal["power", "linear"]


class ProfileCurrent(CurrentModel):
    """V(z) in direction ``direction`` (rad, from north toward east); see the module doc."""

    def __init__(
        self,
        shape: Shape,
        surface_speed: float,
        direction: float,
        seabed_depth: float,
        exponent: float = 1.0 / 7.0,
        bottom_speed: float = 0.0,
    ) -> None:
        if shape not in ("power", "linear"):
            raise ValueError(f"shape: must be 'power' or 'linear', got {shape!r}")
        values = (surface_speed, direction, seabed_depth, exponent, bottom_speed)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"profile parameters must be finite, got {values}")
        if seabed_depth <= 0 or exponent <= 0:
            raise ValueError("seabed_depth and exponent must be > 0")
        self.shape: Shape = shape
        self.surface_speed = float(surface_speed)
        self.bottom_speed = float(bottom_speed) if shape == "linear" else 0.0
        self.direction = float(direction)
        self.seabed_depth = float(seabed_depth)
        self.exponent = float(exponent)
        self._cos = math.cos(self.direction)
        self._sin = math.sin(self.direction)

    def speed(self, depth: float) -> float:
        """V(z) at ``depth`` (m, positive down), with the depth clamped to [0, seabed]."""
        h = self.seabed_depth
        z = min(max(float(depth), 0.0), h)
        if self.shape == "power":
            return self.surface_speed * ((h - z) / h) ** self.exponent
        return self.surface_speed + (self.bottom_speed - self.surface_speed) * z / h

    def velocity(self, t: float, position: Position) -> FloatArray:
        s = self.speed(position[2])
        return np.array((s * self._cos, s * self._sin, 0.0))

    def max_speed_bound(self) -> float:
        # Both shapes are monotonic in z, so the extremes are at the surface and the seabed.
        return max(abs(self.surface_speed), abs(self.bottom_speed))

    def describe(self) -> str:
        form = (
            f"power law (exponent {self.exponent:.3g}), 0 at the seabed"
            if self.shape == "power"
            else f"linear shear to {self.bottom_speed:.3g} m/s at the seabed"
        )
        return (
            f"depth-profile current: {self.surface_speed:.3g} m/s at the surface toward "
            f"{math.degrees(self.direction):.4g} deg, {form} ({self.seabed_depth:.4g} m)"
        )
