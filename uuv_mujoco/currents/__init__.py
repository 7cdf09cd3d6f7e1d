"""Ocean-current models: the water velocity in NED (m/s) at a time and a NED position.

Plain numpy (xarray/netCDF4 only to read a NetCDF field, imported when one is read); this
package imports nothing else of uuv_mujoco. Models:

* ``ConstantCurrent``: a fixed ``velocity_ned``;
* ``GaussMarkovCurrent``: Fossen's Gauss-Markov speed and directions (exact OU steps);
* ``ProfileCurrent``: a power-law or linear depth profile in a fixed direction;
* ``GriddedCurrent``: a field on a NED grid, trilinear in space and linear in time, read
  from HYCOM / Copernicus / local NetCDF files by ``netcdf.load_field``.

``config.build_current`` makes one from the scenario's ``[current]`` table.
"""

from __future__ import annotations

from .base import CurrentError, CurrentModel
from .config import CurrentFile, build_current, parse_current
from .constant import ConstantCurrent
from .field import GriddedCurrent
from .gauss_markov import GaussMarkovCurrent, GaussMarkovParams
from .profile import ProfileCurrent

__all__ = [
    "ConstantCurrent",
    "CurrentError",
    "CurrentFile",
    "CurrentModel",
    "GaussMarkovCurrent",
    "GaussMarkovParams",
    "GriddedCurrent",
    "ProfileCurrent",
    "build_current",
    "parse_current",
]
