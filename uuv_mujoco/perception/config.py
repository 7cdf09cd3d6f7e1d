"""What ``[perception]`` holds, checked here so every error names its field.

No mujoco here: the scenario loader imports this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

MapMode = Literal["known", "unknown", "partial"]


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return v


@dataclass(frozen=True)
class SonarConfig:
    """A forward-looking multibeam fan: ``beams_h`` x ``beams_v`` beams spread evenly over
    ``fov_h_deg`` x ``fov_v_deg`` about the ``sonar`` site's forward axis."""

    fov_h_deg: float = 120.0
    fov_v_deg: float = 20.0
    beams_h: int = 64
    beams_v: int = 8
    range: tuple[float, float] = (1.0, 60.0)  # m, [min, max]
    rate_hz: float = 5.0
    range_sd: float = 0.05  # m, Gaussian range noise
    dropout: float = 0.02  # probability that a beam returns nothing

    def __post_init__(self) -> None:
        p = "perception.sonar"
        for key in ("fov_h_deg", "fov_v_deg"):
            v = _finite(f"{p}.{key}", getattr(self, key))
            if not 0.0 < v <= 180.0:
                raise ValueError(f"{p}.{key}: must be in (0, 180] deg, got {v:g}")
        for key in ("beams_h", "beams_v"):
            n = getattr(self, key)
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 1024:
                raise ValueError(f"{p}.{key}: must be an integer in [1, 1024], got {n!r}")
        r = tuple(self.range)
        if len(r) != 2:
            raise ValueError(f"{p}.range: must be [min, max], got {list(r)!r}")
        lo, hi = (_finite(f"{p}.range", x) for x in r)
        if not 0.0 <= lo < hi:
            raise ValueError(f"{p}.range: must be [min, max] with 0 <= min < max, got {list(r)}")
        object.__setattr__(self, "range", (lo, hi))
        if not 0.0 < _finite(f"{p}.rate_hz", self.rate_hz) <= 1000.0:
            raise ValueError(f"{p}.rate_hz: must be in (0, 1000], got {self.rate_hz:g}")
        if not _finite(f"{p}.range_sd", self.range_sd) >= 0.0:
            raise ValueError(f"{p}.range_sd: must be >= 0, got {self.range_sd:g}")
        if not 0.0 <= _finite(f"{p}.dropout", self.dropout) < 1.0:
            raise ValueError(f"{p}.dropout: must be in [0, 1), got {self.dropout:g}")

    @property
    def n_beams(self) -> int:
        return self.beams_h * self.beams_v


@dataclass(frozen=True)
class PerceptionConfig:
    """``[perception]``: what the planner knows, the sonar, the map and the replanning."""

    map: MapMode = "known"
    sonar: SonarConfig = field(default_factory=SonarConfig)
    resolution: float = 0.5  # m, the occupancy map's cell edge
    replan_budget_s: float = 0.3  # wall clock per replan
    replan_max_iterations: int = 1500  # the budget that binds, for determinism
    replan_attempts: int = 5  # failed replans in a row before the mission fails
    # Surge no faster than the route's corridor has been seen free (perception/governor.py).
    speed_governor: bool = False
    # Replanned legs climb or dive no steeper than the fan's vertical half-angle, so the
    # fan looks where the vehicle goes.
    pitch_within_fan: bool = False

    def __post_init__(self) -> None:
        p = "perception"
        if self.map not in ("known", "unknown", "partial"):
            raise ValueError(f"{p}.map: must be 'known', 'unknown' or 'partial', got {self.map!r}")
        if not _finite(f"{p}.resolution", self.resolution) > 0.0:
            raise ValueError(f"{p}.resolution: must be > 0 m, got {self.resolution:g}")
        if not _finite(f"{p}.replan_budget_s", self.replan_budget_s) > 0.0:
            raise ValueError(f"{p}.replan_budget_s: must be > 0 s, got {self.replan_budget_s:g}")
        for key in ("replan_max_iterations", "replan_attempts"):
            n = getattr(self, key)
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10_000_000:
                raise ValueError(f"{p}.{key}: must be an integer >= 1, got {n!r}")
        for key in ("speed_governor", "pitch_within_fan"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{p}.{key}: must be true or false, got {getattr(self, key)!r}")

    @property
    def active(self) -> bool:
        """Does the vehicle sense and replan? (``known`` is the paper's mission.)"""
        return self.map != "known"
