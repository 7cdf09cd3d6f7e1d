"""Guidance in ocean currents on the MuJoCo vehicle: LOS against theory, ILOS/ALOS to zero."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco import paths, run_mission
from uuv_mujoco.cli import main
from uuv_mujoco.scenario import load_scenario, scenario_from_dict

CRUISE = 0.7
LOOKAHEAD = 6.0


def leg(law: str, current: list[float], **guidance) -> tuple[dict, np.ndarray]:
    """A straight 300 m leg north at 10 m depth; the log's rows past the halfway point."""
    data = {
        "workspace": {"x": [-10.0, 320.0], "y": [-40.0, 40.0], "depth": [0.0, 30.0]},
        "route": {"waypoints": [[0.0, 0.0, 10.0], [300.0, 0.0, 10.0]]},
        "current": {"velocity_ned": current},
        "guidance": {"law": law, **guidance},
        "timing": {"time_limit": 800.0},
    }
    result = run_mission(scenario_from_dict(data))
    log = result.log.data
    cols = {c: i for i, c in enumerate(("t", "x", "y", "z"))}
    second_half = log[log[:, cols["x"]] > 150.0]
    return result.metrics, second_half[:, [cols["y"], cols["z"]]] - [0.0, 10.0]


def lookahead_offset(cross: float) -> float:
    """Steady LOS offset in a cross-current: the surge loop holds the body-axis ground speed
    u_g at the cruise speed, so the water speed u_r solves u_r - cross^2 / u_r = u_g; ground
    motion along the path needs sin(heading - path) = -cross / u_r, and LOS commands
    atan(offset / lookahead) of it."""
    u_r = (CRUISE + math.sqrt(CRUISE**2 + 4 * cross**2)) / 2
    return LOOKAHEAD * math.tan(math.asin(cross / u_r))


def test_the_theory_of_the_lookahead_offset() -> None:
    assert lookahead_offset(0.0) == 0.0
    assert lookahead_offset(0.3) == pytest.approx(2.39, abs=0.01)


@pytest.mark.parametrize(
    ("current", "axis", "sign"),
    [([0.0, 0.3, 0.0], 0, 1.0), ([0.0, 0.0, 0.1], 1, 1.0), ([0.0, 0.0, -0.1], 1, -1.0)],
)
def test_lookahead_los_settles_at_the_theoretical_offset(current, axis, sign) -> None:
    m, off = leg("los", current, mode="lookahead")
    assert m["success"], m["failure"]
    theory = sign * lookahead_offset(abs(current[1] or current[2]))
    tail = off[len(off) // 2 :, axis]  # settled
    assert np.mean(tail) == pytest.approx(theory, rel=0.10), (np.mean(tail), theory)
    assert np.ptp(tail) < 0.05 * abs(theory)  # steady, not oscillating
    # Downstream: east of the path (+y) in an eastward current, below it in a downward one.
    assert np.sign(np.mean(tail)) == sign


@pytest.mark.parametrize("law", ["ilos", "alos"])
@pytest.mark.parametrize(("current", "axis"), [([0.0, 0.3, 0.0], 0), ([0.0, 0.0, 0.1], 1)])
def test_integral_and_adaptive_los_remove_the_offset(law: str, current, axis: int) -> None:
    m, off = leg(law, current)
    assert m["success"], m["failure"]
    tail = off[len(off) // 2 :, axis]
    assert np.max(np.abs(tail)) < 0.05, np.max(np.abs(tail))


def test_paper_point_los_is_swept_off_and_fails() -> None:
    m, _ = leg("los", [0.0, 0.3, 0.0], mode="point")
    assert not m["success"] and m["left_workspace"]


def test_cli_ilos_leg_holds_the_track(tmp_path: Path) -> None:
    toml = (
        "[workspace]\nx = [-10.0, 320.0]\ny = [-40.0, 40.0]\ndepth = [0.0, 30.0]\n"
        "[route]\nwaypoints = [[0,0,10],[300,0,10]]\n"
        '[current]\nvelocity_ned = [0, 0.3, 0]\n[guidance]\nlaw = "ilos"\n'
        "[timing]\ntime_limit = 800.0\n"
    )
    (tmp_path / "leg.toml").write_text(toml)
    out = tmp_path / "run"
    assert main(["run", str(tmp_path / "leg.toml"), "--out", str(out), "--quiet"]) == 0
    rows = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, usecols=(1, 2))
    x, y = rows[:, 0], rows[:, 1]
    assert np.mean(np.abs(y[x > 150.0])) < 0.1
    assert json.loads((out / "metrics.json").read_text())["success"]


def test_the_current_reaches_the_forces_through_the_plugin_state() -> None:
    sc = load_scenario(paths.scenarios_dir() / "paper_mission_current.toml")
    from uuv_mujoco.mission import Flight, plan_route

    flight = Flight(sc, plan_route(sc))
    for _ in range(500):
        flight.step()
    adr = flight.sim.model.plugin_stateadr[0]
    state = flight.sim.data.plugin_state[adr : adr + 3]
    logged = flight.log.data[-1, -3:]  # current_n, current_e, current_d of the last step
    assert np.array_equal(state, logged) and 0.1 < np.linalg.norm(state) < 0.5
    assert len({tuple(r) for r in flight.log.data[:, -3:]}) > 100  # it varies in time


@pytest.mark.parametrize(
    ("table", "needles"),
    [
        ('[current]\nmodel = "field"\nfile = "missing.nc"\n', ("current.file", "missing.nc")),
        (
            '[current]\nmodel = "gauss_markov"\n'
            "speed = { mean = 0.3, sd = 0.05, correlation_time = 0.0 }\n"
            "direction_deg = { mean = 90.0 }\n",
            ("current.speed.correlation_time",),
        ),
        (
            '[current]\nmodel = "gauss_markov"\n'
            "speed = { mean = 0.3, sd = 0.05, correlation_time = -5.0 }\n"
            "direction_deg = { mean = 90.0 }\n",
            ("current.speed.correlation_time",),
        ),
        ('[guidance]\nlaw = "plos"\n', ("guidance.law",)),
        ('[guidance]\nlaw = "ilos"\nmode = "point"\n', ("guidance.mode", "lookahead")),
    ],
)
def test_bad_current_and_guidance_input(tmp_path: Path, capsys, table: str, needles) -> None:
    base = "[workspace]\nx = [0.0, 100.0]\ny = [-20.0, 20.0]\ndepth = [0.0, 20.0]\n"
    base += "[route]\nwaypoints = [[0,0,5],[80,0,5]]\n"
    (tmp_path / "s.toml").write_text(base + table)
    out = tmp_path / "run"
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    assert not out.exists()


def test_netcdf_field_errors_are_one_line(tmp_path: Path, capsys) -> None:
    xr = pytest.importorskip("xarray")
    pytest.importorskip("netCDF4")
    x, y, z = np.linspace(0, 100, 5), np.linspace(-20, 20, 3), np.linspace(0, 20, 3)
    u = np.full((5, 3, 3), 0.2)
    u[2, 1, 1] = np.nan
    xr.Dataset(
        {"u": (("x", "y", "depth"), u), "v": (("x", "y", "depth"), np.zeros_like(u))},
        coords={"x": x, "y": y, "depth": z},
    ).to_netcdf(tmp_path / "nan.nc")
    xr.Dataset(
        {"u": (("x", "y", "depth"), np.zeros((5, 3, 3))), "v": (("x", "y", "depth"),
                                                           np.zeros((5, 3, 3)))},
        coords={"x": x / 2, "y": y, "depth": z},
    ).to_netcdf(tmp_path / "small.nc")  # fmt: skip
    base = "[workspace]\nx = [0.0, 100.0]\ny = [-20.0, 20.0]\ndepth = [0.0, 20.0]\n"
    base += '[route]\nwaypoints = [[0,0,5],[80,0,5]]\n[current]\nmodel = "field"\n'
    for name, extra, word in (
        ("nan.nc", "", "NaN"),
        ("small.nc", "", "cover"),
    ):
        (tmp_path / "s.toml").write_text(base + f'file = "{name}"\n{extra}')
        assert main(["plan", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "current" in err and word in err, err
    (tmp_path / "s.toml").write_text(base + 'file = "small.nc"\nextrapolate = "clamp"\n')
    assert load_scenario(tmp_path / "s.toml").current is not None
