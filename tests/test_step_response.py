"""The paper's step-response comparison on the MuJoCo vehicle (Table 2)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from uuv_mujoco.cli import main
from uuv_mujoco.studies import step_response as sr


def test_step_response_command_writes_table_metrics_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "sr"
    assert main(["step-response", "--out", str(out), "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for name in ("flc", "flc_literal", "pd"):
        for angle in ("psi", "theta"):
            assert set(metrics[name][angle]) == {
                "mse",
                "steady_state_error",
                "overshoot",
                "response_time",
            }
    for f in (
        "table.md",
        "trajectory_flc.csv",
        "trajectory_pd.csv",
        "step_psi.png",
        "step_theta.png",
    ):
        assert (out / f).is_file(), f
    assert "1e-10" in (out / "table.md").read_text() or "1e-10" in (
        out / "table.md"
    ).read_text().replace("1e-10", "1e-10")


def test_the_papers_claims_on_our_vehicle() -> None:
    res = sr.run_experiment()
    m = {k: v["metrics"] for k, v in res.items()}
    c = sr.claims(m)
    assert c["flc_overshoot_below_pd_psi"] and c["flc_overshoot_below_pd_theta"]
    assert c["steady_state_within_0.01"]
    assert c["pd_faster_theta"]
    # Measured here: on the roll-locked MuJoCo vehicle the calibrated FLC settles psi
    # slightly faster than the saturated PD (2.37 s vs 2.59 s); the paper has 3.88 vs 2.42.
    assert m["flc"]["psi"]["response_time"] < 3.0 and m["pd"]["psi"]["response_time"] < 3.0
    # The literal reading is far weaker, as the quick check in the issue found.
    assert m["flc_literal"]["psi"]["response_time"] > 2 * m["flc"]["psi"]["response_time"]
    # MSE of a 0.57 rad step over 10 s is of order 1e-2, not the paper's 1e-10.
    assert all(m[k][a]["mse"] > 1e-3 for k in m for a in ("psi", "theta"))
    assert all(
        math.isfinite(m[k][a]["response_time"]) for k in ("flc", "pd") for a in ("psi", "theta")
    )


def test_tune_flc_writes_a_parameter_file_a_scenario_can_use(tmp_path: Path) -> None:
    from control import FuzzyController

    out = tmp_path / "flc.json"
    args = ["tune-flc", "--out", str(out), "--maxiter", "1", "--popsize", "2", "--quiet"]
    assert main(args) == 0
    data = json.loads(out.read_text())
    pitch = FuzzyController.from_params(data["pitch"])
    assert abs(pitch(0.3, 0.0)) > 0
    assert main(args) == 2  # no overwrite without --force
