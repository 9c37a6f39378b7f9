"""Tests of lavahazard.io: exact NetCDF round trip, atomic writes, output-path checks."""

import os

import netCDF4
import numpy as np
import pytest
import xarray as xr
from xarray.backends import netCDF4_ as xr_netcdf4

from lavahazard.errors import OutputError
from lavahazard.fields import SINGLE_PRECISION
from lavahazard.io import check_output_path, open_result, write_netcdf
from lavahazard.maps import build_dataset

X = np.arange(5) * 20.0 + 368_000.0
Y = np.arange(4) * 20.0 + 7_646_000.0


def result_dataset(crs="EPSG:32740"):
    rng = np.random.default_rng(0)
    thick = rng.random((Y.size, X.size))
    thick[0, :2] = np.nan
    arrival = np.where(thick > 0.5, thick * 3600.0, np.nan)
    snaps = np.stack([thick * 0.5, thick])
    return build_dataset(
        x=X,
        y=Y,
        time=[600.0, 1200.0],
        crs=crs,
        data_vars={
            "topographic__elevation": 1000.0 + rng.random((Y.size, X.size)),
            "max_lava_thickness": thick,
            "arrival_time": arrival,
            "lava_thickness_snapshots": snaps,
            "vent_x": ("vent", [368_010.0, 368_030.0]),
            "vent_y": ("vent", [7_646_010.0, 7_646_010.0]),
        },
        scenario_text='[run]\nname = "Piton — test"\n[output]\nsnapshot_times = [600, 1200]\n',
        attrs={
            "wall_time_s": 1.25,
            "n_steps": 321,
            "particle_steps": 98765,
            "emitted_volume_m3": 1.0e4,
            "active_volume_m3": 9.9e3,
            "outflow_volume_m3": 0.0,
            "volume_error": 1.0e-3,
            "restarted": False,
            "unused": None,
        },
    )


def as_stored(ds):
    """``ds`` with the variables the files hold in single precision cast to float32."""
    out = ds.copy()
    for name in ds.data_vars:
        if name in SINGLE_PRECISION:
            out[name] = ds[name].astype(np.float32, keep_attrs=True)
    return out


def test_round_trip_is_exact_at_the_stored_precision(tmp_path):
    ds = result_dataset()
    path = write_netcdf(ds, tmp_path / "run.nc")
    assert path == tmp_path / "run.nc"
    with xr.open_dataset(path) as back:
        back.load()
        xr.testing.assert_identical(back, as_stored(ds))
    assert np.isnan(back["max_lava_thickness"].values[0, 0])
    assert back.attrs["restarted"] == 0
    assert back["spatial_ref"].attrs["crs_wkt"] == ds["spatial_ref"].attrs["crs_wkt"]
    # float64 where the digits matter: coordinates and vent positions
    for name in ("x", "y", "time", "vent_x", "vent_y"):
        assert back[name].dtype == np.float64, name
        np.testing.assert_array_equal(back[name].values, ds[name].values)
    # the maps to float32's resolution
    np.testing.assert_allclose(
        back["arrival_time"].values, ds["arrival_time"].values, rtol=2**-24, equal_nan=True
    )


def test_round_trip_without_crs_and_time(tmp_path):
    ds = build_dataset(x=X, y=Y, data_vars={"max_lava_thickness": np.zeros((Y.size, X.size))})
    write_netcdf(ds, tmp_path / "plain.nc")
    xr.testing.assert_identical(open_result(tmp_path / "plain.nc"), as_stored(ds))


def test_file_layout_follows_cf(tmp_path):
    path = write_netcdf(result_dataset(), tmp_path / "run.nc")
    with netCDF4.Dataset(path) as nc:
        for c in ("x", "y", "time"):
            assert "_FillValue" not in nc[c].ncattrs()
        v = nc["max_lava_thickness"]
        assert v.dtype == np.float32
        assert np.isnan(v.getncattr("_FillValue"))
        assert nc["topographic__elevation"].dtype == np.float32
        assert nc["vent_x"].dtype == np.float64 and nc["x"].dtype == np.float64
        assert v.filters()["shuffle"]
        assert v.filters()["zlib"] and v.filters()["complevel"] == 4
        assert v.getncattr("grid_mapping") == "spatial_ref"
        assert nc["spatial_ref"].dimensions == ()
        assert nc.getncattr("Conventions") == "CF-1.11"
        assert nc.data_model == "NETCDF4"


def test_gdal_reads_the_crs(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    path = write_netcdf(result_dataset(), tmp_path / "run.nc")
    with rasterio.open(f"netcdf:{path}:max_lava_thickness") as src:
        assert src.crs.to_epsg() == 32740
        # the north row comes first in GDAL: its centre is the largest y
        assert src.xy(0, 0) == pytest.approx((X[0], Y[-1]))


def test_rewriting_an_opened_result_is_exact(tmp_path):
    ds = result_dataset()
    write_netcdf(ds, tmp_path / "a.nc")
    again = open_result(tmp_path / "a.nc")
    write_netcdf(again, tmp_path / "a.nc")  # overwrite the file it came from
    xr.testing.assert_identical(open_result(tmp_path / "a.nc"), as_stored(ds))


def test_open_result_loads_and_closes(tmp_path):
    path = write_netcdf(result_dataset(), tmp_path / "run.nc")
    ds = open_result(path)
    path.unlink()
    assert ds["max_lava_thickness"].shape == (Y.size, X.size)
    assert float(ds["vent_x"][1]) == 368_030.0
    fd_dir = "/proc/self/fd"
    if os.path.isdir(fd_dir):
        targets = {os.path.realpath(os.path.join(fd_dir, f)) for f in os.listdir(fd_dir)}
        assert str(path) not in targets


def test_open_result_errors(tmp_path):
    with pytest.raises(OutputError, match="nothere.nc.*does not exist"):
        open_result(tmp_path / "nothere.nc")
    text = tmp_path / "notes.nc"
    text.write_text("not a netCDF file\n")
    with pytest.raises(OutputError, match="notes.nc.*NetCDF"):
        open_result(text)


def _previous_file(tmp_path):
    path = tmp_path / "run.nc"
    write_netcdf(build_dataset(x=X, y=Y, data_vars={"lava_thickness": np.ones((4, 5))}), path)
    return path, path.read_bytes()


def test_interrupted_write_keeps_the_previous_file(tmp_path, monkeypatch):
    path, before = _previous_file(tmp_path)
    calls = []
    real_setitem = xr_netcdf4.NetCDF4ArrayWrapper.__setitem__

    def interrupt_on_second_variable(self, key, value):
        calls.append(self.variable_name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_setitem(self, key, value)

    monkeypatch.setattr(xr_netcdf4.NetCDF4ArrayWrapper, "__setitem__", interrupt_on_second_variable)
    with pytest.raises(KeyboardInterrupt):
        write_netcdf(result_dataset(), path)
    assert len(calls) == 2  # the write really stopped half way
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]
    monkeypatch.undo()
    np.testing.assert_array_equal(open_result(path)["lava_thickness"].values, np.ones((4, 5)))


def test_failing_encoding_keeps_the_previous_file(tmp_path):
    path, before = _previous_file(tmp_path)
    bad = result_dataset()
    bad["unstorable"] = ("vent", np.array([{"a": 1}, {"b": 2}], dtype=object))
    with pytest.raises((TypeError, ValueError)):
        write_netcdf(bad, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]


def test_os_error_during_replace_is_an_output_error(tmp_path, monkeypatch):
    path, before = _previous_file(tmp_path)

    def no_space(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", no_space)
    with pytest.raises(OutputError, match="run.nc.*No space left"):
        write_netcdf(result_dataset(), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]


def test_write_creates_missing_folders(tmp_path):
    path = write_netcdf(result_dataset(), tmp_path / "results" / "2024" / "run.nc")
    assert path.is_file()


def test_write_needs_a_dataset(tmp_path):
    with pytest.raises(TypeError, match="DataArray"):
        write_netcdf(result_dataset()["max_lava_thickness"], tmp_path / "x.nc")


def test_check_output_path_accepts_and_leaves_nothing(tmp_path):
    out = check_output_path(tmp_path / "out.nc")
    assert out == tmp_path / "out.nc" and out.is_absolute()
    assert list(tmp_path.iterdir()) == []


def test_check_output_path_relative_and_existing_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "old.nc").write_bytes(b"old")
    assert check_output_path("old.nc") == tmp_path / "old.nc"
    assert (tmp_path / "old.nc").read_bytes() == b"old"


def test_check_output_path_creates_parents(tmp_path):
    out = check_output_path(tmp_path / "a" / "b" / "out.nc")
    assert (tmp_path / "a" / "b").is_dir()
    assert list((tmp_path / "a" / "b").iterdir()) == []
    assert out.name == "out.nc"


def test_check_output_path_missing_parent_when_not_creating(tmp_path):
    with pytest.raises(OutputError, match=r"missing.*does not exist"):
        check_output_path(tmp_path / "missing" / "out.nc", create_parents=False)
    assert not (tmp_path / "missing").exists()


def test_check_output_path_parent_is_a_file(tmp_path):
    blocker = tmp_path / "results"
    blocker.write_text("I am a file")
    with pytest.raises(OutputError, match=r"results.*not a directory"):
        check_output_path(blocker / "out.nc")
    with pytest.raises(OutputError, match=r"results.*cannot be created"):
        check_output_path(blocker / "deeper" / "out.nc")


def test_check_output_path_is_a_directory(tmp_path):
    with pytest.raises(OutputError, match="is a directory"):
        check_output_path(tmp_path)


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0,
    reason="root ignores directory permissions",
)
def test_check_output_path_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(OutputError, match="no file can be created"):
            check_output_path(ro / "out.nc")
    finally:
        ro.chmod(0o700)


# --------------------------------------------------------------------------------------
# Results that independent readers place on the map: GDAL (rasterio) and cf-xarray
# --------------------------------------------------------------------------------------

PLANE = """\
[run]
duration = 60.0
output_times = [30.0, 60.0]

[terrain]
kind = "plane"
shape = [41, 41]
spacing = 10.0
slope_deg = 5.0
aspect_deg = 90.0
crs = "EPSG:32740"

[lava]
viscosity = 1.0e3

[[vents]]
x = 120.0
y = 200.0
radius = 10.0
effusion_rate = 3.0

[numerics]
particle_spacing = 5.0

[ensemble]
members = 3
seed = 1

[ensemble.sample]
"vents.effusion_rate" = { dist = "uniform", low = 2.0, high = 4.0 }

[ensemble.output]
arrival_horizons = [30.0, 60.0]
"""


def assert_placed_by_gdal_and_cf(path, variables, *, has_time):
    """GDAL and cf-xarray, reading the file on their own, find its CRS, axes and values."""
    rasterio = pytest.importorskip("rasterio")
    pytest.importorskip("cf_xarray")
    pyproj = pytest.importorskip("pyproj")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # xarray opens the file without a warning
        ds = xr.open_dataset(path).load()
    x, y = ds["x"].values, ds["y"].values
    dx = float(x[1] - x[0])
    for name in variables:
        with rasterio.open(f"netcdf:{path}:{name}") as src:
            assert src.crs is not None and src.crs.to_epsg() == 32740, name
            t = src.transform
            # north-up: no rotation, the first row is the north row, pixels 10 m square
            assert (t.a, t.b, t.d, t.e) == pytest.approx((dx, 0.0, 0.0, -dx)), name
            assert (t.c, t.f) == pytest.approx((x[0] - dx / 2, y[-1] + dx / 2)), name
            band = src.read(src.count).astype(np.float64)
        expected = ds[name].values
        expected = expected[-1] if expected.ndim == 3 else expected
        np.testing.assert_array_equal(band, np.flipud(expected), err_msg=name)
    axes = {"X": ["x"], "Y": ["y"], **({"T": ["time"]} if has_time else {})}
    assert {k: v for k, v in ds.cf.axes.items() if k in "XYT"} == axes
    assert ds.cf.grid_mapping_names == {"transverse_mercator": ["spatial_ref"]}
    gm = ds["spatial_ref"].attrs
    assert pyproj.CRS.from_wkt(gm["crs_wkt"]).to_epsg() == 32740
    for name in variables:
        assert ds[name].attrs["grid_mapping"] == "spatial_ref"


def test_a_simulation_result_is_placed_by_gdal_and_cf_xarray(tmp_path):
    from lavahazard.scenario import Scenario
    from lavahazard.simulation import simulate

    (tmp_path / "plane.toml").write_text(PLANE)
    scenario = Scenario.from_toml(tmp_path / "plane.toml")
    path = write_netcdf(simulate(scenario), tmp_path / "run.nc")
    assert_placed_by_gdal_and_cf(
        path, ["max_lava_thickness", "arrival_time", "lava_thickness_snapshots"], has_time=True
    )


def test_an_ensemble_result_is_placed_by_gdal_and_cf_xarray(tmp_path):
    from lavahazard.ensemble import load_scenario, run_ensemble

    (tmp_path / "plane.toml").write_text(PLANE)
    ds = run_ensemble(load_scenario(tmp_path / "plane.toml"), workers=1)
    path = write_netcdf(ds, tmp_path / "hazard.nc")
    assert_placed_by_gdal_and_cf(
        path, ["inundation_probability", "mean_thickness", "vent_density"], has_time=False
    )
