"""A forward-looking multibeam sonar, ray-cast with ``mujoco.mj_multiRay``.

The fan is ``beams_h`` azimuths x ``beams_v`` elevations, spread evenly over the fields of
view about the ``sonar`` site's forward axis; in the site frame (FRD) beam (az, el) is
(cos el cos az, cos el sin az, -sin el): az > 0 to starboard, el > 0 up. Like the DVL
(``uuv_mujoco.sensors.dvl``) each beam is cast from the site against every static geom, the
hull body excluded; unlike it the water surface (group 1) returns too. A beam returns when
min <= range <= max; then its range gets Gaussian noise, and with probability ``dropout`` it
returns nothing. Every scan draws the same number of random numbers, so a seed gives one
sequence of scans however many beams hit.

The rays are cast from the true pose; ``points`` turns ranges into NED points from any pose
(the estimate's, with navigation on), so a navigation error shifts the map.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from .. import frames
from ..sensors.dvl import site_frame_body
from .config import SonarConfig

FloatArray = NDArray[np.float64]
RAY_GEOMGROUP = np.ones(6, dtype=np.uint8)  # every group: the surface and seabed return too
_FLIP = np.array([1.0, -1.0, -1.0])  # FRD/NED <-> MuJoCo (frames.ned_to_mj)


class SonarScan(NamedTuple):
    ranges: FloatArray  # (n,) m; NaN: no return
    geom_ids: NDArray[np.int32]  # (n,) the geom each beam hit (-1: none)


def fan_directions(config: SonarConfig) -> FloatArray:
    """(beams_h * beams_v, 3) unit beam directions in the site frame (FRD), azimuth-major."""

    def spread(fov_deg: float, n: int) -> FloatArray:
        half = math.radians(fov_deg) / 2.0
        return np.zeros(1) if n == 1 else np.linspace(-half, half, n)

    az, el = np.meshgrid(
        spread(config.fov_h_deg, config.beams_h),
        spread(config.fov_v_deg, config.beams_v),
        indexing="ij",
    )
    az, el = az.ravel(), el.ravel()
    return np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)])


class Sonar:
    """The fan on one site of the hull; ``scan`` casts it at a pose."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        hull_body_id: int,
        site_id: int,
        config: SonarConfig,
        rng: np.random.Generator,
    ):
        self.model, self.data, self.hull = model, data, int(hull_body_id)
        self.config, self.rng = config, rng
        self.r_site, R_site = site_frame_body(model, site_id)
        self.beams_body = fan_directions(config) @ R_site.T  # rows: beams in the body frame
        n = config.n_beams
        self.n = n
        self._vec = np.zeros(3 * n)
        self._dirs = self._vec.reshape(n, 3)  # a view: np.dot writes the ray directions
        self._pnt = np.zeros(3)
        self._geomid = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n)
        self._lo, self._hi = config.range

    def cast(self, R_nb: FloatArray, p_ned: FloatArray) -> SonarScan:
        """Exact ranges (no noise, no dropout) from the hull pose (R_nb body -> NED, p NED)."""
        self._pnt[:] = frames.ned_to_mj(p_ned + R_nb @ self.r_site)
        np.dot(self.beams_body, R_nb.T * _FLIP, out=self._dirs)  # b R_nb^T T: MuJoCo world
        mujoco.mj_multiRay(
            self.model, self.data, self._pnt, self._vec, RAY_GEOMGROUP, True, self.hull,
            self._geomid, self._dist, None, self.n, self._hi,
        )  # fmt: skip
        d = self._dist.copy()
        # A miss is -1, below the minimum range.
        out = (d < self._lo) | (d > self._hi)
        d[out] = np.nan
        ids = self._geomid.copy()
        ids[out] = -1
        return SonarScan(d, ids)

    def scan(self, R_nb: FloatArray, p_ned: FloatArray) -> SonarScan:
        """One ping: ``cast`` with range noise and dropouts (2 n draws whatever the hits)."""
        c = self.config
        noise = self.rng.standard_normal(self.n)
        drop = self.rng.random(self.n) < c.dropout
        exact = self.cast(R_nb, p_ned)
        d = exact.ranges + c.range_sd * noise
        lost = drop | ~(d >= self._lo) | (d > self._hi)  # noise may push a return out of range
        d[lost] = np.nan
        ids = exact.geom_ids.copy()
        ids[lost] = -1
        return SonarScan(d, ids)

    def origin(self, R_nb: FloatArray, p_ned: FloatArray) -> FloatArray:
        """The site in NED at a hull pose."""
        return p_ned + R_nb @ self.r_site

    def points(self, ranges: FloatArray, R_nb: FloatArray, p_ned: FloatArray) -> FloatArray:
        """(n, 3) NED points of the ranges from a pose (NaN rows for no return)."""
        dirs = self.beams_body @ R_nb.T
        return self.origin(R_nb, p_ned) + ranges[:, None] * dirs

    def directions(self, R_nb: FloatArray) -> FloatArray:
        """(n, 3) unit beam directions in NED at an attitude."""
        return self.beams_body @ R_nb.T
