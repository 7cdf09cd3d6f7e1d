"""The sonar fan against geometry: exact ray-sphere ranges, and nothing beyond the range."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from uuv_mujoco import frames
from uuv_mujoco.perception import SonarConfig
from uuv_mujoco.perception.sonar import Sonar, fan_directions

SPHERE_C = np.array([25.0, 4.0, 6.0])  # NED
SPHERE_R = 7.0


def _model(center_ned: np.ndarray, radius: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
    c = frames.ned_to_mj(center_ned)
    xml = f"""
    <mujoco>
      <worldbody>
        <geom name="rock" type="sphere" size="{radius}" pos="{c[0]} {c[1]} {c[2]}"/>
        <body name="hull">
          <freejoint/>
          <geom type="capsule" size="0.2" fromto="-0.8 0 0 0.8 0 0"/>
          <site name="sonar" pos="0.9 0.05 -0.1" euler="0 5 3"/>
        </body>
      </worldbody>
    </mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def _sonar(config: SonarConfig, center=SPHERE_C, radius=SPHERE_R, seed: int = 0) -> Sonar:
    m, d = _model(center, radius)
    mujoco.mj_forward(m, d)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "sonar")
    hull = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hull")
    return Sonar(m, d, hull, site, config, np.random.default_rng(seed))


def _ray_sphere(o: np.ndarray, dirs: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Nearest positive intersection distance of unit rays o + t d with a sphere (NaN: miss)."""
    oc = o - c
    b = dirs @ oc
    disc = b * b - (oc @ oc - r * r)
    t = -b - np.sqrt(np.where(disc >= 0, disc, np.nan))
    return np.where(t >= 0, t, np.nan)


EXACT = SonarConfig(range_sd=0.0, dropout=0.0, beams_h=32, beams_v=6)


@pytest.mark.parametrize("psi_deg,theta_deg", [(0.0, 0.0), (8.0, -4.0), (-12.0, 6.0)])
def test_ranges_equal_the_ray_sphere_intersection(psi_deg: float, theta_deg: float) -> None:
    sonar = _sonar(EXACT)
    p = np.array([1.0, 2.0, 5.0])
    R = frames.rotation_ned_from_euler(0.0, math.radians(theta_deg), math.radians(psi_deg))
    scan = sonar.scan(R, p)
    expect = _ray_sphere(sonar.origin(R, p), sonar.directions(R), SPHERE_C, SPHERE_R)
    lo, hi = EXACT.range
    expect[(expect < lo) | (expect > hi)] = np.nan
    hits = ~np.isnan(expect)
    assert hits.sum() > 20 and (~hits).sum() > 20  # the fan sees the sphere and past it
    assert np.array_equal(np.isnan(scan.ranges), ~hits)
    assert np.max(np.abs(scan.ranges[hits] - expect[hits])) < 1e-9
    # The points are on the sphere.
    pts = sonar.points(scan.ranges, R, p)[hits]
    assert np.max(np.abs(np.linalg.norm(pts - SPHERE_C, axis=1) - SPHERE_R)) < 1e-9
    assert np.all(scan.geom_ids[hits] == 0) and np.all(scan.geom_ids[~hits] == -1)


def test_beams_beyond_the_range_return_nothing() -> None:
    far = np.array([75.0, 0.0, 5.0])  # its near surface 68 m away: beyond 60 m
    sonar = _sonar(EXACT, center=far, radius=SPHERE_R)
    R = np.eye(3)
    scan = sonar.scan(R, np.array([0.0, 0.0, 5.0]))
    assert np.all(np.isnan(scan.ranges)) and np.all(scan.geom_ids == -1)
    longer = _sonar(SonarConfig(range_sd=0.0, dropout=0.0, range=(1.0, 80.0)), far, SPHERE_R)
    assert np.nanmin(longer.scan(R, np.array([0.0, 0.0, 5.0])).ranges) == pytest.approx(
        68.0 - 0.9, abs=0.2
    )


def test_fan_spans_the_fields_of_view() -> None:
    d = fan_directions(SonarConfig())
    assert d.shape == (512, 3) and np.allclose(np.linalg.norm(d, axis=1), 1.0)
    az = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    el = np.degrees(np.arcsin(-d[:, 2]))
    assert az.min() == pytest.approx(-60.0) and az.max() == pytest.approx(60.0)
    assert el.min() == pytest.approx(-10.0) and el.max() == pytest.approx(10.0)


def test_noise_and_dropouts_are_seeded() -> None:
    noisy = SonarConfig(range_sd=0.05, dropout=0.1)
    p, R = np.array([1.0, 2.0, 5.0]), np.eye(3)
    a = [_sonar(noisy, seed=3).scan(R, p).ranges for _ in range(2)]
    b = _sonar(noisy, seed=4).scan(R, p).ranges
    assert np.array_equal(a[0], a[1], equal_nan=True)
    assert not np.array_equal(a[0], b, equal_nan=True)
    exact = _sonar(EXACT.__class__(range_sd=0.0, dropout=0.0)).scan(R, p).ranges
    both = ~np.isnan(a[0]) & ~np.isnan(exact)
    err = a[0][both] - exact[both]
    assert 0.03 < err.std() < 0.07
    lost = np.isnan(a[0]) & ~np.isnan(exact)
    assert 0.03 < lost.sum() / (~np.isnan(exact)).sum() < 0.2


@pytest.mark.parametrize(
    "kw,field",
    [
        ({"fov_h_deg": 0.0}, "perception.sonar.fov_h_deg"),
        ({"fov_v_deg": 181.0}, "perception.sonar.fov_v_deg"),
        ({"range": (5.0, 5.0)}, "perception.sonar.range"),
        ({"range": (9.0, 2.0)}, "perception.sonar.range"),
    ],
)
def test_bad_config_names_the_field(kw: dict, field: str) -> None:
    with pytest.raises(ValueError, match=f"^{field}: "):
        SonarConfig(**kw)
