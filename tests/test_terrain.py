"""Tests of lavahazard.terrain: DEM readers, the writer, synthetic terrains, load_terrain.

Every expected value is written down independently of the code under test: hand-written
files with known corner values, slopes from tan(), positions from the header arithmetic.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from lavahazard import terrain
from lavahazard.errors import LavaHazardWarning, MissingDependencyError, TerrainError
from lavahazard.terrain import (
    SYNTHETIC_TERRAINS,
    bowl,
    channel,
    cone,
    flat,
    load_terrain,
    plane,
    read_dem,
    read_esri_ascii,
    read_netcdf_dem,
    step,
    terrain_arrays,
    write_esri_ascii,
)

ROOT = Path(__file__).resolve().parents[1]
REAL_DEM = ROOT.parent / "shared" / "data" / "piton_de_la_fournaise" / "srtm_48_17_utm.asc"
UTM40S_WKT = (
    'PROJCS["WGS_1984_UTM_Zone_40S",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",'
    'SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],'
    'UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
    'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",10000000.0],'
    'PARAMETER["Central_Meridian",57.0],PARAMETER["Scale_Factor",0.9996],'
    'PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]'
)

# 3 rows x 4 columns, first line = north row. The north-west value is 1, the south-east 12,
# and -9999 sits in the middle row, third column.
SMALL_ASC = """\
ncols 4
nrows 3
xllcorner 100.0
yllcorner 200.0
cellsize 10.0
NODATA_value -9999
1 2 3 4
5 6 -9999 8
9 10 11 12
"""


def z_of(grid):
    return np.asarray(grid.at_node["topographic__elevation"]).reshape(grid.shape)


def closed_of(grid):
    return (grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(grid.shape)


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


# --------------------------------------------------------------------------- ESRI ASCII


def test_esri_ascii_orientation_coordinates_and_nodata(tmp_path):
    grid, crs = read_esri_ascii(write(tmp_path, "small.asc", SMALL_ASC))
    assert crs is None
    assert grid.shape == (3, 4)
    assert grid.dx == grid.dy == 10.0
    # xllcorner is the corner of the lower-left cell: node (0, 0) is half a cell inside.
    assert (grid.x_of_node[0], grid.y_of_node[0]) == (105.0, 205.0)
    z = z_of(grid)
    # Landlab row 2 is the north row, i.e. the first line of the file.
    assert z[2, 0] == 1.0  # north-west
    nw = 2 * 4 + 0
    assert (grid.x_of_node[nw], grid.y_of_node[nw]) == (105.0, 225.0)
    assert z[0, 3] == 12.0  # south-east, node 3
    assert (grid.x_of_node[3], grid.y_of_node[3]) == (135.0, 205.0)
    np.testing.assert_array_equal(z[0], [9, 10, 11, 12])
    # The -9999 is in the middle row, third column: closed and NaN; nothing else is closed.
    expected_closed = np.zeros((3, 4), dtype=bool)
    expected_closed[1, 2] = True
    np.testing.assert_array_equal(closed_of(grid), expected_closed)
    assert np.isnan(z[1, 2])
    assert np.isfinite(z[~expected_closed]).all()


def test_esri_ascii_xllcenter_is_node_zero(tmp_path):
    text = SMALL_ASC.replace("xllcorner", "XLLCENTER").replace("yllcorner", "yllCenter")
    grid, _ = read_esri_ascii(write(tmp_path, "centre.asc", text))
    assert (grid.x_of_node[0], grid.y_of_node[0]) == (100.0, 200.0)


def test_esri_ascii_keys_case_insensitive_and_nodata_zero_honoured(tmp_path):
    text = "NCOLS 3\nNROWS 3\nXLLCORNER 0\nYLLCORNER 0\nCELLSIZE 2\nnodata_value 0.0\n"
    text += "0 0 5\n0 7 6\n1 2 3\n"
    grid, _ = read_esri_ascii(write(tmp_path, "sea.asc", text))
    # The zeros are at file (0, 0), (0, 1), (1, 0): Landlab rows 2, 2, 1.
    expected = np.zeros((3, 3), dtype=bool)
    expected[2, 0] = expected[2, 1] = expected[1, 0] = True
    np.testing.assert_array_equal(closed_of(grid), expected)
    assert np.isnan(z_of(grid)[expected]).all()


def test_esri_ascii_nodata_argument_overrides_header(tmp_path):
    path = write(tmp_path, "small.asc", SMALL_ASC)
    grid, _ = read_esri_ascii(path, nodata_value=12.0)
    closed = closed_of(grid)
    assert closed[0, 3]  # the 12
    assert not closed[1, 2]  # -9999 is now an ordinary (absurd) value
    assert z_of(grid)[1, 2] == -9999.0


def test_esri_ascii_reads_prj(tmp_path):
    path = write(tmp_path, "dem.asc", SMALL_ASC)
    write(tmp_path, "dem.prj", UTM40S_WKT + "\n")
    _, crs = read_dem(path)
    assert crs == UTM40S_WKT
    _, crs = read_dem(path, crs="EPSG:32740")
    assert crs == "EPSG:32740"


def test_esri_ascii_all_nodata(tmp_path):
    text = "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -32768\n"
    text += "-32768 -32768 -32768\n" * 3
    path = write(tmp_path, "sea.asc", text)
    with pytest.raises(TerrainError, match=r"every node of .*sea\.asc is nodata") as info:
        read_dem(path)
    assert "NODATA_value=-32768" in str(info.value)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (SMALL_ASC.replace("cellsize 10.0\n", ""), r"lacks cellsize"),
        (SMALL_ASC.replace("xllcorner 100.0\n", ""), r"lacks xllcorner\|xllcenter"),
        (SMALL_ASC.replace("ncols 4", "ncols four"), r"ncols must be an integer, got 'four'"),
        (SMALL_ASC.replace("cellsize 10.0", "cellsize -1"), r"cellsize must be > 0"),
        (SMALL_ASC.replace("ncols 4", "ncolumns 4"), r"unknown ESRI ASCII header key 'ncolumns'"),
        (SMALL_ASC.replace("9 10 11 12\n", "9 10 11\n"), r"3 x 4 = 12 values .*found 11"),
        (SMALL_ASC + "13\n", r"3 x 4 = 12 values .*found 13"),
        (SMALL_ASC.replace("5 6", "5 x6"), r"'x6' at body row 2, column 2"),
        (SMALL_ASC.replace("nrows 3", "nrows 2"), r"at least 3 rows"),
        (SMALL_ASC.replace("cellsize 10.0", "cellsize 10 10"), r"exactly one value"),
    ],
)
def test_esri_ascii_malformed(tmp_path, text, expected):
    path = write(tmp_path, "bad.asc", text)
    with pytest.raises(TerrainError, match=expected) as info:
        read_esri_ascii(path)
    assert "bad.asc" in str(info.value)


def test_write_round_trip_with_closed_nodes_and_prj(tmp_path):
    grid, _ = read_esri_ascii(write(tmp_path, "small.asc", SMALL_ASC))
    grid.at_node["topographic__elevation"][0] = 0.1 + 0.2  # a value with a long repr
    out = write_esri_ascii(grid, tmp_path / "out.asc", crs=UTM40S_WKT)
    assert out == tmp_path / "out.asc"
    text = out.read_text().splitlines()
    assert text[:6] == [
        "ncols 4",
        "nrows 3",
        "xllcorner 100.0",
        "yllcorner 200.0",
        "cellsize 10.0",
        "NODATA_value -9999.0",
    ]
    assert text[6].split() == ["1.0", "2.0", "3.0", "4.0"]  # north row first
    assert text[7].split()[2] == "-9999.0"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.asc", "out.prj", "small.asc"]
    back, crs = read_dem(out)
    assert crs == UTM40S_WKT
    assert back.shape == grid.shape
    np.testing.assert_array_equal(back.x_of_node, grid.x_of_node)
    np.testing.assert_array_equal(back.y_of_node, grid.y_of_node)
    np.testing.assert_array_equal(z_of(back), z_of(grid))  # NaN == NaN here, exact otherwise
    np.testing.assert_array_equal(closed_of(back), closed_of(grid))


def test_write_refuses_nodata_equal_to_open_value(tmp_path):
    grid = flat((3, 3), 1.0, elevation=-9999.0)
    with pytest.raises(TerrainError, match="nodata_value=-9999.0 equals"):
        write_esri_ascii(grid, tmp_path / "x.asc")
    assert list(tmp_path.iterdir()) == []


def test_synthetic_round_trip(tmp_path):
    grid = cone((31, 41), 7.5, seed=3)
    back, crs = read_dem(write_esri_ascii(grid, tmp_path / "cone.asc"))
    assert crs is None
    np.testing.assert_array_equal(z_of(back), z_of(grid))
    np.testing.assert_allclose(back.x_of_node, grid.x_of_node, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.y_of_node, grid.y_of_node, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------- read_dem


def test_read_dem_missing_file_and_unknown_suffix(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TerrainError, match=r"'nope\.asc' not found .*current directory") as info:
        read_dem("nope.asc")
    assert str(tmp_path) in str(info.value)
    path = write(tmp_path, "dem.xyz", SMALL_ASC)
    with pytest.raises(TerrainError, match=r"unknown suffix '\.xyz'.*\.asc.*\.nc.*\.tif"):
        read_dem(path)
    with pytest.raises(TerrainError, match="crs must be WKT"):
        read_dem(write(tmp_path, "ok.asc", SMALL_ASC), crs=32740)


# --------------------------------------------------------------------------- NetCDF


def _write_netcdf(path, z, x, y, *, name="elevation", xy=("x", "y"), crs_wkt=None, fill=None):
    import xarray as xr

    da = xr.DataArray(z, dims=(xy[1], xy[0]), coords={xy[0]: x, xy[1]: y}, name=name)
    ds = da.to_dataset()
    encoding = {name: {"_FillValue": fill}} if fill is not None else {}
    if crs_wkt is not None:
        ds["spatial_ref"] = xr.DataArray(0, attrs={"crs_wkt": crs_wkt})
        ds[name].attrs["grid_mapping"] = "spatial_ref"
    ds.to_netcdf(path, encoding=encoding)
    return path


def test_netcdf_y_descending_fill_value_and_crs(tmp_path):
    x = np.array([0.0, 5.0, 10.0, 15.0])
    y = np.array([20.0, 15.0, 10.0])  # north first, as most rasters store it
    z = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, np.nan, 7.0, 8.0], [9.0, 10.0, 11.0, -1.0]])
    path = _write_netcdf(tmp_path / "dem.nc", z, x, y, crs_wkt=UTM40S_WKT, fill=-1.0)
    grid, crs = read_dem(path)
    assert crs == UTM40S_WKT
    assert grid.shape == (3, 4)
    assert grid.dx == 5.0
    assert (grid.x_of_node[0], grid.y_of_node[0]) == (0.0, 10.0)
    zz = z_of(grid)
    assert zz[2, 0] == 1.0  # (x=0, y=20) is the north-west node
    assert zz[0, 0] == 9.0
    expected = np.zeros((3, 4), dtype=bool)
    expected[1, 1] = True  # the NaN
    expected[0, 3] = True  # the -1.0, written as the _FillValue
    np.testing.assert_array_equal(closed_of(grid), expected)


def test_netcdf_ascending_lon_lat_names_and_variable_choice(tmp_path):
    x = np.arange(3) * 2.0 + 100.0
    y = np.arange(4) * 2.0 + 50.0
    z = np.arange(12.0).reshape(4, 3)
    path = _write_netcdf(tmp_path / "dem.nc4", z, x, y, xy=("Easting", "Northing"))
    grid, crs = read_netcdf_dem(path)
    assert crs is None
    assert (grid.x_of_node[0], grid.y_of_node[0]) == (100.0, 50.0)
    np.testing.assert_array_equal(z_of(grid), z)

    import xarray as xr

    ds = xr.open_dataset(path).load()
    ds["other"] = ds["elevation"] * 2
    two = tmp_path / "two.nc"
    ds.to_netcdf(two)
    with pytest.raises(TerrainError, match=r"several 2-D variables .*'elevation'.*'other'"):
        read_netcdf_dem(two)
    grid, _ = read_netcdf_dem(two, variable="other")
    np.testing.assert_array_equal(z_of(grid), 2 * z)
    with pytest.raises(TerrainError, match="no variable 'missing'"):
        read_netcdf_dem(two, variable="missing")


def test_netcdf_spacing_errors_and_degrees_warning(tmp_path):
    z = np.zeros((3, 4))
    uneven = _write_netcdf(tmp_path / "u.nc", z, [0.0, 1.0, 2.0, 4.0], [0.0, 1.0, 2.0])
    with pytest.raises(TerrainError, match=r"uniformly spaced; measured spacings .*1\.0 to 2\.0"):
        read_dem(uneven)
    rect = _write_netcdf(tmp_path / "r.nc", z, [0.0, 1.0, 2.0, 3.0], [0.0, 2.0, 4.0])
    with pytest.raises(TerrainError, match=r"square; measured spacings x: 1\.0, y: 2\.0"):
        read_dem(rect)
    import xarray as xr

    ds = xr.open_dataset(
        _write_netcdf(tmp_path / "g.nc", z + 1, [0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0])
    ).load()
    ds = ds.rename({"x": "lon", "y": "lat"})
    ds["lon"].attrs["units"] = "degrees_east"
    ds.to_netcdf(tmp_path / "deg.nc")
    with pytest.warns(LavaHazardWarning, match="degrees"):
        read_dem(tmp_path / "deg.nc")


# --------------------------------------------------------------------------- GeoTIFF


def test_geotiff(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    z = np.array([[1.0, 2.0, 3.0], [4.0, -9999.0, 6.0], [7.0, 8.0, 9.0], [10.0, 11.0, 12.0]])
    path = tmp_path / "dem.tif"
    profile = dict(
        driver="GTiff",
        height=4,
        width=3,
        count=1,
        dtype="float64",
        crs="EPSG:32740",
        transform=Affine(10.0, 0.0, 1000.0, 0.0, -10.0, 2040.0),  # west 1000 m, north 2040 m
        nodata=-9999.0,
    )
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(z, 1)
    grid, crs = read_dem(path)
    assert "32740" in crs or "40S" in crs
    assert grid.shape == (4, 3)
    assert grid.dx == 10.0
    # South-west node: half a pixel inside the west edge and the south edge (2040 - 40).
    assert (grid.x_of_node[0], grid.y_of_node[0]) == (1005.0, 2005.0)
    zz = z_of(grid)
    assert zz[3, 0] == 1.0  # the first pixel of the file is the north-west node
    np.testing.assert_array_equal(zz[0], [10.0, 11.0, 12.0])
    assert closed_of(grid).sum() == 1 and closed_of(grid)[2, 1]


def test_geotiff_without_rasterio_says_how_to_install(tmp_path, monkeypatch):
    path = write(tmp_path, "dem.tif", "not read")
    monkeypatch.setitem(sys.modules, "rasterio", None)
    with pytest.raises(
        MissingDependencyError, match=r"dem.tif needs rasterio.*pip install '\.\[geo\]'"
    ):
        read_dem(path)


# --------------------------------------------------------------------------- real DEM


def test_real_dem_piton_de_la_fournaise():
    if not REAL_DEM.is_file():
        pytest.skip(f"shared data not present: {REAL_DEM} (only in the development workspace)")
    grid, crs = read_dem(REAL_DEM)
    assert grid.shape == (456, 484)
    assert grid.dx == pytest.approx(89.043130141073)
    cell = 89.043130141073
    assert grid.x_of_node[0] == pytest.approx(336837.017719028459 + cell / 2, abs=1e-6)
    assert grid.y_of_node[0] == pytest.approx(7633807.851194767281 + cell / 2, abs=1e-6)
    prj = REAL_DEM.with_suffix(".prj")
    if prj.is_file():
        assert "UTM" in crs or "32740" in crs or "40S" in crs
    else:
        # The DEM ships without its own .prj (the outline's .prj carries the CRS);
        # the reader must not invent one, and the user's CRS is carried through.
        assert crs is None
        _, crs = read_dem(REAL_DEM, crs=UTM40S_WKT)
        assert "UTM" in crs
    n_closed = int(closed_of(grid).sum())
    assert 39_000 < n_closed < 41_000  # the sea
    z = z_of(grid)
    assert np.nanmin(z) == -8.0
    assert np.nanmax(z) == 3051.0
    arrays = terrain_arrays(grid)
    assert np.isfinite(arrays.elevation).all()
    assert arrays.closed.sum() == n_closed


# --------------------------------------------------------------------------- synthetic


def test_flat_and_origin():
    grid = flat((5, 7), 2.0, elevation=12.5)
    assert grid.shape == (5, 7)
    assert (grid.x_of_node[0], grid.y_of_node[0]) == (0.0, 0.0)
    assert (grid.x_of_node[-1], grid.y_of_node[-1]) == (12.0, 8.0)
    np.testing.assert_array_equal(z_of(grid), 12.5)
    assert not closed_of(grid).any()


@pytest.mark.parametrize("name", sorted(SYNTHETIC_TERRAINS))
def test_every_synthetic_default_builds(name):
    grid = SYNTHETIC_TERRAINS[name]((21, 25), 3.0)
    assert grid.shape == (21, 25)
    assert np.isfinite(z_of(grid)).all()


@pytest.mark.parametrize(
    ("aspect", "downhill"),
    [(90.0, (1.0, 0.0)), (0.0, (0.0, 1.0)), (180.0, (0.0, -1.0)), (225.0, (-1.0, -1.0))],
)
def test_plane_slope_and_aspect(aspect, downhill):
    slope = 12.0
    grid = plane((41, 51), 4.0, slope_deg=slope, aspect_deg=aspect, elevation=100.0)
    z = z_of(grid)
    dzdx = (z[:, 2:] - z[:, :-2]) / (2 * 4.0)  # centred differences
    dzdy = (z[2:, :] - z[:-2, :]) / (2 * 4.0)
    gx, gy = dzdx.mean(), dzdy.mean()
    assert math.hypot(gx, gy) == pytest.approx(math.tan(math.radians(slope)), rel=1e-9)
    # The downhill direction is minus the gradient.
    u = np.array(downhill) / np.hypot(*downhill)
    np.testing.assert_allclose(-np.array([gx, gy]) / math.hypot(gx, gy), u, atol=1e-9)
    assert z[20, 25] == pytest.approx(100.0)  # the centre node


def test_step_drop_within_one_cell():
    grid = step((11, 21), 5.0, height=20.0, position=42.0, slope_deg=3.0)
    z = z_of(grid)
    drops = z[:, :-1] - z[:, 1:]  # positive: descending towards +x
    background = 5.0 * math.tan(math.radians(3.0))
    # x = 40 (column 8) is upper, x = 45 (column 9) lower: the cliff is between them.
    np.testing.assert_allclose(drops[:, 8], 20.0 + background)
    others = np.delete(drops, 8, axis=1)
    np.testing.assert_allclose(others, background)
    assert z[:, -1] == pytest.approx(0.0)


def test_bowl_is_closed():
    grid = bowl((41, 41), 2.0, depth=20.0, radius=30.0)
    z = z_of(grid)
    assert np.unravel_index(np.argmin(z), z.shape) == (20, 20)
    assert z[20, 20] == 0.0
    assert z[20, 25] == pytest.approx(20.0 * (10.0 / 30.0) ** 2)
    # Rim and plain at depth; the boundary (every way out) is higher than the floor.
    boundary = np.concatenate([z[0], z[-1], z[:, 0], z[:, -1]])
    np.testing.assert_allclose(boundary, 20.0)
    # Along each row through the centre, elevation never decreases away from the centre.
    assert (np.diff(z[20, 20:]) >= 0).all() and (np.diff(z[20, :21]) <= 0).all()


def test_channel_lower_than_banks():
    grid = channel((21, 31), 2.0, depth=5.0, slope_deg=2.0)
    z = z_of(grid)
    # The default width is 3 cells: rows 9, 10, 11 (y = 18, 20, 22) around the centre y = 20.
    in_channel = np.zeros(21, dtype=bool)
    in_channel[9:12] = True
    np.testing.assert_allclose(z[~in_channel] - z[10], 5.0, atol=1e-12)
    np.testing.assert_allclose(z[in_channel], np.broadcast_to(z[10], (3, 31)))
    # Downhill along +x at tan(2 deg).
    np.testing.assert_allclose(np.diff(z[10]), -2.0 * math.tan(math.radians(2.0)))
    along_y = z_of(channel((21, 31), 2.0, axis="y"))
    assert (np.diff(along_y[:, 15]) < 0).all()
    assert (along_y[:, 15] < along_y[:, 0]).all()


def test_cone_profile_reproducible_and_highest_near_centre():
    a = cone((101, 101), 10.0, seed=4)
    b = cone((101, 101), 10.0, seed=4)
    c = cone((101, 101), 10.0, seed=5)
    np.testing.assert_array_equal(z_of(a), z_of(b))
    assert not np.array_equal(z_of(a), z_of(c))
    z = z_of(a)
    crater_radius = 0.08 * 0.45 * 1000.0  # 36 m
    i, j = np.unravel_index(np.argmax(z), z.shape)
    assert math.hypot(i - 50, j - 50) * 10.0 <= crater_radius + 3 * 10.0
    assert z.max() == pytest.approx(600.0, abs=5.0)  # rim at height, roughness 1 m
    assert z[50, 50] == pytest.approx(600.0 - 40.0, abs=5.0)  # crater floor
    assert abs(z[0, 0]) < 6.0  # the plain, 1 m noise
    assert z.std() > 0


def test_cone_smooth_profile_and_gullies():
    height, radius, crater = 500.0, 400.0, 40.0
    smooth = z_of(
        cone(
            (101, 101),
            10.0,
            height=height,
            base_radius=radius,
            crater_radius=crater,
            n_gullies=0,
            roughness=0.0,
        )
    )
    # Along the east ray from the centre (50, 50): r = 10 m * k.
    ray = smooth[50, 50:]
    r = np.arange(51) * 10.0
    flank = (r >= crater) & (r <= radius)
    expected = height * ((radius - r[flank]) / (radius - crater)) ** 1.5
    np.testing.assert_allclose(ray[flank], expected)
    assert (np.diff(ray[flank], 2) > 0).all()  # concave up
    assert ray[0] == pytest.approx(height - 40.0)  # crater floor
    np.testing.assert_array_equal(ray[r > radius], 0.0)
    gullied = z_of(
        cone(
            (101, 101),
            10.0,
            height=height,
            base_radius=radius,
            crater_radius=crater,
            n_gullies=4,
            gully_depth=8.0,
            roughness=0.0,
        )
    )
    # Gully k=1 runs east (azimuth 90); mid-flank at r = 220 m: full depth on its axis.
    assert smooth[50, 72] - gullied[50, 72] == pytest.approx(8.0)
    # Half-way between the east and north gullies (azimuth 45), far from both: untouched.
    assert gullied[50 + 15, 50 + 15] == pytest.approx(smooth[50 + 15, 50 + 15], abs=1e-3)


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("call", "expected"),
    [
        (lambda: flat((2, 5)), r"shape must be a pair .*>= 3, got \(2, 5\)"),
        (lambda: flat((5.0, 5)), r"shape must be a pair"),
        (lambda: flat((5, 5), 0.0), r"spacing \(m\) must be in \(0\.0, inf\], got 0\.0"),
        (lambda: plane(slope_deg=90.0), r"slope_deg \(degrees\) must be in \[0\.0, 89\.0\]"),
        (lambda: plane(aspect_deg=-1.0), r"aspect_deg .* \[0\.0, 360\.0\], got -1\.0"),
        (lambda: step(position=5000.0), r"position \(m\) must be in \(0\.0, 1000\.0\]"),
        (lambda: channel(width=0.0), r"width \(m\) must be in \(0\.0, 1000\.0\)"),
        (lambda: channel(axis="z"), r"axis must be 'x' or 'y', got 'z'"),
        (lambda: cone(crater_radius=2000.0), r"crater_radius \(m\) must be in \[0\.0, 1350\.0\)"),
        (lambda: cone(seed=-1), r"seed must be an integer >= 0, got -1"),
        (lambda: bowl(depth=float("nan")), r"depth \(m\) must be a finite number"),
    ],
)
def test_argument_validation(call, expected):
    with pytest.raises(TerrainError, match=expected):
        call()


# --------------------------------------------------------------------------- load_terrain


def test_load_terrain_synthetic_and_file(tmp_path):
    grid, crs = load_terrain("plane", shape=(11, 13), spacing=2.0, slope_deg=10.0)
    assert crs is None
    assert grid.shape == (11, 13) and grid.dx == 2.0
    grid, crs = load_terrain("cone", crs="EPSG:32740")
    assert crs == "EPSG:32740"
    assert grid.shape == (301, 301) and grid.dx == 10.0  # cone's own defaults
    path = write(tmp_path, "dem.asc", SMALL_ASC)
    grid, crs = load_terrain("file", path=path, crs="EPSG:32740", nodata_value=12.0)
    assert crs == "EPSG:32740"
    assert closed_of(grid)[0, 3]


def test_load_terrain_errors(tmp_path):
    with pytest.raises(TerrainError, match=r"unknown terrain kind 'volcano'.*file.*cone.*channel"):
        load_terrain("volcano")
    with pytest.raises(TerrainError, match=r"'slope'; it takes shape, spacing, slope_deg, aspect"):
        load_terrain("plane", slope=3.0)
    with pytest.raises(TerrainError, match="needs a path"):
        load_terrain("file")
    with pytest.raises(TerrainError, match="does not take shape"):
        load_terrain("file", path=tmp_path / "x.asc", shape=(3, 3))
    with pytest.raises(TerrainError, match="path applies only to terrain kind 'file'"):
        load_terrain("flat", path="x.asc")
    with pytest.raises(TerrainError, match=r"x\.asc' not found"):
        load_terrain("file", path=tmp_path / "x.asc")


def test_public_names_exist():
    for name in terrain.__all__:
        assert hasattr(terrain, name), name
