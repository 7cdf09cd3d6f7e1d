"""The controller study on the REMUS 100 with fins (``uuv-sim step-response --vehicle
remus100``): ``controller_study``'s parts flown through the fin allocation.

The paper's steps (``remus_step``: from the cruise speed, in open water), held-out steps of
0.2, 0.8 and 1.2 rad in both angles (stepped together, as for the uuv), and the REMUS's
bundled missions, for the calibrated FLC, the paper's PD and the tuned PD. At 2 m/s the
stern planes hold at most about 0.7 rad of pitch against the righting moment W BG
sin(theta): the 0.8 rad step stalls short of it, the 1.2 rad one reads "never".
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..mission import run_mission
from ..paths import default_scenario
from ..scenario import load_scenario
from . import remus_step as rs
from .controller_study import HELDOUT_AMPLITUDES, MISSION_KEYS, attitude_integrals, with_controller
from .step_response import claims

MISSIONS = ("remus100_dense_field", "remus100_paper")
FIN_KEYS = ("fin_saturation_fraction_pitch", "fin_saturation_fraction_yaw")


def heldout(
    surge_speed: float = rs.SURGE_SPEED,
    duration: float = rs.DURATION,
    amplitudes: tuple[float, ...] = HELDOUT_AMPLITUDES,
) -> dict[str, dict[str, Any]]:
    """amplitude -> controller -> per-angle metrics, both set points stepped together."""
    every = rs.controllers()
    out: dict[str, dict[str, Any]] = {}
    for a in amplitudes:
        out[f"{a:g}"] = {}
        for name in rs.STUDY_CONTROLLERS:
            rows, limit = rs.simulate(*every[name], surge_speed, duration, a, a)
            out[f"{a:g}"][name] = rs.metrics_of(rows, limit)
    return out


def missions(names: tuple[str, ...] = MISSIONS) -> dict[str, dict[str, Any]]:
    """mission -> controller -> the verdict, tracking, fin saturation and attitude integrals."""
    out: dict[str, dict[str, Any]] = {}
    for mission in names:
        sc = load_scenario(default_scenario(mission))
        out[mission] = {}
        for name in rs.STUDY_CONTROLLERS:
            res = run_mission(with_controller(sc, name))
            m = {k: res.metrics.get(k) for k in (*MISSION_KEYS, *FIN_KEYS)}
            out[mission][name] = m | {"attitude": attitude_integrals(res.log)}
    return out


def study(
    surge_speed: float = rs.SURGE_SPEED,
    duration: float = rs.DURATION,
    amplitudes: tuple[float, ...] = HELDOUT_AMPLITUDES,
    mission_names: tuple[str, ...] = MISSIONS,
) -> dict[str, Any]:
    """Everything ``metrics.json`` holds; ``rows`` carries the training trajectories."""
    result: dict[str, Any] = rs.study(surge_speed=surge_speed, duration=duration)
    result["claims"] = claims(result["metrics"])
    result["heldout"] = heldout(surge_speed, duration, amplitudes)
    if mission_names:
        result["missions"] = missions(mission_names)
    return result


def _num(v: Any) -> str:
    if v is None:
        return "-"
    return "never" if isinstance(v, float) and math.isinf(v) else f"{v:.3g}"


def table_markdown(result: dict[str, Any]) -> str:
    lines = ["# FLC against PD on the REMUS 100 (fins)", "", rs.table_markdown(result).rstrip()]
    lines += ["", "## Held-out steps (both angles stepped by the amplitude)", "",
              "| amplitude (rad) | controller | D psi | T_r psi (s) | D theta | T_r theta (s) "
              "| peak fin (deg) | at fin limit (s) | IAE psi | IAE theta |",
              "|" + "---|" * 10]  # fmt: skip
    for amp, by_ctrl in result["heldout"].items():
        for name, m in by_ctrl.items():
            p, q = m["psi"], m["theta"]
            lines.append(
                f"| {amp} | {name} | {_num(p['overshoot'])} | {_num(p['rise_time'])} | "
                f"{_num(q['overshoot'])} | {_num(q['rise_time'])} | "
                f"{max(p['peak_fin_deg'], q['peak_fin_deg']):.1f} | "
                f"{max(p['time_at_fin_limit_s'], q['time_at_fin_limit_s']):.2f} | "
                f"{_num(p['iae'])} | {_num(q['iae'])} |"
            )
    if "missions" in result:
        lines += ["", "## Missions", "",
                  "| mission | controller | success | cross-track RMS (m) | max (m) | time (s) "
                  "| min clearance (m) | contacts | fin sat pitch | fin sat yaw | IAE psi "
                  "| IAE theta |", "|" + "---|" * 12]  # fmt: skip
        for mission, by_ctrl in result["missions"].items():
            for name, m in by_ctrl.items():
                ok = "yes" if m["success"] else f"no: {m['failure']}"
                att = m["attitude"]
                lines.append(
                    f"| {mission} | {name} | {ok} | {_num(m['cross_track_rms'])} | "
                    f"{_num(m['cross_track_max'])} | {m['mission_time']:.1f} | "
                    f"{_num(m['min_clearance'])} | {m['contacts']} | "
                    + " | ".join(_num(m[k]) for k in FIN_KEYS)
                    + f" | {_num(att['psi']['iae'])} | {_num(att['theta']['iae'])} |"
                )
    lines += ["", "## The paper's claims on the REMUS (flc against the paper's pd)", ""]
    lines += [f"- {k}: {'holds' if v else 'does NOT hold'}" for k, v in result["claims"].items()]
    return "\n".join(lines) + "\n"


def write_study(
    out: Path, surge_speed: float = 0.0, quiet: bool = False, with_missions: bool = True, **kw
) -> bool:
    """metrics.json, table.md and one trajectory CSV per controller (the paper's steps) in
    ``out``; ``surge_speed`` 0 is ``remus_step.SURGE_SPEED``; ``kw`` goes to ``study``."""
    from ..outputs import write_atomic, write_csv, write_json

    if not with_missions:
        kw["mission_names"] = ()
    result = study(surge_speed=surge_speed if surge_speed > 0 else rs.SURGE_SPEED, **kw)
    rows = result.pop("rows")
    write_json(out / "metrics.json", result)
    write_atomic(out / "table.md", table_markdown(result))
    for name, r in rows.items():
        write_csv(out / f"trajectory_{name}.csv", rs.COLUMNS, r)
    if not quiet:
        print((out / "table.md").read_text())
    return True
