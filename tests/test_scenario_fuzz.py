"""Fuzz the scenario loader: any input gives a Scenario or a one-line ScenarioError."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from uuv_mujoco import paths
from uuv_mujoco.scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict

PAPER = paths.scenarios_dir() / "paper_mission.toml"
BASE = tomllib.loads(PAPER.read_text())
# The mesh obstacle makes every case pay for the mesh load; fuzz the rest of the file.
BASE["obstacles"] = [o for o in BASE["obstacles"] if o["type"] != "mesh"]

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


def _paths(d: object, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _paths(v, (*prefix, i))
    return out


ALL_PATHS = _paths(BASE)


def _check(data: object) -> None:
    try:
        s = scenario_from_dict(data, PAPER.parent, label="fuzz.toml")  # type: ignore[arg-type]
    except ScenarioError as exc:
        msg = str(exc)
        assert msg.startswith("fuzz.toml: ") and "\n" not in msg and len(msg) < 600
    else:
        assert isinstance(s, Scenario)
        assert all(math.isfinite(float(v)) for v in s.current_ned)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    path=st.sampled_from(ALL_PATHS),
    value=values,
    delete=st.booleans(),
)
# Found by this test: a water column thinner than the hull reached the planner unchecked.
@example(path=("workspace", "depth", 1), value=1.0, delete=False)
def test_mutated_scenario(path: tuple, value: object, delete: bool) -> None:
    data = copy.deepcopy(BASE)
    cur = data
    for k in path[:-1]:
        cur = cur[k]
    if delete and isinstance(cur, dict):
        del cur[path[-1]]
    else:
        cur[path[-1]] = value
    _check(data)


@settings(max_examples=100, deadline=None)
@given(data=st.dictionaries(st.text(max_size=10), values, max_size=6))
def test_random_top_level(data: dict) -> None:
    _check(data)


@settings(max_examples=60, deadline=None)
@given(section=st.sampled_from(sorted(k for k, v in BASE.items() if isinstance(v, dict))),
       extra=st.dictionaries(st.text(max_size=6), values, max_size=3))  # fmt: skip
def test_section_with_extra_keys(section: str, extra: dict) -> None:
    data = copy.deepcopy(BASE)
    data[section] = {**data[section], **extra}
    _check(data)


@settings(max_examples=60, deadline=None)
@given(cut=st.integers(min_value=0, max_value=len(PAPER.read_text())), junk=st.text(max_size=5))
def test_mangled_toml_text(tmp_path_factory, cut: int, junk: str) -> None:
    text = PAPER.read_text()
    d: Path = tmp_path_factory.mktemp("fuzz")
    p = d / "fuzz.toml"
    p.write_text(text[:cut] + junk + text[cut + len(junk) :], encoding="utf-8")
    try:
        load_scenario(p)
    except ScenarioError as exc:
        assert "\n" not in str(exc)
