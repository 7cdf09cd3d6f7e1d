"""The imported ``control`` is ours; its import rules; the 1-DOF paper claims."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import control
from control import FuzzyController, LOSGuidance, PDController, SurgeController, wrap_angle

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "control"


def test_control_is_this_repos_package() -> None:
    assert Path(control.__file__).resolve().parent == PKG
    assert all(callable(x) for x in (FuzzyController, LOSGuidance, PDController, wrap_angle))
    assert SurgeController is not None
    assert not hasattr(control, "tf")  # python-control's transfer-function API


def test_control_imports_numpy_and_stdlib_only() -> None:
    allowed = set(sys.stdlib_module_names) | {"numpy", "control"}
    for path in sorted(PKG.glob("*.py")):
        tree = ast.parse(path.read_text())
        top_level = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                root = name.split(".")[0]
                if root == "scipy":
                    # Only the calibration script, and only lazily (inside a function).
                    assert path.name == "calibrate_1dof.py", path
                    assert id(node) not in top_level, path
                    continue
                assert root in allowed, f"{path.name} imports {name}"


def test_one_dof_paper_claims_hold_for_calibrated_flc() -> None:
    from control.calibrate_1dof import evaluate

    pd = {"theta": PDController.paper_pitch(), "psi": PDController.paper_yaw()}
    flc = {"theta": FuzzyController.calibrated_pitch(), "psi": FuzzyController.calibrated_yaw()}
    for axis in ("theta", "psi"):
        m_pd = evaluate(pd[axis], axis)
        m_flc = evaluate(flc[axis], axis)
        assert m_flc["overshoot"] < m_pd["overshoot"], axis
        assert m_pd["response_time"] < m_flc["response_time"], axis
        assert abs(m_pd["steady_state_error"]) <= 0.01, axis
        assert abs(m_flc["steady_state_error"]) <= 0.01, axis
