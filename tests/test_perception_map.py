"""The occupancy map: free along a beam, occupied at its end; a box scanned from four sides."""

from __future__ import annotations

import numpy as np
import pytest

from planning import PlanningProblem
from uuv_mujoco.perception.occupancy import MapWorld, OccupancyMap, surface_mesh

LO, HI = np.array([0.0, 0.0, 0.0]), np.array([40.0, 40.0, 15.0])


def _sampled_cells(grid: OccupancyMap, a: np.ndarray, b: np.ndarray) -> set[tuple]:
    """An independent oracle: the cells of 200k points along a -> b."""
    t = np.linspace(0.0, 1.0, 200_001)[:, None]
    return set(map(tuple, grid.cell_of(a + t * (b - a)).tolist()))


@pytest.mark.parametrize(
    "a,b",
    [
        ([1.1, 1.2, 3.3], [17.9, 9.4, 7.05]),
        ([20.3, 30.1, 2.2], [3.7, 2.9, 12.6]),
        ([5.25, 5.2, 5.1], [5.25, 25.8, 5.1]),  # along one axis
    ],
)
def test_cells_a_beam_passes_become_free_and_its_end_occupied(a: list, b: list) -> None:
    grid = OccupancyMap(LO, HI, 0.5)
    a, b = np.array(a), np.array(b)
    grid.insert(a, b[None])
    end = tuple(grid.cell_of(b[None])[0])
    passed = _sampled_cells(grid, a, b) - {end}
    free = set(map(tuple, np.argwhere(grid.free()).tolist()))
    occupied = set(map(tuple, np.argwhere(grid.occupied()).tolist()))
    assert free == passed and occupied == {end}
    assert grid.occupied_centres().shape == (1, 3)


def _ray_box(o: np.ndarray, dirs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Slab-method entry distance of rays into an axis-aligned box (NaN: miss)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / dirs, (hi - o) / dirs
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((near <= far) & (near > 0), near, np.nan)


def test_a_box_scanned_from_four_sides_is_inside_the_box_grown_by_one_cell() -> None:
    res = 0.5
    grid = OccupancyMap(LO, HI, res)
    box_lo, box_hi = np.array([15.1, 17.3, 4.2]), np.array([23.7, 22.9, 10.6])
    centre = (box_lo + box_hi) / 2
    az, el = np.meshgrid(np.radians(np.linspace(-40, 40, 81)), np.radians(np.linspace(-25, 25, 41)))
    az, el = az.ravel(), el.ravel()
    rng = np.random.default_rng(1)
    for heading in np.radians([0.0, 90.0, 180.0, 270.0]):
        o = centre - 12.0 * np.array([np.cos(heading), np.sin(heading), 0.0])
        dirs = np.column_stack(
            [np.cos(el) * np.cos(az + heading), np.cos(el) * np.sin(az + heading), -np.sin(el)]
        )
        for _ in range(3):  # a few pings, a little noise
            r = _ray_box(o, dirs, box_lo, box_hi) + rng.normal(0.0, 0.02, len(dirs))
            grid.insert(o, o + r[:, None] * dirs)
    occ = grid.occupied_centres()
    assert len(occ) > 300
    assert np.all(occ >= box_lo - res) and np.all(occ <= box_hi + res)
    # Every side face is covered, and nothing sits deep inside the box (it was never seen).
    for axis in (0, 1):
        for face in (box_lo[axis], box_hi[axis]):
            assert np.sum(np.abs(occ[:, axis] - face) <= res) > 50
    deep = np.all((occ > box_lo + 2 * res) & (occ < box_hi - 2 * res), axis=1)
    assert not deep.any()
    # And the space in front of the faces was carved free.
    assert grid.free().sum() > 5 * len(occ)


def test_boundary_returns_are_kept_apart_and_the_map_world_blocks_a_path() -> None:
    grid = OccupancyMap(LO, HI, 0.5)
    o = np.array([2.0, 20.0, 5.0])
    wall = np.column_stack([np.full(21, 20.2), np.linspace(15.0, 25.0, 21), np.full(21, 5.1)])
    seabed = np.array([[10.0, 20.0, 15.0 - 1e-6]])
    grid.insert(o, np.vstack([wall, seabed]), boundary=[False] * 21 + [True])
    assert len(grid.occupied_centres()) == 21
    assert len(grid.to_npz_fields()["boundary_centres"]) == 1
    mw = MapWorld(grid)
    assert mw.sync() == 21 and mw.sync() == 0
    problem = PlanningProblem(mw.world, o, [35.0, 20.0, 5.0], LO + 1, HI - 1, 1.0, 0.5)
    assert not problem.is_motion_valid(o, [35.0, 20.0, 5.0])
    assert problem.is_motion_valid(o, [2.0, 30.0, 5.0])  # beside the wall
    cell = mw.nearest_cell(o, [35.0, 20.0, 5.0])
    assert cell is not None and abs(cell[0] - 20.25) < 1e-9 and abs(cell[1] - 20.0) <= 0.25


def test_surface_mesh_is_the_faces_between_cells_and_the_rest() -> None:
    rng = np.random.default_rng(5)
    mask = rng.random((8, 7, 6)) < 0.3
    mask[2:6, 1:5, 0:6] = True
    V, F = surface_mesh(mask)
    quads = {frozenset(map(tuple, V[F[i]].tolist() + V[F[i + len(F) // 2]].tolist()))
             for i in range(len(F) // 2)}  # fmt: skip
    expect = set()
    for c in map(tuple, np.argwhere(mask).tolist()):
        for axis in range(3):
            for step in (-1, 1):
                n = list(c)
                n[axis] += step
                inside = all(0 <= n[a] < mask.shape[a] for a in range(3))
                if inside and mask[tuple(n)]:
                    continue
                plane = c[axis] + (1 if step > 0 else 0)
                u, v = [a for a in range(3) if a != axis]
                corners = set()
                for du in (0, 1):
                    for dv in (0, 1):
                        p = list(c)
                        p[axis], p[u], p[v] = plane, c[u] + du, c[v] + dv
                        corners.add(tuple(p))
                expect.add(frozenset(corners))
    assert quads == expect and len(F) == 2 * len(expect)


def test_shortcut_keeps_every_motion_valid_and_never_lengthens() -> None:
    from planning import World, path_length
    from uuv_mujoco.perception.replanning import shortcut

    world = World()
    world.add_box([20.0, 20.0, 7.5], [2.0, 16.0, 15.0])
    problem = PlanningProblem(world, [2.0, 20.0, 7.0], [38.0, 20.0, 7.0], LO + 1, HI - 1, 1.0, 0.5)
    zigzag = np.array(
        [[2, 20, 7], [6, 24, 7], [10, 27, 7], [14, 30, 7], [20, 31, 7], [26, 30, 7],
         [30, 27, 7], [34, 24, 7], [38, 20, 7]], dtype=float,
    )  # fmt: skip
    assert problem.is_path_valid(zigzag)
    short = shortcut(zigzag, problem)
    assert len(short) < len(zigzag) and problem.is_path_valid(short)
    assert path_length(short) <= path_length(zigzag)
    assert np.array_equal(short[0], zigzag[0]) and np.array_equal(short[-1], zigzag[-1])
