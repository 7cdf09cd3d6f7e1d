"""Generate the UUV hull mesh (hull.stl) from a Myring profile revolved about the body x axis.

Run from anywhere: ``python models/uuv/assets/make_hull.py``. The output is deterministic.
The profile (Myring 1976) is the standard streamlined torpedo form used for REMUS-class
vehicles; its dimensions are chosen so the displaced volume makes the 185 kg vehicle
neutrally buoyant in sea water (rho = 1025 kg/m^3).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

NOSE_LENGTH = 0.50  # a [m]
MID_LENGTH = 0.95  # b [m]
TAIL_LENGTH = 0.55  # c [m]
DIAMETER = 0.388  # d [m]
NOSE_EXPONENT = 2.0  # n
TAIL_ANGLE = 0.40  # theta [rad], half-angle at the tail tip
RHO_WATER = 1025.0
STATIONS = 48
SECTIONS = 40


def myring_radius(x: np.ndarray) -> np.ndarray:
    """Hull radius at distance x from the nose tip."""
    a, b, c, d = NOSE_LENGTH, MID_LENGTH, TAIL_LENGTH, DIAMETER
    r = np.empty_like(x)
    nose = x < a
    tail = x > a + b
    r[nose] = 0.5 * d * (1.0 - ((x[nose] - a) / a) ** 2) ** (1.0 / NOSE_EXPONENT)
    r[~nose & ~tail] = 0.5 * d
    xi = x[tail] - a - b
    tan_t = math.tan(TAIL_ANGLE)
    r[tail] = 0.5 * d - (1.5 * d / c**2 - tan_t / c) * xi**2 + (d / c**3 - tan_t / c**2) * xi**3
    return np.clip(r, 0.0, None)


def make_hull() -> trimesh.Trimesh:
    length = NOSE_LENGTH + MID_LENGTH + TAIL_LENGTH
    # Cosine spacing puts more stations at nose and tail, where curvature is.
    s = 0.5 * (1.0 - np.cos(np.linspace(0.0, math.pi, STATIONS)))
    x = s * length
    r = myring_radius(x)
    r[0] = r[-1] = 0.0
    # trimesh revolves a (radius, height) polyline about +z; height runs tail -> nose.
    profile = np.column_stack([r, x])
    mesh = trimesh.creation.revolve(profile, sections=SECTIONS)
    mesh.merge_vertices()
    # Body frame (MuJoCo FLU): x forward (nose), origin at the centre of buoyancy.
    to_body = np.array([[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)
    mesh.apply_transform(to_body)
    mesh.apply_translation(-mesh.center_mass)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def main() -> None:
    mesh = make_hull()
    out = Path(__file__).with_name("hull.stl")
    mesh.export(out)
    mass = 185.0
    inertia = mesh.moment_inertia * (mass / mesh.volume)  # uniform solid of the vehicle mass
    print(f"wrote {out}: {len(mesh.faces)} faces, watertight={mesh.is_watertight}")
    print(f"length {mesh.extents[0]:.3f} m, diameter {DIAMETER:.3f} m")
    print(f"volume {mesh.volume:.4f} m^3 -> buoyant mass {mesh.volume * RHO_WATER:.1f} kg")
    print("solid inertia at 185 kg (kg m^2):", np.round(np.diag(inertia), 2))


if __name__ == "__main__":
    main()
