"""Guidance and control for the uuv-mujoco project (imports numpy and the stdlib only).

Not to be confused with the ``control`` distribution (python-control): this package is the
project's own; ``control.FuzzyController`` exists only here.

    from control import FuzzyController, PDController, LOSGuidance, SurgeController, wrap_angle
    LOSGuidance(waypoints, mode="lookahead", law="alos")  # or "ilos"; "los" is the default
"""

from control.angles import wrap_angle
from control.fuzzy import (
    CALIBRATED_PITCH_SCALING,
    CALIBRATED_YAW_SCALING,
    RULE_TABLE,
    FuzzyController,
    benchmark_eval_us,
)
from control.los import DEFAULT_ACCEPTANCE_RADIUS, DEFAULT_LOOKAHEAD, LOSCommand, LOSGuidance
from control.los_laws import (
    DEFAULT_ALPHA_MAX,
    DEFAULT_BETA_MAX,
    DEFAULT_DESIGN_SPEED,
    LAWS,
    ALOSLaw,
    ILOSLaw,
)
from control.pd import FilteredDifference, PDController, error_rate
from control.surge import DEFAULT_TAU1_LIMIT, SurgeController

__all__ = [
    "CALIBRATED_PITCH_SCALING",
    "CALIBRATED_YAW_SCALING",
    "DEFAULT_ACCEPTANCE_RADIUS",
    "DEFAULT_ALPHA_MAX",
    "DEFAULT_BETA_MAX",
    "DEFAULT_DESIGN_SPEED",
    "DEFAULT_LOOKAHEAD",
    "DEFAULT_TAU1_LIMIT",
    "LAWS",
    "RULE_TABLE",
    "ALOSLaw",
    "FilteredDifference",
    "FuzzyController",
    "ILOSLaw",
    "LOSCommand",
    "LOSGuidance",
    "PDController",
    "SurgeController",
    "benchmark_eval_us",
    "error_rate",
    "wrap_angle",
]
