"""A gridded current field on a rectilinear NED grid: trilinear in space, linear in time.

The grid is given in NED metres (``x`` north, ``y`` east, ``z`` depth, each strictly
increasing, possibly non-uniform like ocean-model depth levels) and optionally in time
(seconds of simulation time). Outside the grid the values of its edge are held (positions
and times are clamped to the grid): ``netcdf.load_field`` checks that the workspace is
covered unless asked to clamp. Plain numpy: reading a NetCDF file is ``netcdf.py``'s job.

Per query the cell is found by bisection and the 8 (16 with time) corner vectors are
weighted together; trilinear interpolation reproduces any function that is linear in each
of x, y, z (and t) exactly.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence

import numpy as np

from .base import CurrentModel, FloatArray, Position

__all__ = ["GriddedCurrent"]


def _axis(name: str, values: Sequence[float] | FloatArray) -> FloatArray:
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name}: must be a non-empty 1-D axis, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: axis values must be finite")
    if a.size > 1 and not np.all(np.diff(a) > 0):
        raise ValueError(f"{name}: axis values must be strictly increasing")
    return a


def _locate(axis: list[float], v: float) -> tuple[int, float]:
    """(i, f): v lies at axis[i] + f (axis[i+1] - axis[i]), clamped to the axis."""
    i = bisect_right(axis, v) - 1
    if i < 0:
        return 0, 0.0
    if i >= len(axis) - 1:
        return len(axis) - 2, 1.0
    lo = axis[i]
    return i, (v - lo) / (axis[i + 1] - lo)


class GriddedCurrent(CurrentModel):
    """NED velocities ``data`` on the grid ``(times,) x, y, z``; see the module doc.

    ``data`` has shape (nt, nx, ny, nz, 3) with ``times`` (nt,), or (nx, ny, nz, 3) for a
    steady field (``times=None``). The last axis is (north, east, down) in m/s.
    """

    def __init__(
        self,
        x: Sequence[float] | FloatArray,
        y: Sequence[float] | FloatArray,
        z: Sequence[float] | FloatArray,
        data: FloatArray,
        times: Sequence[float] | FloatArray | None = None,
        label: str = "gridded field",
    ) -> None:
        axes = [_axis("x", x), _axis("y", y), _axis("z", z)]
        if times is not None:
            axes.insert(0, _axis("times", times))
        d = np.asarray(data, dtype=float)
        want = (*(a.size for a in axes), 3)
        if d.shape != want:
            raise ValueError(f"data: shape {d.shape} does not match the axes {want}")
        if times is None:
            d = d[np.newaxis]
        if not np.all(np.isfinite(d)):
            raise ValueError(f"data: {int(np.sum(~np.isfinite(d)))} non-finite value(s)")
        self.label = label
        self.x, self.y, self.z = axes[-3:]
        self.times = axes[0] if times is not None else None
        self.steady = times is None or axes[0].size == 1
        self._speed_bound = float(np.sqrt((d**2).sum(axis=-1)).max())
        # A single-sample spatial axis is padded to two equal samples, so every query has a
        # cell; a steady field never reads a second time sample.
        grid = [np.zeros(1) if times is None else axes[0], *axes[-3:]]
        for k in (1, 2, 3):
            if grid[k].size == 1:
                grid[k] = np.array([grid[k][0], grid[k][0] + 1.0])
                d = np.repeat(d, 2, axis=k)
        self._t_axis, self._x_axis, self._y_axis, self._z_axis = (a.tolist() for a in grid)
        self._data = np.ascontiguousarray(d)

    def velocity(self, t: float, position: Position) -> FloatArray:
        x, y, z = position.tolist() if isinstance(position, np.ndarray) else position
        ix, fx = _locate(self._x_axis, x)
        iy, fy = _locate(self._y_axis, y)
        iz, fz = _locate(self._z_axis, z)
        gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
        w = []  # corner weights in the C order of the (2, 2, 2) cell block
        for b in (gx, fx):
            for c in (b * gy, b * fy):
                w.append(c * gz)
                w.append(c * fz)
        if self.steady:
            cell = self._data[0, ix : ix + 2, iy : iy + 2, iz : iz + 2]
            return np.dot(w, cell.reshape(8, 3))
        it, ft = _locate(self._t_axis, t)
        gt = 1.0 - ft
        w = [gt * a for a in w] + [ft * a for a in w]
        cell = self._data[it : it + 2, ix : ix + 2, iy : iy + 2, iz : iz + 2]
        return np.dot(w, cell.reshape(16, 3))

    def max_speed_bound(self) -> float:
        # Interpolation is a convex combination of grid vectors and |.| is convex.
        return self._speed_bound

    @property
    def time_span(self) -> tuple[float, float] | None:
        if self.times is None:
            return None
        return float(self.times[0]), float(self.times[-1])

    def describe(self) -> str:
        shape = f"{self.x.size}x{self.y.size}x{self.z.size}"
        span = self.time_span
        when = (
            "steady"
            if span is None
            else f"{self.times.size} time(s) over t = {span[0]:.6g}..{span[1]:.6g} s"
        )
        rng = ", ".join(
            f"{n} {a[0]:.6g}..{a[-1]:.6g} m"
            for n, a in (("x", self.x), ("y", self.y), ("z", self.z))
        )
        return f"{self.label}: {shape} grid ({rng}), {when}, |v| <= {self._speed_bound:.3g} m/s"
