"""Current models: constant (and the legacy table), Gauss-Markov statistics, depth profiles."""

from __future__ import annotations

import ast
import math
import subprocess
import sys
import timeit
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field
from scipy.signal import lfilter

from uuv_mujoco.currents import (
    ConstantCurrent,
    CurrentError,
    CurrentFile,
    GaussMarkovCurrent,
    GaussMarkovParams,
    GriddedCurrent,
    ProfileCurrent,
    build_current,
)
from uuv_mujoco.currents.config import ConstantCurrentFile
from uuv_mujoco.currents.gauss_markov import ou_step

ROOT = Path(__file__).resolve().parents[1]
WS_MIN, WS_MAX = np.array([0.0, -20.0, 0.0]), np.array([100.0, 20.0, 40.0])
P = np.array([10.0, 2.0, 5.0])
GM = {
    "model": "gauss_markov",
    "speed": {"mean": 0.3, "sd": 0.05, "correlation_time": 20.0, "max": 0.5},
    "direction_deg": {"mean": 90.0, "sd": 10.0, "correlation_time": 60.0},
}


def _build(table: dict, seed: int = 0):
    return build_current(table, Path("."), WS_MIN, WS_MAX, seed)


def _error(table: dict) -> CurrentError:
    with pytest.raises(CurrentError) as info:
        _build(table)
    assert "\n" not in str(info.value)
    assert str(info.value) == f"{info.value.loc}: {info.value.message}"
    return info.value


# ---- constant ------------------------------------------------------------------------------
def test_a_table_with_only_velocity_ned_is_the_constant_current() -> None:
    m = _build({"velocity_ned": [0, 0.3, 0]})
    assert isinstance(m, ConstantCurrent)
    np.testing.assert_array_equal(m.velocity(5.0, P), [0.0, 0.3, 0.0])
    assert m.max_speed_bound() == pytest.approx(0.3)
    assert isinstance(_build({"model": "constant", "velocity_ned": [1, 0, 0]}), ConstantCurrent)
    np.testing.assert_array_equal(_build({}).velocity(0.0, P), [0.0, 0.0, 0.0])
    assert not m.velocity(0.0, P).flags.writeable  # shared, so read-only


def test_current_file_plugs_into_a_strict_parent_model() -> None:
    class Scenario(BaseModel):
        model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
        current: CurrentFile = Field(default_factory=ConstantCurrentFile)

    assert Scenario.model_validate({}).current.velocity_ned == [0.0, 0.0, 0.0]
    assert Scenario.model_validate({"current": GM}).current.speed.max == 0.5
    legacy = Scenario.model_validate({"current": {"velocity_ned": [0, 0.3, 0]}}).current
    assert isinstance(legacy, ConstantCurrentFile)


@pytest.mark.parametrize(
    ("table", "loc", "message"),
    [
        ({"speed": {"mean": 1.0}}, "current.model", "missing (without it [current] is constant"),
        ({"model": "gauss_marcov"}, "current.model", "must be one of ('constant', 'gauss_"),
        ({"velocity_ned": [0, "a", 0]}, "current.velocity_ned[1]", "a valid number, got 'a'"),
        ({"velocity_ned": [0, math.nan, 0]}, "current.velocity_ned[1]", "finite number"),
        ({**GM, "speed": {"mean": 0.3, "sd": 0.1, "correlation_time": 0.0}},
         "current.speed.correlation_time", "greater than 0, got 0.0"),
        ({**GM, "speed": {"mean": 0.3, "sd": 0.1, "correlation_time": -5.0}},
         "current.speed.correlation_time", "greater than 0, got -5.0"),
        ({**GM, "speed": {"mean": 0.3, "sd": 0.1}}, "current.speed.correlation_time",
         "needed when sd > 0"),
        ({**GM, "speed": {"mean": 0.3, "min": 0.5, "max": 0.4}}, "current.speed.max",
         "must be > min = 0.5"),
        ({**GM, "vertical_deg": {"mean": 0.0, "max": 120.0}}, "current.vertical_deg.max",
         "must be in [-90, 90]"),
        ({**GM, "speed": {"mean": -0.1}}, "current.speed.mean", "must be >= 0"),
        ({**GM, "seed": -1}, "current.seed", "greater than or equal to 0"),
        ({**GM, "spead": {}}, "current.spead", "Extra inputs are not permitted"),
        ({"model": "profile", "surface_speed": 0.5, "direction_deg": 0, "shape": "linear",
          "exponent": 0.2}, "current.exponent", 'only for shape = "power"'),
        ({"model": "profile", "direction_deg": 0}, "current.surface_speed", "Field required"),
        # Finite but beyond any ocean: 10 m/s bounds every speed.
        ({"velocity_ned": [0, 1e300, 0]}, "current.velocity_ned[1]", "10"),
        ({**GM, "speed": {"mean": 30.0}}, "current.speed.mean", "within +-10 m/s"),
        ({"model": "profile", "surface_speed": 11.0, "direction_deg": 0},
         "current.surface_speed", "10"),
    ],
)  # fmt: skip
def test_bad_tables_give_a_one_line_error_with_the_field_path(
    table: dict, loc: str, message: str
) -> None:
    err = _error(table)
    assert err.loc == loc, err
    assert message in err.message, err


# ---- Gauss-Markov --------------------------------------------------------------------------
TAU = 0.25
PARAMS = (
    GaussMarkovParams(mean=0.5, sd=0.1, correlation_time=TAU),  # speed, m/s
    GaussMarkovParams(mean=1.0, sd=0.3, correlation_time=TAU),  # beta_c, rad
    GaussMarkovParams(mean=0.1, sd=0.05, correlation_time=TAU),  # alpha_c, rad
)


def _series(dt: float, n: int, seed: int = 11, params=PARAMS) -> np.ndarray:
    gm = GaussMarkovCurrent(*params, seed=seed, start="stationary")
    out = np.empty((n, 3))
    for k in range(n):
        v = gm.velocity((k + 1) * dt, P)
        out[k] = gm.state
        assert math.isclose(math.hypot(*v), out[k, 0], rel_tol=1e-12)  # |v_c| = V_c
    return out


def _ar1_misfits(s: np.ndarray, p: GaussMarkovParams, dt: float) -> tuple[str, list[str]]:
    """(summary, the statistics further than 4 exact standard errors from the parameters).

    Large-N results (Bartlett) for an AR(1) sample with phi = exp(-dt/T) and N samples:
    SE(mean) = sd sqrt((1+phi) / ((1-phi) N)), SE(var) = sd^2 sqrt(2 (1+phi^2) / ((1-phi^2) N)),
    SE(r1) = sqrt((1-phi^2) / N), and tau = -dt / ln(r1) by the delta method.
    """
    n, phi = s.size, math.exp(-dt / p.correlation_time)
    d = s - s.mean()
    tau = -dt / math.log(float(np.dot(d[:-1], d[1:]) / np.dot(d, d)))
    stats = (
        ("mean", s.mean(), p.mean, p.sd * math.sqrt((1 + phi) / ((1 - phi) * n))),
        ("var", s.var(), p.sd**2, p.sd**2 * math.sqrt(2 * (1 + phi**2) / ((1 - phi**2) * n))),
        ("tau", tau, p.correlation_time,
         dt / (phi * math.log(phi) ** 2) * math.sqrt((1 - phi**2) / n)),
    )  # fmt: skip
    summary = ", ".join(
        f"{k} {got:.4g} (want {want:.4g}, SE {se:.1e})" for k, got, want, se in stats
    )
    return summary, [k for k, got, want, se in stats if abs(got - want) >= 4 * se]


@pytest.mark.parametrize("dt", [0.01, 0.1])
def test_gauss_markov_mean_variance_and_correlation_time_match_at_any_step(dt: float) -> None:
    """2000 s (8000 correlation times) of each process: all within 4 standard errors (~6.5 %)."""
    n = round(2000.0 / dt)
    x = _series(dt, n)
    for k, p in enumerate(PARAMS):
        summary, misfits = _ar1_misfits(x[:, k], p, dt)
        print(f"dt={dt} process {k}: {summary}")
        assert not misfits, summary


@pytest.mark.parametrize(
    ("dt", "phi", "q", "misfit"),
    [
        # Euler-Maruyama: x += -(x-m) dt/T + sd sqrt(2 dt/T) xi. Variance sd^2/(1 - dt/(2T)):
        # +25 % at dt = 0.1; tau -22 %.
        (0.1, 1 - 0.1 / TAU, math.sqrt(2 * 0.1 / TAU), {"var", "tau"}),
        # Noise not scaled by sqrt(dt): x += -(x-m) dt/T + sd xi. Variance 12.8 sd^2 at 0.01.
        (0.01, 1 - 0.01 / TAU, 1.0, {"var"}),
    ],
)
def test_the_statistics_check_fails_wrong_discretisations(
    dt: float, phi: float, q: float, misfit: set[str]
) -> None:
    p = PARAMS[0]
    xi = np.random.default_rng(1).standard_normal(round(2000.0 / dt))
    s = p.mean + lfilter([p.sd * q], [1.0, -phi], xi)  # x_k = phi x_{k-1} + sd q xi_k
    summary, misfits = _ar1_misfits(s, p, dt)
    assert misfit <= set(misfits), summary


def test_gauss_markov_is_clamped_to_its_bounds() -> None:
    tight = (
        GaussMarkovParams(0.3, 0.2, 1.0, min=0.2, max=0.35),
        GaussMarkovParams(0.0, 1.0, 1.0, min=-0.1, max=0.1),
        GaussMarkovParams(0.0, 1.0, 1.0, min=-0.05, max=0.05),
    )
    x = _series(0.1, 3000, params=tight)
    for k, p in enumerate(tight):
        assert x[:, k].min() == p.min and x[:, k].max() == p.max  # reached, never passed


def test_gauss_markov_is_deterministic_per_seed_and_query_times() -> None:
    a, b, c = (_series(0.1, 200, seed=s) for s in (3, 3, 4))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    gm = GaussMarkovCurrent(*PARAMS, seed=3, start="stationary")
    first = [gm.velocity(t, P).copy() for t in (0.1, 0.2, 0.2, 0.5)]
    np.testing.assert_array_equal(first[1], first[2])  # same time: same value, no step
    gm.reset()
    again = [gm.velocity(t, P).copy() for t in (0.1, 0.2, 0.5)]
    np.testing.assert_array_equal(np.delete(first, 2, axis=0), again)
    with pytest.raises(ValueError, match="must not go backwards"):
        gm.velocity(0.4, P)


def test_gauss_markov_starts_at_the_mean_and_matches_the_reference_step() -> None:
    gm = GaussMarkovCurrent(*PARAMS, seed=5)
    assert gm.state == (0.5, 1.0, 0.1) and gm.time == 0.0
    x0, dt = gm.state, 0.37
    gm.velocity(dt, P)
    ref = GaussMarkovCurrent(*PARAMS, seed=5)
    xi = ref._draw3()  # the same stream: the inlined step is ou_step
    want = [ou_step(x, p, dt, e) for x, p, e in zip(x0, PARAMS, xi, strict=True)]
    np.testing.assert_allclose(gm.state, want, rtol=1e-14)


def test_gauss_markov_composition_is_fossens_ned() -> None:
    def fixed(speed: float, beta_deg: float, alpha_deg: float) -> np.ndarray:
        ps = [GaussMarkovParams(v, 0.0, 1.0) for v in (speed, *np.radians([beta_deg, alpha_deg]))]
        return GaussMarkovCurrent(*ps, seed=0).velocity(1.0, P)

    np.testing.assert_allclose(fixed(0.5, 0, 0), [0.5, 0, 0], atol=1e-15)  # toward north
    np.testing.assert_allclose(fixed(0.5, 90, 0), [0, 0.5, 0], atol=1e-15)  # toward east
    # alpha > 0 turns a northward current down (+z), a southward one up; |v| = V_c.
    np.testing.assert_allclose(fixed(1, 0, 30), [math.sqrt(3) / 2, 0, 0.5], atol=1e-15)
    np.testing.assert_allclose(fixed(1, 180, 30), [-math.sqrt(3) / 2, 0, -0.5], atol=1e-15)
    np.testing.assert_allclose(fixed(1, 90, 30), [0, 1, 0], atol=1e-15)
    b, a = math.radians(40), math.radians(-20)
    want = [math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b)]
    np.testing.assert_allclose(fixed(1, 40, -20), want, atol=1e-15)


def test_gauss_markov_from_the_table_uses_its_seed_or_the_scenario_seed() -> None:
    m = _build(GM, seed=9)
    assert isinstance(m, GaussMarkovCurrent) and m.seed == 9
    assert _build({**GM, "seed": 2}, seed=9).seed == 2
    assert m.max_speed_bound() == 0.5
    assert m.params[1].mean == pytest.approx(math.pi / 2)
    assert m.params[2].sd == 0 and m.params[0].min == 0.0  # level; speed >= 0 by default
    assert "Gauss-Markov" in m.describe() and "\n" not in m.describe()


# ---- profile -------------------------------------------------------------------------------
def test_power_profile_at_surface_mid_depth_and_seabed() -> None:
    m = _build({"model": "profile", "surface_speed": 0.6, "direction_deg": 90.0})
    assert isinstance(m, ProfileCurrent) and m.seabed_depth == 40.0  # the workspace's
    np.testing.assert_allclose(m.velocity(0, [0, 0, 0.0]), [0, 0.6, 0], atol=1e-15)
    np.testing.assert_allclose(m.velocity(0, [0, 0, 20.0])[1], 0.6 * 0.5 ** (1 / 7))
    np.testing.assert_allclose(m.velocity(0, [0, 0, 40.0]), [0, 0, 0], atol=1e-15)
    assert m.speed(-3.0) == m.speed(0.0) and m.speed(55.0) == 0.0  # clamped to [0, seabed]
    assert m.max_speed_bound() == 0.6


def test_linear_profile_at_surface_mid_depth_and_seabed() -> None:
    m = _build(
        {"model": "profile", "shape": "linear", "surface_speed": 0.8, "bottom_speed": 0.2,
         "direction_deg": 30.0, "seabed_depth": 60.0}
    )  # fmt: skip
    d = np.array([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0])
    for z, speed in ((0.0, 0.8), (30.0, 0.5), (60.0, 0.2), (75.0, 0.2)):
        np.testing.assert_allclose(m.velocity(1.0, [5, 5, z]), speed * d, atol=1e-15)
    p = ProfileCurrent("power", 1.0, 0.0, 10.0, exponent=0.5)
    assert p.speed(7.5) == pytest.approx(0.5)  # ((10 - 7.5) / 10) ** 0.5


# ---- layout and cost -----------------------------------------------------------------------
def test_the_package_imports_nothing_else_of_uuv_mujoco_and_no_mujoco() -> None:
    for f in sorted((ROOT / "uuv_mujoco" / "currents").glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > 1:
                pytest.fail(f"{f.name} imports from outside the package")
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            bad = [n for n in names if n.split(".")[0] in ("uuv_mujoco", "mujoco")]
            assert not bad, f"{f.name} imports {bad}"
    code = (  # what importing the subpackage adds beyond its parent package
        "import sys, uuv_mujoco\n"
        "before = set(sys.modules)\n"
        "import uuv_mujoco.currents\n"
        "new = {m.split('.')[0] for m in set(sys.modules) - before}\n"
        "assert not {'mujoco', 'xarray', 'netCDF4', 'pandas'} & new, new\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_per_call_cost_is_printed() -> None:
    x = np.linspace(0.0, 100.0, 21)
    z = np.array([0.0, 2, 5, 10, 20, 30, 50])
    data = np.random.default_rng(0).normal(size=(6, 21, 21, 7, 3))
    models = {
        "constant": _build({"velocity_ned": [0, 0.3, 0]}),
        "gauss_markov": _build(GM),
        "profile": _build({"model": "profile", "surface_speed": 0.6, "direction_deg": 9.0}),
        "field (steady)": GriddedCurrent(x, x, z, data[0]),
        "field (time)": GriddedCurrent(x, x, z, data, times=np.arange(6) * 3600.0),
    }
    n = 2000
    for name, m in models.items():
        clock = iter(np.arange(1, 10 * n) * 0.01)  # increasing times, as a mission loop
        call = lambda m=m, clock=clock: m.velocity(next(clock), P)  # noqa: E731
        per_call = min(timeit.repeat(call, number=n, repeat=3))
        print(f"{name}: {per_call / n * 1e6:.2f} us per call")
