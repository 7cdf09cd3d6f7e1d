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


def test_navigation_is_numpy_only() -> None:
    # The filter works on plain arrays: numpy (scipy lazily, for chi-square quantiles) only.
    for f in _files("navigation"):
        bad = _imports(f) - {"numpy", "scipy", "math", "functools", "dataclasses", "typing",
                             "__future__", "collections", "navigation"}  # fmt: skip
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}"


@pytest.mark.parametrize("pkg", ["control", "planning"])
def test_control_and_planning_know_nothing_of_mujoco_or_viser(pkg: str) -> None:
    for f in _files(pkg):
        bad = _imports(f) & {"mujoco", "viser", "matplotlib", "uuv_mujoco"}
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}"
    other = "planning" if pkg == "control" else "control"
    assert all(other not in _imports(f) for f in _files(pkg))


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _internal_imports(path: Path) -> set[str]:
    """Absolute names of the uuv_mujoco modules that ``path`` imports (relative or absolute)."""
    tree = ast.parse(path.read_text())
    mod = _module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("uuv_mujoco")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("uuv_mujoco"):
                continue
            out.add(target)
            # `from . import frames` names a module, not an attribute.
            for a in node.names:
                if (ROOT / Path(*target.split("."), a.name)).with_suffix(".py").is_file() or (
                    ROOT / Path(*target.split("."), a.name, "__init__.py")
                ).is_file():
                    out.add(f"{target}.{a.name}")
    return out


def _area(module: str) -> str:
    """The subpackage of uuv_mujoco a module belongs to ("" for the top-level modules)."""
    parts = module.split(".")
    return (
        parts[1] if len(parts) > 2 or (len(parts) == 2 and (ROOT / Path(*parts)).is_dir()) else ""
    )


# area -> areas it must not import (the dependency rule; see docs/design.md).
FORBIDDEN = {
    "vehicle": {
        "scenario",
        "mission",
        "studies",
        "campaigns",
        "envs",
        "viewer",
        "currents",
        "sensors",
    },
    "currents": {"vehicle", "scenario", "mission", "studies", "campaigns", "envs", "viewer"},
    "scenario": {"mission", "studies", "campaigns", "envs", "viewer"},
    "mission": {"studies", "campaigns", "envs", "viewer"},
    "studies": {"viewer"},
    # Campaigns run missions (and the step response, for tuning); nothing below them runs one.
    "campaigns": {"envs", "viewer"},
    "envs": {"studies", "campaigns", "viewer"},
    # The sensors sample a simulator's truth; they know no scenario file and no mission.
    "sensors": {"scenario", "mission", "studies", "campaigns", "envs", "viewer", "currents"},
    # Perception senses and replans for the flight; the flight (mission) calls it, not back.
    "perception": {"mission", "studies", "campaigns", "envs", "viewer", "currents", "export"},
}
# The exporters (run.mcap, bags, the live Foxglove server) read finished runs and a live
# runner's snapshots: nothing that flies or shows a mission imports them (the CLI, the bench do).
for _name in ("vehicle", "currents", "scenario", "mission", "sensors", "campaigns", "envs"):
    FORBIDDEN[_name] = FORBIDDEN[_name] | {"export"}
FORBIDDEN["viewer"] = {"export"}


def test_each_subpackage_keeps_its_dependency_rule() -> None:
    bad = []
    for f in _files("uuv_mujoco"):
        area = _area(_module_name(f))
        for target in _internal_imports(f):
            other = _area(target)
            if other in FORBIDDEN.get(area, set()):
                bad.append(f"{f.relative_to(ROOT)} ({area}) imports {target} ({other})")
    assert not bad, "\n".join(bad)


def test_export_imports_no_study_and_the_viewer_only_in_its_cli() -> None:
    bad = []
    for f in _files("uuv_mujoco/export"):
        # `view --foxglove` wires the viewer's runner to the live server in export/cli.py.
        allowed = {"viewer"} if f.name == "cli.py" else set()
        for target in _internal_imports(f):
            if _area(target) in {"studies", "campaigns", "envs", "viewer"} - allowed:
                bad.append(f"{f.relative_to(ROOT)} imports {target}")
    assert not bad, "\n".join(bad)
    # The export extra's packages are imported nowhere else, so the core runs without them.
    for f in _files("uuv_mujoco"):
        if _imports(f) & {"foxglove", "mcap", "rosbags"}:
            assert f.relative_to(ROOT).as_posix().startswith("uuv_mujoco/export/"), f


# The shared top-level modules every area may use; they import no area themselves.
SHARED_MODULES = ("frames", "errors", "paths", "outputs")


def test_the_shared_top_level_modules_import_no_area() -> None:
    bad = []
    for name in SHARED_MODULES:
        f = ROOT / "uuv_mujoco" / f"{name}.py"
        assert f.is_file(), f
        bad += [f"{name}.py imports {t}" for t in _internal_imports(f) if _area(t)]
    assert not bad, "\n".join(bad)


def test_the_rule_walker_sees_relative_imports() -> None:
    # A check that cannot fail is no check: the walker must resolve these three forms.
    sim = ROOT / "uuv_mujoco" / "vehicle" / "simulator.py"
    found = _internal_imports(sim)
    assert {"uuv_mujoco.frames", "uuv_mujoco.vehicle.backends", "uuv_mujoco.vehicle.model"} <= found
    assert _area("uuv_mujoco.vehicle.model") == "vehicle" and _area("uuv_mujoco.frames") == ""


def _find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle in the import graph, or None. Lazy and TYPE_CHECKING imports count too."""
    seen: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        seen[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            # A module importing its own package's __init__ is how re-exports work, not a cycle.
            if n.startswith(m + "."):
                continue
            if seen.get(m) == 1:
                return [*stack[stack.index(m) :], m]
            if m not in seen and (found := visit(m)) is not None:
                return found
        stack.pop()
        seen[n] = 2
        return None

    for n in sorted(graph):
        if n not in seen and (found := visit(n)) is not None:
            return found
    return None


def test_no_import_cycles_between_modules() -> None:
    modules = {_module_name(f) for f in _files("uuv_mujoco")}
    graph = {
        _module_name(f): {t for t in _internal_imports(f) if t in modules}
        for f in _files("uuv_mujoco")
    }
    cycle = _find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])
    # The detector finds the kind of cycle this layout removed (bench <-> cli).
    assert _find_cycle({"a.bench": {"a.cli"}, "a.cli": {"a.bench"}}) == [
        "a.bench",
        "a.cli",
        "a.bench",
    ]
    assert _find_cycle({"a.x.m": {"a.x"}, "a.x": {"a.x.m"}}) is None


def test_viser_only_in_the_viewer_and_matplotlib_only_in_plot_modules() -> None:
    for f in _files("uuv_mujoco"):
        rel = f.relative_to(ROOT).as_posix()
        if "viser" in _imports(f):
            assert rel.startswith("uuv_mujoco/viewer/"), rel
        if "matplotlib" in _imports(f):
            assert f.name in ("plots.py",) or f.name.endswith("_plots.py"), rel
        if "ray" in _imports(f):
            assert rel.startswith("uuv_mujoco/campaigns/"), rel


def test_warp_only_in_the_warp_modules() -> None:
    # The gpu extra is optional: warp and mujoco_warp stay in vehicle/warp_*.py, whose entry
    # points turn a missing extra into a one-line error.
    allowed = {"uuv_mujoco/vehicle/warp_hydrodynamics.py", "uuv_mujoco/vehicle/warp_batch.py"}
    for pkg in ("uuv_mujoco", "control", "planning", "navigation"):
        for f in _files(pkg):
            if _imports(f) & {"warp", "mujoco_warp"}:
                assert f.relative_to(ROOT).as_posix() in allowed, f.relative_to(ROOT)
    assert all({"warp", "mujoco_warp"} & _imports(ROOT / rel) for rel in allowed)


def test_modules_stay_small() -> None:
    for pkg in ("uuv_mujoco", "control", "planning", "navigation"):
        for f in _files(pkg):
            n = len(f.read_text().splitlines())
            assert n <= 450, f"{f.relative_to(ROOT)} has {n} lines"


def test_mujoco_only_in_uuv_mujoco() -> None:
    for pkg in ("control", "planning"):
        assert all("mujoco" not in _imports(f) for f in _files(pkg))


def test_the_imported_control_is_ours_not_python_control() -> None:
    import control

    assert Path(control.__file__).resolve().parent == ROOT / "control"
    assert hasattr(control, "FuzzyController") and hasattr(control, "LOSGuidance")


def test_hydrodynamics_has_no_mujoco_import() -> None:
    for name in ("hydrodynamics.py", "kernels.py", "reference.py"):
        assert "mujoco" not in _imports(ROOT / "uuv_mujoco" / "vehicle" / name), name


def test_the_public_api_is_importable_from_the_top() -> None:
    from uuv_mujoco import Simulator, VehicleConfig, load_scenario, run_mission

    assert callable(load_scenario) and callable(run_mission)
    assert Simulator.__module__ == "uuv_mujoco.vehicle.simulator"
    assert VehicleConfig.__module__ == "uuv_mujoco.vehicle.model"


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
        "from navigation import ins_mechanisation as n\n"
        "from uuv_mujoco.sensors import imu_increment as i\n"
        "assert n.KERNEL == i.KERNEL == 'c', (n.KERNEL, i.KERNEL)\n"
        "assert n.predict.__module__ == 'navigation._ins', n.predict.__module__\n"
        "from uuv_mujoco.mission import imu_step as m\n"
        "assert m.KERNEL == 'c', m.KERNEL\n"
        "from uuv_mujoco.vehicle import Simulator\n"
        "from uuv_mujoco.vehicle.batch import BatchSimulator\n"
        "b = BatchSimulator([Simulator(), Simulator()], nthread=2)\n"
        "b.step([[10.0, 0.0, 0.0]] * 2)\n"
        "assert b.states()[0, 0] > 0.0\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)
    # A plain install adds no start-up hook: no .pth file, no top-level module of ours.
    assert sorted(p.name for p in site.glob("*.pth")) == []
    top = {
        p.name for p in site.iterdir() if not p.name.endswith((".dist-info", "__pycache__", "bin"))
    }
    assert top == {"uuv_mujoco", "planning", "control", "navigation"}, top
