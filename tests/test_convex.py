"""Convex decomposition for MuJoCo's collisions: progress lines, cache keys, the part cap,
coverage (underfill), determinism, the refinement safety net, open-mesh slabs, shipped parts.

Real coacd runs only on a 28-triangle U-shaped prism (about a second each); slow
decompositions are faked. Speed itself is benchmarked outside the tests."""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from uuv_mujoco import paths
from uuv_mujoco.scenario import convex, load_scenario

# A U seen from above (3 x 3 m, a 1 m wide notch 2 m deep), 1 m tall: concave, closed.
U_OUTLINE = np.array([(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)], float)
U_TRIANGLES = np.array([(0, 1, 4), (0, 4, 5), (1, 2, 3), (1, 3, 4), (0, 5, 6), (0, 6, 7)])
UNDERFILL_BOUND = 0.005  # fraction of the mesh volume outside every part


def u_prism() -> trimesh.Trimesh:
    return trimesh.creation.extrude_triangulation(U_OUTLINE, U_TRIANGLES, height=1.0)


def inside_u(P: np.ndarray) -> np.ndarray:
    x, y, z = P.T
    in_box = (x >= 0) & (x <= 3) & (y >= 0) & (y <= 3) & (z >= 0) & (z <= 1)
    return in_box & ~((x > 1) & (x < 2) & (y > 1))


def in_any_part(parts: list[convex.Part], P: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    out = np.zeros(len(P), bool)
    for v, _ in parts:
        eq = ConvexHull(v).equations
        out |= np.all(P @ eq[:, :3].T + eq[:, 3] <= tol, axis=1)
    return out


@pytest.fixture(autouse=True)
def _own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.setenv("UUV_MUJOCO_CACHE", str(tmp_path / "cache"))
    previous = convex.set_progress(convex._stderr_line)
    yield
    convex.set_progress(previous)


@pytest.fixture(scope="module")
def u_parts() -> list[convex.Part]:
    m = u_prism()
    return convex.decompose_local(m.vertices, m.faces, use_cache=False, quiet=True)


# ---- progress -------------------------------------------------------------------------------
def _fake_coacd(monkeypatch: pytest.MonkeyPatch, seconds: float) -> list[float]:
    """A decomposition that takes ``seconds`` and returns the mesh's hull; counts calls."""
    calls: list[float] = []

    def fake(V: np.ndarray, F: np.ndarray, s: convex.Settings) -> list[convex.Part]:
        calls.append(s.threshold)
        time.sleep(seconds)
        return [convex.hull_part(V)]

    monkeypatch.setattr(convex, "_run_coacd", fake)
    monkeypatch.setattr(convex, "PROGRESS_AFTER_S", 0.05)
    monkeypatch.setattr(convex, "PROGRESS_EVERY_S", 0.1)
    return calls


def test_progress_lines_for_a_slow_decomposition_and_none_when_cached(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls = _fake_coacd(monkeypatch, 0.35)
    lines: list[str] = []
    convex.set_progress(lines.append)
    m = u_prism()
    convex.decompose_local(m.vertices, m.faces, label="obstacles[3] 'rock'")
    assert calls and len(lines) >= 2
    assert all("\n" not in line for line in lines)
    assert lines[0].startswith(
        "decomposing obstacles[3] 'rock' (28 triangles) for MuJoCo's collision: "
    )
    assert lines[0].endswith(" s...")
    assert lines[-1].startswith("decomposed obstacles[3] 'rock' (28 triangles): 1 convex part in")
    lines.clear()
    convex.decompose_local(m.vertices, m.faces, label="obstacles[3] 'rock'")  # cached now
    assert len(calls) == 1 and lines == []


def test_progress_goes_to_stderr_and_can_be_silenced(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    _fake_coacd(monkeypatch, 0.2)
    m = u_prism()
    convex.decompose_local(m.vertices, m.faces, use_cache=False)
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("decomposing a mesh (28 triangles)")
    convex.decompose_local(m.vertices, m.faces, use_cache=False, quiet=True)
    assert capsys.readouterr() == ("", "")
    assert convex.set_progress(None) is convex._stderr_line
    convex.decompose_local(m.vertices, m.faces, use_cache=False)
    assert capsys.readouterr() == ("", "")


def test_no_progress_for_a_fast_decomposition(monkeypatch: pytest.MonkeyPatch) -> None:
    _fake_coacd(monkeypatch, 0.0)
    monkeypatch.setattr(convex, "PROGRESS_AFTER_S", 2.0)
    lines: list[str] = []
    convex.set_progress(lines.append)
    m = u_prism()
    convex.decompose_local(m.vertices, m.faces, use_cache=False)
    assert lines == []


def test_a_failing_callback_does_not_fail_the_decomposition(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _fake_coacd(monkeypatch, 0.2)

    def broken(line: str) -> None:
        raise OSError("stderr closed")

    convex.set_progress(broken)
    m = u_prism()
    assert len(convex.decompose_local(m.vertices, m.faces, use_cache=False)) == 1


# ---- cache ----------------------------------------------------------------------------------
def _changed(value: object) -> object:
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    assert isinstance(value, float)
    return value * 1.5 if value else 0.5


def test_cache_key_changes_with_every_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    m = u_prism()
    base = convex.Settings()
    keys = {"base": convex.cache_key(m.vertices, m.faces, base)}
    for f in dataclasses.fields(convex.Settings):
        s = dataclasses.replace(base, **{f.name: _changed(getattr(base, f.name))})
        keys[f.name] = convex.cache_key(m.vertices, m.faces, s)
    moved = m.vertices + np.array([0.0, 0.0, 1e-6])
    keys["mesh"] = convex.cache_key(moved, m.faces, base)
    monkeypatch.setattr(convex, "_CACHE_VERSION", convex._CACHE_VERSION + 1)
    keys["version"] = convex.cache_key(m.vertices, m.faces, base)
    assert len(set(keys.values())) == len(keys), keys


def test_corrupt_cache_entry_is_recomputed(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _fake_coacd(monkeypatch, 0.0)
    m = u_prism()
    key = convex.cache_key(m.vertices, m.faces, convex.DEFAULT)
    entry = convex.cache_dir() / "coacd" / f"{key}.npz"
    entry.parent.mkdir(parents=True)
    entry.write_bytes(b"not an npz")
    assert len(convex.decompose_local(m.vertices, m.faces)) == 1
    assert len(calls) == 1 and convex._load(entry) is not None
    assert not list(entry.parent.glob("*.tmp"))  # written atomically, nothing left behind


# ---- real coacd on a small concave mesh -----------------------------------------------------
def test_parts_cover_the_mesh_and_keep_the_notch_open(u_parts: list[convex.Part]) -> None:
    P = np.random.default_rng(0).uniform([0, 0, 0], [3, 3, 1], size=(40000, 3))
    inside = inside_u(P)
    underfill = float((inside & ~in_any_part(u_parts, P)).sum() / inside.sum())
    assert underfill <= UNDERFILL_BOUND
    notch = np.array([[1.5, 2.5, 0.5], [1.5, 2.0, 0.5]])  # the U's opening stays open
    assert not in_any_part(u_parts, notch).any()
    assert 2 <= len(u_parts) <= convex.MAX_PARTS


def test_decomposition_is_deterministic(u_parts: list[convex.Part]) -> None:
    m = u_prism()
    again = convex.decompose_local(m.vertices, m.faces, use_cache=False, quiet=True)
    assert len(again) == len(u_parts)
    for (v1, f1), (v2, f2) in zip(again, u_parts, strict=True):
        np.testing.assert_array_equal(v1, v2)
        np.testing.assert_array_equal(f1, f2)


def test_part_count_is_capped() -> None:
    m = u_prism()
    s = convex.Settings(threshold=0.01, max_parts=2)
    parts = convex.decompose_local(m.vertices, m.faces, settings=s, use_cache=False, quiet=True)
    assert len(parts) <= 2
    # Merged hulls still cover the mesh (coacd's hull vertices move by up to ~1e-3 x size).
    assert in_any_part(parts, np.asarray(m.vertices), tol=3e-3).all()


def test_parts_are_closed_outward_hulls(u_parts: list[convex.Part]) -> None:
    for v, f in u_parts:
        part = trimesh.Trimesh(v, f, process=False)
        assert part.is_watertight and part.volume > 0


# ---- the safety net and merging -------------------------------------------------------------
@pytest.mark.parametrize(
    ("counts", "expected"),
    [
        # 10 -> 60 pieces: a growth of 6 predicts 360 > max_leaves at 0.05, so 0.1 is kept.
        ({0.2: 10, 0.1: 60, 0.05: 400}, [0.2, 0.1]),
        # A ring-like growth of 1.1 goes on to the threshold, many pieces or not.
        ({0.2: 100, 0.1: 110, 0.05: 121}, [0.2, 0.1, 0.05]),
    ],
)
def test_a_step_that_would_explode_is_not_taken(
    monkeypatch: pytest.MonkeyPatch, counts: dict[float, int], expected: list[float]
) -> None:
    coacd = pytest.importorskip("coacd")
    asked: list[float] = []

    def fake_run(mesh: object, threshold: float, **kw: object) -> list[list[np.ndarray]]:
        asked.append(threshold)
        cube = trimesh.creation.box(extents=(1, 1, 1))
        step = np.array([2.0, 0.0, 0.0])  # apart: nothing to merge for free
        return [[cube.vertices + i * step, cube.faces] for i in range(counts[round(threshold, 3)])]

    monkeypatch.setattr(coacd, "run_coacd", fake_run)
    m = u_prism()
    parts = convex._run_coacd(np.asarray(m.vertices), np.asarray(m.faces), convex.DEFAULT)
    assert asked == expected and len(parts) == min(counts[expected[-1]], convex.MAX_PARTS)


def test_merge_hulls_caps_covers_and_merges_for_free() -> None:
    rng = np.random.default_rng(1)
    clouds = [rng.uniform(0, 1, size=(8, 3)) + np.array([1.1 * i, 0, 0]) for i in range(10)]
    merged = convex.merge_hulls(clouds, max_parts=3, free_volume=0.0)
    assert len(merged) == 3
    parts = [convex.hull_part(p) for p in merged]
    assert in_any_part(parts, np.vstack(clouds), tol=1e-9).all()
    # Two halves of a box 0.1 mm apart (1e-4 of overfill) merge below the cap only when that
    # is free; a distant box stays apart.
    box = np.asarray(trimesh.creation.box(extents=(1, 1, 1)).vertices)
    half = box * [0.5, 1, 1]
    pieces = [half - np.array([0.25, 0, 0]), half + np.array([0.2501, 0, 0]), box + 5.0]
    assert len(convex.merge_hulls(pieces, max_parts=3, free_volume=1e-3)) == 2
    assert len(convex.merge_hulls(pieces, max_parts=3, free_volume=1e-5)) == 3


# ---- other shapes ---------------------------------------------------------------------------
def test_open_plate_becomes_slabs_without_coacd(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(convex, "_run_coacd", lambda *a: pytest.fail("coacd ran"))
    xs, ys = np.linspace(-3, 3, 4), np.linspace(-2, 2, 3)
    V = np.array([(x, y, 1.5 * np.cos(np.pi * x / 6)) for y in ys for x in xs])
    F = []
    for j in range(2):
        for i in range(3):
            a, b, c, d = 4 * j + i, 4 * j + i + 1, 4 * j + i + 4, 4 * j + i + 5
            F += [(a, b, d), (a, d, c)]
    F = np.array(F[:-1])  # 11 triangles
    parts = convex.decompose_local(V, F)
    assert len(parts) == 11
    thickness = convex.DEFAULT.slab_thickness * 6.0
    for (v, f), tri in zip(parts, F, strict=True):
        slab = trimesh.Trimesh(v, f, process=False)
        assert slab.is_watertight and slab.volume > 0
        assert in_any_part([(v, f)], V[tri].mean(axis=0, keepdims=True), tol=1e-9).all()
        area = 0.5 * np.linalg.norm(np.cross(V[tri[1]] - V[tri[0]], V[tri[2]] - V[tri[0]]))
        assert slab.volume == pytest.approx(area * thickness)


def test_convex_mesh_is_its_own_hull(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(convex, "_run_coacd", lambda *a: pytest.fail("coacd ran"))
    box = trimesh.creation.box(extents=(2, 3, 4))
    assert len(convex.decompose_local(box.vertices, box.faces)) == 1


def test_bundled_scenarios_use_shipped_parts() -> None:
    """A fresh install decomposes nothing for the bundled scenarios, and no stale files ship."""
    shipped = {p.stem for p in convex.bundled_cache_dir().glob("*.npz")}
    used = set()
    for path in sorted(paths.scenarios_dir().glob("*.toml")):
        for ob in load_scenario(path).obstacles:
            if ob.kind != "mesh" or convex.is_convex(ob.local_vertices, ob.faces):
                continue
            s = dataclasses.replace(convex.DEFAULT, threshold=ob.convex_threshold)
            used.add(convex.cache_key(ob.local_vertices, ob.faces, s))
    assert used and used == shipped, (sorted(used), sorted(shipped))


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
