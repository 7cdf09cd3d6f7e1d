"""FLC: simpful oracle, shape, Table 1, parameters, speed."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from control import FuzzyController, wrap_angle
from control.fuzzy import (
    CALIBRATED_PITCH_SCALING,
    CALIBRATED_YAW_SCALING,
    PITCH_SINGLETONS,
    RULE_TABLE,
    YAW_SINGLETONS,
    benchmark_eval_us,
)

LABELS = ("NB", "NS", "Z", "PS", "PB")
OUT = ("NVB", "NB", "NS", "Z", "PS", "PB", "PVB")

# Table 1 of the paper typed again, independently (row = e, column = de/dt), as
# "e_label de_label -> out" lines.
TABLE1_TEXT = """
NB NB NVB | NB NS NVB | NB Z NB | NB PS NS | NB PB PS
NS NB NVB | NS NS NB  | NS Z NS | NS PS PS | NS PB PS
Z  NB NB  | Z  NS NS  | Z  Z Z  | Z  PS PS | Z  PB PB
PS NB NS  | PS NS NS  | PS Z PS | PS PS PB | PS PB PVB
PB NB NS  | PB NS PS  | PB Z PB | PB PS PVB | PB PB PVB
"""


def _table1() -> dict[tuple[str, str], str]:
    rules = {}
    for cell in TABLE1_TEXT.replace("\n", "|").split("|"):
        parts = cell.split()
        if parts:
            rules[(parts[0], parts[1])] = parts[2]
    return rules


def test_rule_table_is_table1() -> None:
    t1 = _table1()
    assert len(t1) == 25
    for i, e in enumerate(LABELS):
        for j, de in enumerate(LABELS):
            assert RULE_TABLE[i][j] == t1[(e, de)], (e, de)


def test_singletons() -> None:
    assert PITCH_SINGLETONS == (-200, -175, -100, 0, 100, 175, 200)
    assert YAW_SINGLETONS == (-200, -100, -50, 0, 50, 100, 200)


def _simpful_oracle(ctrl: FuzzyController):
    """simpful Sugeno system with the same triangles (in raw input units) and t-norm."""
    simpful = pytest.importorskip("simpful")
    p = ctrl.params
    ops = ["AND_PRODUCT"] if p.tnorm == "product" else None
    fs = simpful.FuzzySystem(operators=ops, show_banner=False, verbose=False)

    def lv(centers, gain):
        c = [v / gain for v in centers]  # set centres expressed in raw units
        sets = [simpful.FuzzySet(points=[[c[0], 1.0], [c[1], 0.0]], term="NB")]
        for k in range(1, 4):
            pts = [[c[k - 1], 0.0], [c[k], 1.0], [c[k + 1], 0.0]]
            sets.append(simpful.FuzzySet(points=pts, term=LABELS[k]))
        sets.append(simpful.FuzzySet(points=[[c[3], 0.0], [c[4], 1.0]], term="PB"))
        return simpful.LinguisticVariable(sets, universe_of_discourse=[c[0], c[4]])

    fs.add_linguistic_variable("e", lv(p.e_centers, p.gain_e))
    fs.add_linguistic_variable("de", lv(p.de_centers, p.gain_de))
    for label, value in zip(OUT, p.singletons, strict=True):
        fs.set_crisp_output_value(label, value)
    fs.add_rules(
        [
            f"IF (e IS {e}) AND (de IS {de}) THEN (tau IS {out})"
            for (e, de), out in _table1().items()
        ]
    )

    def infer(e: float, de: float) -> float:
        fs.set_variable("e", e)
        fs.set_variable("de", de)
        return max(-200.0, min(200.0, fs.Sugeno_inference(["tau"])["tau"]))

    return infer


CASES = {
    "paper_pitch": FuzzyController.paper_pitch,
    "paper_yaw": FuzzyController.paper_yaw,
    "calibrated_pitch": FuzzyController.calibrated_pitch,
    "calibrated_yaw": FuzzyController.calibrated_yaw,
    "paper_yaw_min": lambda: FuzzyController.paper_yaw(tnorm="min"),
    "calibrated_pitch_min": lambda: FuzzyController.calibrated_pitch(tnorm="min"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_matches_simpful_on_41x41_grid(case: str, capsys: pytest.CaptureFixture) -> None:
    ctrl = CASES[case]()
    oracle = _simpful_oracle(ctrl)
    p = ctrl.params
    # Cover the scaled universes plus 20 % beyond (the shoulders).
    e_grid = np.linspace(-1.2 * math.pi, 1.2 * math.pi, 41) / p.gain_e
    de_grid = np.linspace(-3.6, 3.6, 41) / p.gain_de
    worst = 0.0
    for e in e_grid:
        for de in de_grid:
            e_in = wrap_angle(float(e)) if p.wrap_error else float(e)
            ours = ctrl(float(e), float(de))
            ref = oracle(e_in, float(de))
            worst = max(worst, abs(ours - ref))
    capsys.readouterr()
    assert worst <= 1e-9, worst


@pytest.mark.parametrize("case", sorted(CASES))
def test_antisymmetric_and_bounded(case: str) -> None:
    ctrl = CASES[case]()
    rng = np.random.default_rng(3)
    for e, de in rng.uniform(-5.0, 5.0, size=(2000, 2)):
        a = ctrl(float(e), float(de))
        b = ctrl(float(-e), float(-de))
        assert abs(a + b) <= 1e-9
        assert -200.0 <= a <= 200.0


def test_gaussian_shape_antisymmetric_and_bounded() -> None:
    ctrl = FuzzyController.calibrated_yaw(shape="gaussian")
    for e in np.linspace(-0.5, 0.5, 21):
        for de in np.linspace(-1.0, 1.0, 21):
            a = ctrl(float(e), float(de))
            assert abs(a + ctrl(float(-e), float(-de))) <= 1e-9
            assert abs(a) <= 200.0
    assert abs(ctrl(0.0, 0.0)) <= 1e-12


def test_literal_reading_values() -> None:
    """Hand-computed points of the literal reading (unit scaling)."""
    pitch = FuzzyController.paper_pitch()
    yaw = FuzzyController.paper_yaw()
    assert pitch(0.0, 0.0) == 0.0
    # e at the PS centre, de at Z: rule PS/Z -> PS.
    assert pitch(math.pi / 2, 0.0) == pytest.approx(100.0)
    assert yaw(math.pi / 2, 0.0) == pytest.approx(50.0)
    # Saturating shoulders: beyond the universe is the outer set.
    assert pitch(10.0, 10.0) == pytest.approx(200.0)
    assert pitch(10.0, -10.0) == pytest.approx(-100.0)  # PB/NB -> NS
    # Product t-norm with triangles is bilinear: halfway between Z/Z (0) and PS/Z (100).
    assert pitch(math.pi / 4, 0.0) == pytest.approx(50.0)


def test_memberships_partition_of_unity() -> None:
    ctrl = FuzzyController.paper_pitch()
    for x in np.linspace(-4, 4, 33):
        mu = ctrl.memberships(float(x), "e")
        assert sum(mu) == pytest.approx(1.0)
        assert sum(m > 0 for m in mu) <= 2


def test_yaw_error_is_wrapped() -> None:
    yaw = FuzzyController.calibrated_yaw()
    assert yaw(2 * math.pi - 0.01, 0.0) == pytest.approx(yaw(-0.01, 0.0))
    pitch = FuzzyController.calibrated_pitch()
    assert not pitch.params.wrap_error


def test_calibrated_constants_used() -> None:
    p = FuzzyController.calibrated_pitch().params
    assert (p.gain_e, p.gain_de) == CALIBRATED_PITCH_SCALING
    y = FuzzyController.calibrated_yaw().params
    assert (y.gain_e, y.gain_de) == CALIBRATED_YAW_SCALING
    assert FuzzyController.paper_pitch().params.gain_e == 1.0


@pytest.mark.parametrize("case", sorted(CASES))
def test_params_round_trip_through_json(case: str, tmp_path) -> None:
    ctrl = CASES[case]()
    text = json.dumps(ctrl.to_params())
    again = FuzzyController.from_params(json.loads(text))
    assert again.params == ctrl.params
    path = tmp_path / "flc.json"
    path.write_text(text)
    assert FuzzyController.from_file(path).params == ctrl.params
    for e, de in [(0.1, -0.2), (-0.03, 0.4), (2.0, 1.0)]:
        assert again(e, de) == ctrl(e, de)


def test_params_from_toml_file(tmp_path) -> None:
    path = tmp_path / "flc.toml"
    path.write_text('[flc]\naxis = "yaw"\ngain_e = 9.0\ngain_de = 2.5\n')
    ctrl = FuzzyController.from_file(path)
    assert ctrl.params.singletons == YAW_SINGLETONS
    assert ctrl.params.wrap_error
    assert ctrl.params.gain_e == 9.0


def test_bad_params_raise() -> None:
    with pytest.raises(ValueError, match="unknown"):
        FuzzyController.from_params({"axis": "yaw", "gain": 2.0})
    with pytest.raises(ValueError):
        FuzzyController.paper_pitch(tnorm="max")
    with pytest.raises(ValueError):
        FuzzyController.paper_pitch(e_centers=(0, 1, 1, 2, 3))
    with pytest.raises(ValueError):
        FuzzyController.paper_pitch(gain_e=0.0)


def test_the_eval_benchmark_reports_a_cost() -> None:
    # Speed is measured by `uuv-sim bench` (flc_eval_us), not asserted by a timed test.
    us = benchmark_eval_us(n=2_000)
    assert math.isfinite(us) and us > 0
