"""`uuv-sim open-loop`: user-recorded inputs against MuJoCo or the reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco.cli import main


def _inputs(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "inputs.csv"
    p.write_text(text)
    return p


GOOD = "t,tau1,tau5,tau6\n0,100,0,0\n2,100,0,20\n4,100,0,-20\n6,0,0,0\n"


def test_mujoco_and_reference_agree_on_a_recorded_input(tmp_path: Path) -> None:
    src = _inputs(tmp_path, GOOD)
    runs = {}
    for model in ("mujoco", "reference"):
        out = tmp_path / model
        assert main(["open-loop", str(src), "--out", str(out), "--model", model, "--quiet"]) == 0
        lines = (out / "trajectory.csv").read_text().splitlines()
        header = lines[0].split(",")
        assert ",".join(header[:14]) == "t,x,y,z,theta,psi,u,v,w,q,r,tau1,tau5,tau6"
        runs[model] = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    a, b = runs["mujoco"], runs["reference"]
    assert a.shape == b.shape == (601, len(header))  # one row per 0.01 s control step
    assert np.allclose(a[:, :14], b[:, :14], atol=1e-6)
    assert a[0, 1:11] == pytest.approx(np.zeros(10))  # from rest at the origin
    assert a[250, 13] == 20.0  # inputs held piecewise constant


@pytest.mark.parametrize(
    "text, needle",
    [
        ("t,tau1,tau6\n0,1,2\n", "header"),
        ("t,tau1,tau5,tau6\n0,1,2,3\n0,1,2,3\n", "increasing"),
        ("t,tau1,tau5,tau6\n0,1,nan,3\n1,0,0,0\n", "NaN"),
        ("t,tau1,tau5,tau6\n0,1,x,3\n", "not a number"),
    ],
)
def test_bad_inputs_exit_2_with_one_line(tmp_path: Path, capsys, text: str, needle: str) -> None:
    out = tmp_path / "out"
    assert main(["open-loop", str(_inputs(tmp_path, text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_missing_input_file(tmp_path: Path, capsys) -> None:
    assert main(["open-loop", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
