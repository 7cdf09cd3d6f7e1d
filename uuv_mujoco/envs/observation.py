"""The observation vector and the reward terms: one table each, the code and the docs alike.

Every observation entry is ``clip(value / scale, -1, 1)`` as float32 (depth is mapped onto the
workspace's depth range instead). The scales are chosen so that clipping only hides values the
baseline controllers saturate on anyway (the calibrated FLC saturates at |e| = 0.23 rad and
|de/dt| = 0.62 rad/s), so ``FLCPolicy`` recovers its inputs exactly by multiplying back.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from control.angles import wrap_angle


class Entry(NamedTuple):
    name: str
    value: str  # what is divided by the scale (paper frames: NED, FRD, radians)
    scale: float
    unit: str


# The order is the vector's order; policies read entries by these indices.
OBSERVATION: tuple[Entry, ...] = (
    Entry("heading_error", "wrap(psi_d - psi), LOS heading command minus heading", math.pi, "rad"),
    Entry("heading_error_rate", "-r / cos(theta): the yaw error's rate for a held psi_d", 1.0,
          "rad/s"),
    Entry("pitch_error", "theta_d - theta, LOS pitch command minus pitch (> 0 nose up)",
          math.pi / 2, "rad"),
    Entry("pitch_error_rate", "-q: the pitch error's rate for a held theta_d", 1.0, "rad/s"),
    Entry("cross_track_horizontal", "signed horizontal offset from the active segment "
          "(+ starboard of the path)", 10.0, "m"),
    Entry("cross_track_vertical", "signed vertical offset from the active segment (+ below)",
          10.0, "m"),
    Entry("distance_to_waypoint", "distance to the active waypoint (0..1 after scaling)", 50.0,
          "m"),
    Entry("u", "surge velocity (body, forward)", 2.5, "m/s"),
    Entry("v", "sway velocity (body, starboard)", 1.0, "m/s"),
    Entry("w", "heave velocity (body, down)", 1.0, "m/s"),
    Entry("p", "roll rate (5-DOF, roll locked: -psi_dot sin(theta))", 1.0, "rad/s"),
    Entry("q", "pitch rate", 1.0, "rad/s"),
    Entry("r", "yaw rate", 1.0, "rad/s"),
    Entry("roll", "phi (0 in the 5-DOF set-up)", math.pi, "rad"),
    Entry("pitch", "theta (> 0 nose up)", math.pi / 2, "rad"),
    Entry("heading_to_path", "wrap(psi - course of the active segment)", math.pi, "rad"),
    Entry("depth", "z mapped from the workspace's [min_depth, seabed] onto [-1, 1]", 1.0, "m"),
)  # fmt: skip
INDEX = {e.name: i for i, e in enumerate(OBSERVATION)}
SCALES = np.array([e.scale for e in OBSERVATION], dtype=np.float64)
SIZE = len(OBSERVATION)


def observe(
    s,  # VehicleState
    psi_d: float,
    theta_d: float,
    ye: float,
    ze: float,
    distance: float,
    course: float,
    depth_range: tuple[float, float],
) -> np.ndarray:
    """The normalised float32 observation (a new array each call) for state ``s``."""
    ct = math.cos(s.theta)
    lo, hi = depth_range
    raw = (
        wrap_angle(psi_d - s.psi), -s.r / ct if abs(ct) > 1e-6 else 0.0, theta_d - s.theta, -s.q,
        ye, ze, distance, s.u, s.v, s.w, s.p, s.q, s.r, s.phi, s.theta,
        wrap_angle(s.psi - course), 0.0,
    )  # fmt: skip
    out = np.array(raw, dtype=np.float64) / SCALES
    out[-1] = 2.0 * (s.z - lo) / (hi - lo) - 1.0
    # A diverged state must still be a valid observation: NaN -> 0, then clip.
    return np.clip(np.nan_to_num(out, nan=0.0), -1.0, 1.0).astype(np.float32)


class RewardWeights(NamedTuple):
    """Weights of the reward terms (see ``REWARD_TABLE``)."""

    progress: float = 1.0  # per metre of route covered
    cross_track: float = 0.1  # per metre off the route, per second
    cross_track_cap: float = 10.0  # m: the cross-track term saturates beyond this distance
    effort: float = 0.05  # per second at full |action| on every axis
    goal: float = 10.0  # once, on reaching the goal
    failure: float = 10.0  # once, on contact, leaving the workspace or divergence


REWARD_TABLE = (
    ("progress", "+w_progress * (remaining(k-1) - remaining(k)), remaining = route length "
     "still to fly past the projection on the active segment [m]"),
    ("cross_track", "-w_cross_track * min(d, cap) * dt, d = distance to the route polyline "
     "[m], dt = the env step [s]"),
    ("effort", "-w_effort * mean(action**2) * dt (normalised actions, surge included when in "
     "the action)"),
    ("terminal", "+w_goal on reaching the goal; -w_failure on contact, leaving the workspace "
     "or divergence; 0 otherwise"),
)  # fmt: skip


def observation_table() -> str:
    """The observation entries as a Markdown table (docstrings and docs)."""
    rows = ["| # | name | value | scale |", "|---|---|---|---|"]
    for i, e in enumerate(OBSERVATION):
        scale = "workspace depth" if e.name == "depth" else f"{e.scale:.4g} {e.unit}"
        rows.append(f"| {i} | `{e.name}` | {e.value} | {scale} |")
    return "\n".join(rows)


def reward_table(w: RewardWeights | None = None) -> str:
    """The reward terms with their default weights as a Markdown table."""
    w = w or RewardWeights()
    weights = {
        "progress": f"w_progress = {w.progress:g} /m",
        "cross_track": f"w_cross_track = {w.cross_track:g} /(m s), cap = {w.cross_track_cap:g} m",
        "effort": f"w_effort = {w.effort:g} /s",
        "terminal": f"w_goal = {w.goal:g}, w_failure = {w.failure:g}",
    }
    rows = ["| term | definition | weight |", "|---|---|---|"]
    rows += [f"| `{name}` | {text} | {weights[name]} |" for name, text in REWARD_TABLE]
    return "\n".join(rows)
