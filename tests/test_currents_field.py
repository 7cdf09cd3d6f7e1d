"""NetCDF current fields: axes, names, NED mapping, exact interpolation and every error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from uuv_mujoco.currents import CurrentError, GriddedCurrent, build_current

xr = pytest.importorskip("xarray")
pytest.importorskip("netCDF4")

R = 6_371_000.0
WS_MIN, WS_MAX = np.array([0.0, -20.0, 0.0]), np.array([100.0, 20.0, 40.0])
T0 = np.datetime64("2024-05-01T00:00:00", "ns")
P0 = np.array([50.0, 5.0, 10.0])


def _uvw(t, x, y, z):
    """(east u, north v, up w): linear in each of t, x, y, z (with an x*y term)."""
    u = 0.1 + 2e-3 * x - 3e-3 * y + 1e-2 * z + 1e-5 * t + 1e-5 * x * y
    v = -0.2 + 1e-3 * x + 4e-3 * y - 5e-3 * z - 2e-5 * t
    w = 0.01 + 1e-4 * x + 2e-4 * y - 3e-4 * z + 1e-6 * t
    return u, v, w


def _ned(t: float, p) -> np.ndarray:
    u, v, w = _uvw(t, *p)
    return np.array([v, u, -w])


def _points(n: int = 25, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(WS_MIN, WS_MAX, size=(n, 3))


def _field_ds(dims, coords, ned_axes, names=("u", "v", "w")) -> xr.Dataset:
    """A dataset over ``dims`` following _uvw of ``ned_axes`` (NED metres, time in seconds)."""
    at = dict(zip(dims, np.meshgrid(*[ned_axes[d] for d in dims], indexing="ij"), strict=True))
    comps = _uvw(at["time"], at[_role(dims, "x")], at[_role(dims, "y")], at[_role(dims, "z")])
    data = {n: (dims, c, {"units": "m/s"}) for n, c in zip(names, comps, strict=False) if n}
    return xr.Dataset(data, coords=coords)


def _role(dims, role):
    names = {"x": ("x", "north", "lat", "latitude"), "y": ("y", "east", "lon", "longitude"),
             "z": ("depth", "z")}  # fmt: skip
    return next(d for d in dims if d in names[role])


def _build(path: Path, **table) -> object:
    cfg = {"model": "field", "file": path.name, **table}
    return build_current(cfg, path.parent, WS_MIN, WS_MAX, seed=0)


def _error(path: Path, ws_max=WS_MAX, **table) -> CurrentError:
    with pytest.raises(CurrentError) as info:
        build_current({"model": "field", "file": path.name, **table}, path.parent, WS_MIN,
                      ws_max, seed=0)  # fmt: skip
    assert "\n" not in str(info.value)
    return info.value


# ---- metric axes ---------------------------------------------------------------------------
def _metric(tmp_path: Path, name: str = "local.nc") -> Path:
    axes = {
        "time": np.array([0.0, 600.0, 1800.0]),  # seconds
        "depth": np.array([0.0, 5.0, 15.0, 40.0, 60.0]),  # non-uniform levels
        "y": np.array([25.0, 0.0, -10.0, -30.0]),  # decreasing: sorted on reading
        "x": np.array([0.0, 30.0, 60.0, 100.0, 120.0]),
    }
    dims = ("time", "depth", "y", "x")  # not NED order
    ds = _field_ds(dims, {d: axes[d] for d in dims}, axes)
    ds.to_netcdf(tmp_path / name)
    return tmp_path / name


def test_metric_field_reproduces_a_linear_field_exactly(tmp_path: Path) -> None:
    m = _build(_metric(tmp_path))
    assert isinstance(m, GriddedCurrent) and not m.steady
    rng = np.random.default_rng(1)
    for p in _points():
        t = float(rng.uniform(0.0, 1800.0))
        np.testing.assert_allclose(m.velocity(t, p), _ned(t, p), rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.velocity(600.0, [30.0, 0.0, 5.0]), _ned(600.0, [30, 0, 5]))
    # Times outside the file hold its first / last sample.
    np.testing.assert_allclose(m.velocity(5000.0, P0), _ned(1800.0, P0), atol=1e-12)
    assert m.max_speed_bound() >= max(np.linalg.norm(m.velocity(0.0, p)) for p in _points())


def test_ned_mapping_signs_u_east_v_north_w_up(tmp_path: Path) -> None:
    ds = xr.Dataset(
        {n: (("depth", "north", "east"), np.full((2, 2, 2), val))
         for n, val in (("u", 0.3), ("v", 0.2), ("w", 0.1))},
        coords={"depth": [0.0, 50.0], "north": [-1.0, 200.0], "east": [-50.0, 50.0]},
    )  # fmt: skip
    ds.to_netcdf(tmp_path / "signs.nc")
    m = _build(tmp_path / "signs.nc")
    np.testing.assert_allclose(m.velocity(0.0, P0), [0.2, 0.3, -0.1])  # (v, u, -w)
    assert m.steady


def test_z_axis_positive_up_is_flipped_and_w_is_optional(tmp_path: Path) -> None:
    z = xr.DataArray([0.0, -20.0, -50.0], dims="z", attrs={"positive": "up"})
    ds = xr.Dataset(
        {"eu": (("z", "x", "y"), np.ones((3, 2, 2)) * np.array([1.0, 2.0, 3.0])[:, None, None]),
         "nv": (("z", "x", "y"), np.zeros((3, 2, 2)))},
        coords={"z": z, "x": [0.0, 100.0], "y": [-20.0, 20.0]},
    )  # fmt: skip
    ds.to_netcdf(tmp_path / "up.nc")
    m = _build(tmp_path / "up.nc", variables={"east": "eu", "north": "nv"})
    np.testing.assert_allclose(m.velocity(0.0, [0, 0, 10.0]), [0.0, 1.5, 0.0])  # depth 10 m


# ---- geographic axes -----------------------------------------------------------------------
LAT0, LON0 = 40.0, -70.0


def _geo(tmp_path: Path, names, lat="lat", lon="lon", w=True, lon360=True) -> Path:
    lats = LAT0 + np.linspace(-3e-4, 1.2e-3, 6)[::-1]  # decreasing, as some products
    lons = LON0 + np.linspace(-4e-4, 4e-4, 5)
    if lon360:
        lons = lons % 360.0  # HYCOM-style 0..360
    dlon = (lons - LON0 + 180.0) % 360.0 - 180.0
    ned = {
        lat: R * np.radians(lats - LAT0),
        lon: R * math.cos(math.radians(LAT0)) * np.radians(dlon),
        "depth": np.array([0.0, 10.0, 30.0, 50.0]),
    }
    hours = np.array([0, 3, 6])
    times = T0 + hours.astype("timedelta64[h]")
    dims = ("time", "depth", lat, lon)
    coords = {"time": times, "depth": ned["depth"], lat: lats, lon: lons}
    ds = _field_ds(dims, coords, {**ned, "time": hours * 3600.0}, names if w else names[:2])
    path = tmp_path / f"{names[0]}.nc"
    ds.to_netcdf(path)
    return path


@pytest.mark.parametrize(
    ("names", "lat", "lon"),
    [(("water_u", "water_v", "water_w"), "lat", "lon"), (("uo", "vo", "wo"), "latitude",
                                                          "longitude")],
    ids=["hycom", "copernicus"],
)  # fmt: skip
def test_geographic_field_maps_lat_lon_to_ned_and_interpolates_exactly(
    tmp_path: Path, names, lat, lon
) -> None:
    path = _geo(tmp_path, names, lat, lon)
    m = _build(path, origin=[LAT0, LON0])
    assert names[0] in m.describe()
    rng = np.random.default_rng(2)
    for p in _points():
        t = float(rng.uniform(0.0, 6 * 3600.0))
        np.testing.assert_allclose(m.velocity(t, p), _ned(t, p), rtol=0, atol=1e-12)
    # Simulation t = 0 at a given start time (a string or a TOML datetime).
    for start in ("2024-05-01T03:00:00", T0.astype("datetime64[s]").item().replace(hour=3)):
        shifted = _build(path, origin=[LAT0, LON0], start_time=start)
        np.testing.assert_allclose(shifted.velocity(600.0, P0), _ned(3 * 3600 + 600.0, P0))


def test_copernicus_without_wo_has_no_vertical_current(tmp_path: Path) -> None:
    path = _geo(tmp_path, ("uo", "vo", "wo"), "latitude", "longitude", w=False, lon360=False)
    m = _build(path, origin=[LAT0, LON0])
    assert m.velocity(0.0, P0)[2] == 0.0
    np.testing.assert_allclose(m.velocity(0.0, P0)[:2], _ned(0.0, P0)[:2], atol=1e-12)


# ---- coverage and errors -------------------------------------------------------------------
def test_coverage_error_names_the_axis_and_ranges_unless_clamped(tmp_path: Path) -> None:
    path = _metric(tmp_path)
    wide = np.array([150.0, 20.0, 40.0])
    err = _error(path, ws_max=wide)
    assert err.loc == "current.file"
    assert "does not cover the workspace along north (x): field 0..120 m, workspace 0..150 m" in (
        err.message
    )
    m = build_current({"model": "field", "file": path.name, "extrapolate": "clamp"},
                      tmp_path, WS_MIN, wide, seed=0)  # fmt: skip
    np.testing.assert_allclose(m.velocity(0.0, [150.0, 5, 10]), _ned(0.0, [120.0, 5, 10]))
    geo = _geo(tmp_path, ("uo", "vo", "wo"), "latitude", "longitude")
    err = _error(geo, ws_max=np.array([100.0, 50.0, 40.0]), origin=[LAT0, LON0])
    assert "along east (y): field -34.0721..34.0721 m (longitude 289.9996..290.0004 deg)" in (
        err.message
    )


def _copy_with(path: Path, out: Path, edit) -> Path:
    with xr.open_dataset(path) as ds:
        new = edit(ds.load())
    new.to_netcdf(out)
    return out


def test_nans_inside_the_workspace_are_an_error_and_outside_are_ignored(tmp_path: Path) -> None:
    path = _metric(tmp_path)

    def nan_at(depth_index: int):
        def edit(ds):
            ds["u"][1, depth_index, 2, 1] = np.nan
            ds["v"][1, depth_index, 2, 1] = np.nan
            return ds

        return edit

    inside = _copy_with(path, tmp_path / "nan_in.nc", nan_at(2))  # depth 15 m
    err = _error(inside)
    assert err.loc == "current.file"
    assert err.message.startswith(
        "NaN values inside the workspace region: 1 in 'u', 1 in 'v'; first at time 600.0, "
        "x 30.0, y -10.0, depth 15.0"
    ), err.message
    below = _copy_with(path, tmp_path / "nan_below.nc", nan_at(4))  # 60 m, below the 40 m seabed
    assert isinstance(_build(below), GriddedCurrent)


@pytest.mark.parametrize(
    ("edit", "table", "loc", "message"),
    [
        (lambda ds: ds.rename({"u": "temp", "v": "salinity", "w": "w_x"}), {}, "current.file",
         "no current variables in bad.nc: found ['salinity', 'temp', 'w_x']; expected "
         "water_u/water_v[/water_w], uo/vo[/wo], u/v[/w]"),
        (lambda ds: ds, {"variables": {"east": "u", "north": "vv"}}, "current.variables.north",
         "no variable 'vv' in bad.nc; found: ['u', 'v', 'w']"),
        (lambda ds: ds.isel(depth=0), {}, "current.file",
         "wrong dimensions ('time', 'y', 'x') of 'u'; expected depth|z with x|north"),
        (lambda ds: ds.expand_dims(member=2), {}, "current.file",
         "unexpected dimension 'member' (size 2) of 'u'"),
        (lambda ds: ds, {"origin": [40.0, -70.0]}, "current.origin",
         "only for lat/lon axes; bad.nc has metric x/y axes"),
        (lambda ds: ds, {"start_time": "2024-01-01T00:00:00"}, "current.start_time",
         "the file's times are seconds: give a number of seconds"),
        (lambda ds: ds, {"start_time": 5000.0}, "current.start_time",
         "t = 0 is outside the file's times (-5000..-3200 s from it;"),
        (lambda ds: ds.drop_vars("x"), {}, "current.file",
         "dimension 'x' has no coordinate values"),
        (lambda ds: ds.assign_coords(x=[0.0, 30.0, 30.0, 100.0, 120.0]), {}, "current.file",
         "axis 'x' has repeated values"),
        (lambda ds: ds.assign(u=ds["u"].where(ds["u"] > 1e9, 1e20)), {}, "current.file",
         "speeds up to 1e+20 m/s inside the workspace region, beyond the 10 m/s bound"),
    ],
    ids=["no-vars", "named-var", "no-depth", "extra-dim", "origin", "start-kind", "start-out",
         "no-coord", "repeated", "fill-value"],
)  # fmt: skip
def test_bad_files_give_one_line_errors(tmp_path: Path, edit, table, loc, message) -> None:
    path = _copy_with(_metric(tmp_path), tmp_path / "bad.nc", edit)
    err = _error(path, **table)
    assert err.loc == loc, err
    assert message in err.message, err


def test_lat_lon_file_needs_an_origin(tmp_path: Path) -> None:
    err = _error(_geo(tmp_path, ("uo", "vo", "wo"), "latitude", "longitude"))
    assert (err.loc, err.message) == (
        "current.origin", "uo.nc has lat/lon axes: give origin = [lat0, lon0]"
    )  # fmt: skip


def test_missing_and_unreadable_files(tmp_path: Path) -> None:
    err = _error(tmp_path / "none.nc")
    assert err.loc == "current.file" and err.message == f"file not found: {tmp_path / 'none.nc'}"
    (tmp_path / "text.nc").write_text("not a netcdf file\n")
    err = _error(tmp_path / "text.nc")
    assert err.loc == "current.file"
    assert err.message.startswith(f"cannot read {tmp_path / 'text.nc'} as NetCDF: ")


def test_gridded_current_checks_its_arrays() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        GriddedCurrent([0.0, 0.0], [0.0, 1.0], [0.0, 1.0], np.zeros((2, 2, 2, 3)))
    with pytest.raises(ValueError, match="does not match the axes"):
        GriddedCurrent([0.0, 1.0], [0.0, 1.0], [0.0, 1.0], np.zeros((2, 2, 3, 3)))
    # A single depth level: uniform in depth.
    m = GriddedCurrent([0.0, 1.0], [0.0, 1.0], [5.0], np.ones((2, 2, 1, 3)))
    np.testing.assert_allclose(m.velocity(0.0, [0.5, 0.5, 30.0]), [1.0, 1.0, 1.0])
