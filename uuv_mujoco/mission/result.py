"""What a mission leaves: its events and its result (plan, log, metrics)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .log import MissionLog
    from .routing import RoutePlan


@dataclass
class MissionEvent:
    time: float
    kind: str  # "waypoint", "contact", "diverged", "time_limit", "done"
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass
class MissionResult:
    scenario: Scenario
    seed: int
    plan: RoutePlan
    log: MissionLog | None
    events: list[MissionEvent]
    metrics: dict[str, Any]
    geom_names: dict[int, str] = field(default_factory=dict)
    # With sensors: their raw records (sensors.npz) and the estimate (navigation.npz).
    sensors: dict[str, Any] | None = None
    navigation: dict[str, Any] | None = None
    # With [perception]: the occupancy map at the end (map.npz).
    perception_map: dict[str, Any] | None = None

    @property
    def success(self) -> bool:
        return bool(self.metrics.get("success"))

    @property
    def failure_reason(self) -> str | None:
        return self.metrics.get("failure")
