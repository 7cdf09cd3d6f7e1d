"""The scenario file's ``[perception]`` table (pydantic v2, the style of ``scenario/schema.py``).

Types are checked here (strict, unknown keys rejected); the ranges in ``PerceptionConfig``,
whose errors name the field (``perception.sonar.fov_h_deg: ...``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from .config import PerceptionConfig, SonarConfig

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class SonarFile(_Model):
    fov_h_deg: Finite = 120.0
    fov_v_deg: Finite = 20.0
    beams_h: int = 64
    beams_v: int = 8
    range: Annotated[list[Finite], Field(min_length=2, max_length=2)] = Field(
        default_factory=lambda: [1.0, 60.0]
    )
    rate_hz: Finite = 5.0
    range_sd: Finite = 0.05
    dropout: Finite = 0.02


class PerceptionFile(_Model):
    map: Literal["known", "unknown", "partial"] = "known"
    sonar: SonarFile = Field(default_factory=SonarFile)
    resolution: Finite = 0.5
    replan_budget_s: Finite = 0.3
    replan_max_iterations: int = 1500
    replan_attempts: int = 5
    speed_governor: bool = False
    pitch_within_fan: bool = False


def perception_config_from_file(f: PerceptionFile | None) -> PerceptionConfig:
    """The ``PerceptionConfig`` of a ``[perception]`` table (ValueError naming the field)."""
    if f is None:
        return PerceptionConfig()
    s = f.sonar.model_dump()
    s["range"] = tuple(s["range"])
    return PerceptionConfig(
        map=f.map,
        sonar=SonarConfig(**s),
        resolution=f.resolution,
        replan_budget_s=f.replan_budget_s,
        replan_max_iterations=f.replan_max_iterations,
        replan_attempts=f.replan_attempts,
        speed_governor=f.speed_governor,
        pitch_within_fan=f.pitch_within_fan,
    )
