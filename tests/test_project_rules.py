"""Layout rules: who may import what, which `control` is imported, installed data."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _files(pkg: str) -> list[Path]:
    return sorted((ROOT / pkg).rglob("*.py"))


@pytest.mark.parametrize("pkg", ["control", "planning"])
def test_control_and_planning_know_nothing_of_mujoco_or_viser(pkg: str) -> None:
    for f in _files(pkg):
        bad = _imports(f) & {"mujoco", "viser", "matplotlib", "uuv_mujoco"}
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}"
    other = "planning" if pkg == "control" else "control"
    assert all(other not in _imports(f) for f in _files(pkg))


def test_viser_only_in_the_viewer_and_matplotlib_only_in_plots() -> None:
    for f in _files("uuv_mujoco"):
        rel = f.relative_to(ROOT).as_posix()
        if "viser" in _imports(f):
            assert rel.startswith("uuv_mujoco/viewer/"), rel
        if "matplotlib" in _imports(f):
            assert rel == "uuv_mujoco/plots.py", rel


def test_mujoco_only_in_uuv_mujoco() -> None:
    for pkg in ("control", "planning"):
        assert all("mujoco" not in _imports(f) for f in _files(pkg))


def test_the_imported_control_is_ours_not_python_control() -> None:
    import control

    assert Path(control.__file__).resolve().parent == ROOT / "control"
    assert hasattr(control, "FuzzyController") and hasattr(control, "LOSGuidance")


def test_hydrodynamics_has_no_mujoco_import() -> None:
    for name in ("hydrodynamics.py", "forces.py", "reference.py"):
        assert "mujoco" not in _imports(ROOT / "uuv_mujoco" / name), name


@pytest.mark.slow
def test_models_are_found_after_a_non_editable_install(tmp_path: Path) -> None:
    """pip install . (a real wheel build), then load the models from the installed copy."""
    site = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--target",
            str(site),
            str(ROOT),
        ],
        check=True,
        cwd=tmp_path,
    )
    code = (
        "import sys\n"
        f"sys.path = [{str(site)!r}] + [p for p in sys.path if p not in ('', {str(ROOT)!r})]\n"
        "import uuv_mujoco, uuv_mujoco.paths as p, mujoco\n"
        f"assert uuv_mujoco.__file__.startswith({str(site)!r}), uuv_mujoco.__file__\n"
        "assert p.models_dir().is_relative_to(p._PACKAGE), p.models_dir()\n"
        "mujoco.MjModel.from_xml_path(str(p.scene_xml()))\n"
        "from uuv_mujoco import load_scenario\n"
        "load_scenario(p.scenarios_dir() / 'paper_mission.toml')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)
