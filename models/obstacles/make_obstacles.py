"""Generate the bundled obstacle meshes (deterministic; run from anywhere).

    python models/obstacles/make_obstacles.py

Coordinates are the obstacle's own frame in the scenario convention (x north, y east,
z down), metres, centred on the origin:

* ``rock.stl``: a boulder, an icosphere (radius 4 m) perturbed radially by a fixed sum of
  sinusoids of the direction and flattened vertically; mildly concave.
* ``tunnel_wall.obj``: a wall 8 m thick (x) spanning 60 m (y) by 18 m (z) with a round tunnel
  (radius 4.5 m, 48 sides) through it, its axis along x, offset 10 m east of the centre:
  closed, watertight, concave.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def rock(radius: float = 4.0) -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    d = np.asarray(sphere.vertices)
    bumps = (
        0.12 * np.sin(3.0 * d[:, 0] + 1.0) * np.cos(2.0 * d[:, 1])
        + 0.08 * np.sin(5.0 * d[:, 1] + 2.0 * d[:, 2])
        + 0.06 * np.cos(4.0 * d[:, 2] + 3.0 * d[:, 0])
    )
    v = d * radius * (1.0 + bumps)[:, None]
    v[:, 2] *= 0.7  # boulders are flatter than they are wide
    return trimesh.Trimesh(v, sphere.faces, process=True)


def _rect_ray(cy: float, cz: float, hy: float, hz: float, ang: float) -> tuple[float, float]:
    """Where the ray from (cy, cz) at angle ang meets the rectangle |y| <= hy, |z| <= hz."""
    dy, dz = math.cos(ang), math.sin(ang)
    ts = []
    for lim, c, d in ((hy, cy, dy), (-hy, cy, dy), (hz, cz, dz), (-hz, cz, dz)):
        if abs(d) > 1e-12:
            t = (lim - c) / d
            if t > 0:
                ts.append(t)
    t = min(t for t in ts if abs(cy + t * dy) <= hy + 1e-9 and abs(cz + t * dz) <= hz + 1e-9)
    return cy + t * dy, cz + t * dz


def tunnel_wall(
    thickness: float = 8.0,
    width: float = 60.0,
    height: float = 18.0,
    hole_radius: float = 4.5,
    hole_y: float = 10.0,
    hole_z: float = 0.0,
    sides: int = 48,
) -> trimesh.Trimesh:
    hy, hz = width / 2, height / 2
    base = [2 * math.pi * k / sides for k in range(sides)]
    # The rectangle's corners as seen from the hole centre, so its edges stay straight.
    corners = [math.atan2(sz * hz - hole_z, sy * hy - hole_y) % (2 * math.pi)
               for sy, sz in ((1, 1), (-1, 1), (-1, -1), (1, -1))]  # fmt: skip
    angles = sorted(set(base) | set(corners))
    n = len(angles)
    inner = [
        (hole_y + hole_radius * math.cos(a), hole_z + hole_radius * math.sin(a)) for a in angles
    ]
    outer = [_rect_ray(hole_y, hole_z, hy, hz, a) for a in angles]
    x0, x1 = -thickness / 2, thickness / 2
    # Vertex blocks: inner front, outer front, inner back, outer back.
    V = np.array(
        [(x0, y, z) for y, z in inner]
        + [(x0, y, z) for y, z in outer]
        + [(x1, y, z) for y, z in inner]
        + [(x1, y, z) for y, z in outer]
    )
    IF, OF, IB, OB = 0, n, 2 * n, 3 * n
    F = []
    for k in range(n):
        j = (k + 1) % n
        F += [(IF + k, OF + k, OF + j), (IF + k, OF + j, IF + j)]  # front ring
        F += [(IB + k, OB + j, OB + k), (IB + k, IB + j, OB + j)]  # back ring
        F += [(OF + k, OB + k, OB + j), (OF + k, OB + j, OF + j)]  # outer sides
        F += [(IF + k, IB + j, IB + k), (IF + k, IF + j, IB + j)]  # tunnel bore
    mesh = trimesh.Trimesh(V, np.array(F), process=True)
    trimesh.repair.fix_normals(mesh)  # outward, consistently wound
    return mesh


def main() -> None:
    r = rock()
    w = tunnel_wall()
    assert r.is_watertight and w.is_watertight, "generated meshes must be closed"
    r.export(str(HERE / "rock.stl"))
    w.export(str(HERE / "tunnel_wall.obj"), digits=6)
    for name in ("rock.stl", "tunnel_wall.obj"):
        print(f"{name}: {(HERE / name).stat().st_size} bytes")


if __name__ == "__main__":
    main()
