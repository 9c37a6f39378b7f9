"""Tests of lavahazard.export: north-up, georeferenced rasters read back by GDAL (rasterio)."""

import numpy as np
import pytest

from lavahazard.errors import MissingDependencyError, OutputError
from lavahazard.export import NODATA, ExportError, export_raster
from lavahazard.io import open_result, write_netcdf
from lavahazard.maps import build_dataset

rasterio = pytest.importorskip("rasterio")

# 6 columns x 4 rows of nodes, 20 m apart, in UTM 40S; row 0 is the south row
X = 368_000.0 + 20.0 * np.arange(6)
Y = 7_646_000.0 + 20.0 * np.arange(4)


def result(tmp_path, *, x=X, y=Y, crs="EPSG:32740"):
    rng = np.random.default_rng(3)
    thick = rng.random((y.size, x.size)) * 5.0
    thick[0, 0] = 42.0  # the south-west node: last row, first column of a north-up raster
    thick[2, 3] = np.nan  # no lava there
    snaps = np.stack([thick * 0.25, thick * 0.5, thick])
    q = np.stack([thick * 0.1, thick * 0.9])
    ds = build_dataset(
        x=x,
        y=y,
        time=[600.0, 1200.0, 1800.0],
        coords={"quantile": [0.1, 0.9]},
        crs=crs,
        data_vars={
            "max_lava_thickness": thick,
            "lava_thickness_snapshots": snaps,
            "max_thickness_quantile": (("quantile", "y", "x"), q),
        },
    )
    return open_result(write_netcdf(ds, tmp_path / "result.nc"))


def read_back(path):
    with rasterio.open(path) as src:
        return src.read(1, masked=True), src.transform, src.crs, src.nodata, src.xy(0, 0)


def expected_north_up(values):
    v = np.asarray(values, dtype=np.float32)[::-1]
    return np.ma.masked_invalid(v)


@pytest.mark.parametrize("suffix", [".tif", ".asc"])
def test_map_reads_back_north_up_with_crs_and_nodata(tmp_path, suffix):
    ds = result(tmp_path)
    out = export_raster(ds, "max_lava_thickness", tmp_path / f"thickness{suffix}")
    band, transform, crs, nodata, first_centre = read_back(out)
    assert crs.to_epsg() == 32740
    assert nodata == NODATA
    # north-up: x to the east, y to the south, the corner half a cell beyond the end nodes
    assert tuple(transform)[:6] == pytest.approx((20.0, 0.0, X[0] - 10.0, 0.0, -20.0, Y[-1] + 10.0))
    assert first_centre == pytest.approx((X[0], Y[-1]))  # the north-west node
    np.testing.assert_array_equal(band.mask, expected_north_up(ds["max_lava_thickness"]).mask)
    np.testing.assert_array_equal(
        band.filled(0), expected_north_up(ds["max_lava_thickness"]).filled(0)
    )
    assert band[-1, 0] == 42.0  # the south-west node is the last row's first pixel
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["result.nc", f"thickness{suffix}"] + (["thickness.prj"] if suffix == ".asc" else [])
    )


def test_snapshot_time_and_quantile_are_selected(tmp_path):
    ds = result(tmp_path)
    out = export_raster(ds, "lava_thickness_snapshots", tmp_path / "t.tif", time=1150.0)
    band, *_ = read_back(out)
    expected = expected_north_up(ds["lava_thickness_snapshots"].values[1])  # 1200 s is nearest
    np.testing.assert_array_equal(band.filled(0), expected.filled(0))
    out = export_raster(ds, "lava_thickness_snapshots", tmp_path / "last.tif")
    np.testing.assert_array_equal(
        read_back(out)[0].filled(0), expected_north_up(ds["lava_thickness_snapshots"][-1]).filled(0)
    )
    out = export_raster(ds, "max_thickness_quantile", tmp_path / "q.asc", at={"quantile": 0.9})
    np.testing.assert_array_equal(
        read_back(out)[0].filled(0), expected_north_up(ds["max_thickness_quantile"][1]).filled(0)
    )
    with pytest.raises(ExportError, match="one map per quantile.*--at quantile=VALUE"):
        export_raster(ds, "max_thickness_quantile", tmp_path / "q.tif")


def test_geotiff_carries_units_and_is_float32(tmp_path):
    out = export_raster(result(tmp_path), "max_lava_thickness", tmp_path / "m.tif")
    with rasterio.open(out) as src:
        assert src.dtypes == ("float32",)
        assert src.tags(1)["units"] == "m"
        assert src.descriptions == ("max_lava_thickness",)


def test_result_without_crs_is_written_without_one(tmp_path):
    ds = result(tmp_path, crs=None)
    out = export_raster(ds, "max_lava_thickness", tmp_path / "m.asc")
    _, transform, crs, *_ = read_back(out)
    assert crs is None and transform.a == 20.0
    assert not (tmp_path / "m.prj").exists()


def test_errors_name_the_variable_file_and_choice(tmp_path):
    ds = result(tmp_path)
    with pytest.raises(
        ExportError, match="'max_thick' is not in the result; did you mean 'max_lava_thickness'"
    ):
        export_raster(ds, "max_thick", tmp_path / "m.tif")
    with pytest.raises(ExportError, match="m.png.*\\.tif, \\.tiff, \\.asc"):
        export_raster(ds, "max_lava_thickness", tmp_path / "m.png")
    with pytest.raises(ExportError, match="no dimension 'time'"):
        export_raster(ds, "max_lava_thickness", tmp_path / "m.tif", time=60.0)
    rect = result(tmp_path, y=Y[0] + 10.0 * np.arange(4))
    with pytest.raises(ExportError, match="square cells.*dx=20 m, dy=10 m"):
        export_raster(rect, "max_lava_thickness", tmp_path / "r.asc")
    band, transform, *_ = read_back(export_raster(rect, "max_lava_thickness", tmp_path / "r.tif"))
    assert (transform.a, transform.e) == (20.0, -10.0)
    (tmp_path / "maps.tif").mkdir()
    with pytest.raises(OutputError, match="maps.tif is a directory"):
        export_raster(ds, "max_lava_thickness", tmp_path / "maps.tif")


def test_geotiff_without_rasterio_names_the_extra(tmp_path, monkeypatch):
    import sys

    ds = result(tmp_path)
    monkeypatch.setitem(sys.modules, "rasterio", None)
    with pytest.raises(
        MissingDependencyError, match=r"m.tif needs rasterio.*pip install '\.\[geo\]'"
    ):
        export_raster(ds, "max_lava_thickness", tmp_path / "m.tif")
    assert not (tmp_path / "m.tif").exists()
    export_raster(ds, "max_lava_thickness", tmp_path / "m.asc")  # ESRI ASCII needs no extra
