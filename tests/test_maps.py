"""Tests of lavahazard.maps.build_dataset: CF coordinates, metadata, CRS and provenance."""

import datetime as dt
import tomllib
from pathlib import Path

import numpy as np
import pytest
from packaging.requirements import Requirement

from lavahazard._version import __version__
from lavahazard.maps import build_dataset, grid_mapping_attrs

ROOT = Path(__file__).resolve().parents[1]
X = np.array([0.0, 10.0, 20.0, 30.0])
Y = np.array([100.0, 110.0, 120.0])
ESRI_UTM40S = (
    'PROJCS["WGS_1984_UTM_Zone_40S",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",'
    'SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],'
    'UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],'
    'PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",10000000.0],'
    'PARAMETER["Central_Meridian",57.0],PARAMETER["Scale_Factor",0.9996],'
    'PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]'
)


def grid(value=1.0):
    return np.full((Y.size, X.size), value)


def test_coordinates_follow_cf():
    ds = build_dataset(x=X, y=Y, data_vars={"max_lava_thickness": grid()}, time=[0.0, 60.0])
    assert ds["max_lava_thickness"].dims == ("y", "x")
    np.testing.assert_array_equal(ds["x"].values, X)
    np.testing.assert_array_equal(ds["y"].values, Y)
    assert ds["x"].attrs["standard_name"] == "projection_x_coordinate"
    assert ds["y"].attrs["standard_name"] == "projection_y_coordinate"
    assert ds["x"].attrs["units"] == ds["y"].attrs["units"] == "m"
    assert (ds["x"].attrs["axis"], ds["y"].attrs["axis"]) == ("X", "Y")
    assert "long_name" in ds["x"].attrs and "long_name" in ds["y"].attrs
    assert ds["time"].attrs["units"] == "s"
    assert "onset" in ds["time"].attrs["long_name"]
    np.testing.assert_array_equal(ds["time"].values, [0.0, 60.0])
    for c in ("x", "y", "time"):
        assert ds[c].encoding["_FillValue"] is None
        assert "_FillValue" not in ds[c].attrs


def test_variable_metadata_comes_from_the_registry():
    ds = build_dataset(
        x=X,
        y=Y,
        data_vars={
            "topographic__elevation": grid(500.0),
            "arrival_time": grid(np.nan),
            "inundation_probability": grid(0.5),
        },
    )
    z = ds["topographic__elevation"].attrs
    assert (z["units"], z["standard_name"]) == ("m", "surface_altitude")
    assert ds["arrival_time"].attrs["units"] == "s"
    assert ds["inundation_probability"].attrs["units"] == "1"
    assert ds["inundation_probability"].attrs["long_name"] == "probability of inundation"
    assert "grid_mapping" not in ds["arrival_time"].attrs  # no CRS given
    assert "spatial_ref" not in ds.variables


def test_unregistered_name_is_a_keyerror_naming_it():
    with pytest.raises(KeyError, match="lava_depth"):
        build_dataset(x=X, y=Y, data_vars={"lava_depth": grid()})


def test_time_series_and_other_layouts():
    snaps = np.arange(2 * Y.size * X.size, dtype=float).reshape(2, Y.size, X.size)
    q = np.stack([grid(10.0), grid(20.0), grid(30.0)])
    ds = build_dataset(
        x=X,
        y=Y,
        time=[30.0, 90.0],
        coords={"quantile": [0.1, 0.5, 0.9], "horizon": [3600.0, 7200.0]},
        data_vars={
            "lava_thickness_snapshots": snaps,
            "vent_x": (("vent",), [1.0, 2.0, 3.0]),
            "vent_y": ("vent", [4.0, 5.0, 6.0]),
            "arrival_time_quantile": (("quantile", "y", "x"), q),
            "arrival_probability": (("horizon", "y", "x"), np.stack([grid(0.2), grid(0.4)])),
        },
    )
    assert ds["lava_thickness_snapshots"].dims == ("time", "y", "x")
    assert ds["lava_thickness_snapshots"][1, 0, 0] == Y.size * X.size
    assert ds["vent_x"].dims == ("vent",) and ds.sizes["vent"] == 3
    assert ds["vent_y"].values.tolist() == [4.0, 5.0, 6.0]
    assert ds["arrival_time_quantile"].sel(quantile=0.5).values[0, 0] == 20.0
    assert ds["quantile"].attrs["units"] == "1"
    assert ds["horizon"].attrs["units"] == "s"
    assert ds["quantile"].encoding["_FillValue"] is None


def test_3d_array_needs_time():
    with pytest.raises(ValueError, match="lava_thickness_snapshots.*time"):
        build_dataset(x=X, y=Y, data_vars={"lava_thickness_snapshots": np.zeros((2, 3, 4))})


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (np.zeros((4, 3)), "max_lava_thickness.*'y'"),
        (np.zeros(5), "max_lava_thickness.*shape"),
        ((("y",), np.zeros((3, 4))), "max_lava_thickness.*dims"),
    ],
)
def test_wrong_shapes_name_the_variable(value, match):
    with pytest.raises(ValueError, match=match):
        build_dataset(x=X, y=Y, data_vars={"max_lava_thickness": value})


def test_inconsistent_extra_dimension_is_an_error():
    with pytest.raises(ValueError, match="vent_y.*'vent'"):
        build_dataset(
            x=X,
            y=Y,
            data_vars={"vent_x": ("vent", [1.0, 2.0]), "vent_y": ("vent", [1.0, 2.0, 3.0])},
        )


@pytest.mark.parametrize(
    ("x", "match"),
    [
        ([0.0, 20.0, 10.0, 30.0], "strictly ascending"),
        ([0.0, 10.0, np.nan, 30.0], "non-finite"),
        (np.zeros((2, 2)), "1-D"),
    ],
)
def test_bad_coordinates(x, match):
    with pytest.raises(ValueError, match=f"'x'.*{match}|{match}.*'x'|'x' {match}"):
        build_dataset(x=x, y=Y, data_vars={})


def test_arrays_are_copied_and_floats_are_float64():
    a = grid().astype(np.float32)
    ds = build_dataset(x=X, y=Y, data_vars={"max_lava_thickness": a})
    a[:] = 7.0
    assert ds["max_lava_thickness"].dtype == np.float64
    assert float(ds["max_lava_thickness"].max()) == 1.0


def test_crs_from_epsg_code():
    pyproj = pytest.importorskip("pyproj")
    ds = build_dataset(
        x=X,
        y=Y,
        crs="EPSG:32740",
        data_vars={"max_lava_thickness": grid(), "vent_x": ("vent", [1.0])},
    )
    sr = ds["spatial_ref"]
    assert sr.ndim == 0 and np.issubdtype(sr.dtype, np.integer)
    assert sr.attrs["grid_mapping_name"] == "transverse_mercator"
    assert sr.attrs["longitude_of_central_meridian"] == 57.0
    assert sr.attrs["false_northing"] == 10_000_000.0
    assert pyproj.CRS.from_wkt(sr.attrs["crs_wkt"]).to_epsg() == 32740
    assert sr.attrs["spatial_ref"] == sr.attrs["crs_wkt"]
    assert ds["max_lava_thickness"].attrs["grid_mapping"] == "spatial_ref"
    assert "grid_mapping" not in ds["vent_x"].attrs


def test_crs_from_esri_wkt():
    pyproj = pytest.importorskip("pyproj")
    attrs = grid_mapping_attrs(ESRI_UTM40S)
    assert pyproj.CRS(attrs["crs_wkt"]).equals(pyproj.CRS("EPSG:32740"))


def test_pyproj_is_a_core_dependency_and_rioxarray_is_not_declared():
    # the grid mapping needs pyproj in every install (the base install wrote "EPSG:32740"
    # as crs_wkt and no grid_mapping_name); rioxarray is used nowhere
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = [Requirement(r).name for r in meta["dependencies"]]
    assert "pyproj" in core
    extras = [Requirement(r).name for reqs in meta["optional-dependencies"].values() for r in reqs]
    assert "rioxarray" not in core + extras
    assert not any("rioxarray" in f.read_text() for f in (ROOT / "lavahazard").rglob("*.py"))


def test_crs_wkt_is_wkt_with_a_grid_mapping_name():
    pyproj = pytest.importorskip("pyproj")
    attrs = grid_mapping_attrs("EPSG:32740")
    assert attrs["grid_mapping_name"] == "transverse_mercator"
    assert pyproj.CRS.from_wkt(attrs["crs_wkt"]).to_epsg() == 32740  # from_wkt rejects codes
    # an independent reading of the CF parameters alone gives the same projection
    params = {k: v for k, v in attrs.items() if k not in ("crs_wkt", "spatial_ref")}
    assert pyproj.CRS.from_cf(params).equals(pyproj.CRS(32740), ignore_axis_order=True)


def test_time_is_the_cf_t_axis():
    cf_xarray = pytest.importorskip("cf_xarray")  # noqa: F841 - registers the .cf accessor
    ds = build_dataset(
        x=X,
        y=Y,
        time=[600.0, 1200.0],
        crs="EPSG:32740",
        data_vars={"lava_thickness_snapshots": np.zeros((2, Y.size, X.size))},
    )
    assert ds.cf.axes == {"X": ["x"], "Y": ["y"], "T": ["time"]}
    assert ds.cf["T"].attrs["units"] == "s"
    assert ds.cf["T"].attrs["standard_name"] == "time"
    assert ds.cf.grid_mapping_names == {"transverse_mercator": ["spatial_ref"]}


def test_unparseable_crs_is_a_valueerror():
    pytest.importorskip("pyproj")
    with pytest.raises(ValueError, match="EPSG:99999999"):
        build_dataset(x=X, y=Y, crs="EPSG:99999999", data_vars={})


def test_global_attributes():
    before = dt.datetime.now(dt.UTC).replace(microsecond=0)
    toml = '[run]\nname = "demo"\n\n[lava]\ndensity = 2600.0  # kg m-3\n'
    ds = build_dataset(
        x=X,
        y=Y,
        data_vars={"lava_thickness": grid()},
        scenario_text=toml,
        attrs={
            "wall_time_s": 12.5,
            "n_steps": np.int64(400),
            "particle_steps": 123456789012,
            "volume_error": 1e-12,
            "converged": True,
            "outflow_volume_m3": None,
            "history": "lavahazard run demo.toml",
        },
    )
    a = ds.attrs
    assert a["Conventions"] == "CF-1.11"
    assert a["source"] == f"lavahazard {__version__}"
    assert a["title"]
    assert a["scenario"] == toml
    assert a["wall_time_s"] == 12.5 and isinstance(a["wall_time_s"], float)
    assert a["n_steps"] == 400 and isinstance(a["n_steps"], int)
    assert a["particle_steps"] == 123456789012
    assert a["volume_error"] == 1e-12
    assert a["converged"] == 1 and type(a["converged"]) is int
    assert "outflow_volume_m3" not in a
    stamp, what = a["history"].split(": ", 1)
    when = dt.datetime.fromisoformat(stamp)
    assert before <= when <= dt.datetime.now(dt.UTC)
    assert what.startswith("lavahazard run demo.toml")


def test_title_can_be_set_and_history_has_a_default():
    ds = build_dataset(x=X, y=Y, data_vars={}, attrs={"title": "hazard map"})
    assert ds.attrs["title"] == "hazard map"
    assert "build_dataset" in ds.attrs["history"]
    assert "scenario" not in ds.attrs


@pytest.mark.parametrize("key", ["Conventions", "source", "scenario"])
def test_reserved_attributes(key):
    with pytest.raises(ValueError, match=key):
        build_dataset(x=X, y=Y, data_vars={}, attrs={key: "x"})


def test_unstorable_attribute_names_the_key():
    with pytest.raises(TypeError, match="vents_used"):
        build_dataset(x=X, y=Y, data_vars={}, attrs={"vents_used": {"a": 1}})


def test_sequence_attribute_becomes_an_array():
    ds = build_dataset(x=X, y=Y, data_vars={}, attrs={"snapshot_times_s": [1, 2, 3]})
    np.testing.assert_array_equal(ds.attrs["snapshot_times_s"], [1, 2, 3])


def test_name_clash_with_a_coordinate():
    with pytest.raises(ValueError, match="'time'"):
        build_dataset(x=X, y=Y, data_vars={}, coords={"time": [1.0]})
