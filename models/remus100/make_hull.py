"""Generate the REMUS 100 hull mesh (assets/hull.stl): a Myring profile revolved about x.

Run from anywhere: ``python models/remus100/make_hull.py``; the output is deterministic.
The nose and tail are Prestero's (2001, Table 2.1) Myring parameters of the REMUS; the
parallel mid-body is lengthened so that the hull is PVS's L = 1.6 m (Prestero's vehicle is
1.33 m), with PVS's diameter 0.19 m. The mesh is visual only: the hydrodynamics come from
the coefficients in remus100.xml, not from this shape.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

LENGTH = 1.6  # m, PVS L
DIAMETER = 0.19  # m, PVS D (Prestero: 0.191)
NOSE_LENGTH = 0.191  # a, Prestero
NOSE_OFFSET = 0.0165  # a_offset, Prestero: the blunt nose tip
TAIL_LENGTH = 0.541  # c, Prestero
TAIL_OFFSET = 0.0368  # c_offset, Prestero: the cut-off tail cone
NOSE_EXPONENT = 2.0  # n, Prestero
TAIL_ANGLE = 0.436  # theta [rad], Prestero: the tail's half-angle
MID_LENGTH = LENGTH - (NOSE_LENGTH - NOSE_OFFSET) - (TAIL_LENGTH - TAIL_OFFSET)
STATIONS = 64
SECTIONS = 48


def myring_radius(xi: np.ndarray) -> np.ndarray:
    """Hull radius at distance xi from the nose tip (Prestero 2001, eqs. 2.1-2.2)."""
    a, c, d, n = NOSE_LENGTH, TAIL_LENGTH, DIAMETER, NOSE_EXPONENT
    forward = a + MID_LENGTH - NOSE_OFFSET  # l_f: nose tip to the start of the tail
    r = np.full_like(xi, 0.5 * d)
    nose = xi < a - NOSE_OFFSET
    r[nose] = 0.5 * d * (1.0 - ((xi[nose] + NOSE_OFFSET - a) / a) ** 2) ** (1.0 / n)
    tail = xi > forward
    s, tan_t = xi[tail] - forward, math.tan(TAIL_ANGLE)
    r[tail] = 0.5 * d - (1.5 * d / c**2 - tan_t / c) * s**2 + (d / c**3 - tan_t / c**2) * s**3
    return np.clip(r, 0.0, None)


def make_hull() -> trimesh.Trimesh:
    s = 0.5 * (1.0 - np.cos(np.linspace(0.0, math.pi, STATIONS)))  # denser at the ends
    xi = s * LENGTH
    r = myring_radius(xi)
    # Close the blunt ends with points on the axis (revolve needs radius 0 at both ends).
    profile = np.vstack([[0.0, 0.0], np.column_stack([r, xi]), [0.0, LENGTH]])
    mesh = trimesh.creation.revolve(profile, sections=SECTIONS)
    mesh.merge_vertices()
    # revolve's axis is +z, height from the nose tip: to body FLU (x forward), the origin at
    # the middle of the hull (PVS's CO, the fins at x = -L/2).
    to_body = np.array([[0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)
    mesh.apply_transform(to_body)
    mesh.apply_translation([LENGTH / 2, 0.0, 0.0])
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def main() -> None:
    mesh = make_hull()
    out = Path(__file__).resolve().parent / "assets" / "hull.stl"
    out.parent.mkdir(exist_ok=True)
    mesh.export(out)
    print(f"wrote {out}: {len(mesh.faces)} faces, watertight={mesh.is_watertight}")
    print(f"x from {mesh.bounds[0, 0]:.4f} to {mesh.bounds[1, 0]:.4f} m, diameter {DIAMETER} m")
    print(
        f"volume {mesh.volume:.5f} m^3 (PVS's spheroid: {math.pi / 6 * LENGTH * DIAMETER**2:.5f})"
    )


if __name__ == "__main__":
    main()
