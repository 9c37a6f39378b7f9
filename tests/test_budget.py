"""The maps' volume budget (:mod:`lavahazard.budget`): its tolerance, the hard cases, lost lava.

The tolerance's two parts are checked against the real interpolation on random particles and
on lattices; the budget of each case is recomputed from the written file alone and must stay
within its tolerance at every snapshot and at the end; scenes whose maps lose lava (a kernel past
the raster's edge, whole kernels or a deposit cut by nodata nodes) must exceed it.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

import lavahazard as lh
from lavahazard.budget import (
    quadrature_variance,
    raster_quadrature_error,
    raster_volume_error,
    raster_volume_sigma,
)
from lavahazard.io import open_result, write_netcdf
from lavahazard.sph.interpolation import thickness_at_nodes
from lavahazard.sph.neighbours import build_cell_list
from lavahazard.terrain import terrain_arrays

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "stability"))
import test_cliff  # noqa: E402
import test_coast_and_nodata as coast  # noqa: E402

DX = 1.0
N_GRID = 50


def _raster_error(x, y, v, l):
    """The real interpolation's raster volume minus the particles' volume (m3)."""
    c = build_cell_list(x, y, float(l.max()))
    o = c.order
    out = np.zeros((N_GRID, N_GRID))
    thickness_at_nodes(
        x[o], y[o], v[o], l[o], c.cell_start, c.x_min, c.y_min, c.cell_size, c.n_cx, c.n_cy,
        0.0, 0.0, DX, 0, N_GRID, 0, N_GRID, out,
    )  # fmt: skip
    return out.sum() * DX * DX - v.sum()


@pytest.mark.parametrize("ratio", [1.0, 1.5, 2.0])
def test_sigma_predicts_the_spread_of_random_particles(ratio):
    """300 draws of 40 particles at uniform random positions, support ``l = ratio dx``: the
    raster error's standard deviation is the predicted sigma within 20 % (the sampling error
    of a standard deviation from 300 draws is 4 %), and its mean is within 4 standard errors
    of zero."""
    rng = np.random.default_rng(int(ratio * 100))
    errors = []
    for _ in range(300):
        x, y = rng.uniform(20.0, 30.0, 40), rng.uniform(20.0, 30.0, 40)
        v, l = rng.uniform(0.5, 1.5, 40), np.full(40, ratio * DX)
        errors.append(_raster_error(x, y, v, l) / raster_volume_sigma(v, l, DX))
    errors = np.array(errors)
    assert np.std(errors) == pytest.approx(1.0, rel=0.2)
    assert abs(np.mean(errors)) < 4.0 / np.sqrt(errors.size)


@pytest.mark.parametrize("ratio", [1.0, 2.0])
@pytest.mark.parametrize("spacing", [1.0, 0.5, 0.8])
def test_q_predicts_the_error_of_a_lattice(ratio, spacing):
    """A square lattice of particles (of the raster's spacing: every particle at the same
    offset; of half and 0.8 of it): ``Q`` is the real raster error within 5 % of the error
    plus 1e-4 of the volume, and the tolerance holds the error."""
    g = np.arange(20.3, 30.0, spacing * DX)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    v, l = np.ones(x.size), np.full(x.size, ratio * DX)
    actual = _raster_error(x, y, v, l)
    q = raster_quadrature_error(x, y, v, l, 0.0, 0.0, DX)
    assert abs(q - actual) <= 0.05 * abs(actual) + 1e-4 * v.sum()
    assert abs(actual) <= abs(q) + 5.0 * raster_volume_sigma(v, l, DX)


def test_the_variance_table_matches_its_direct_sum():
    """``S`` from the table against the lattice sum done here (``|p|, |q| <= 80``) at 200
    ratios from 0.3 to 6: within 5 % wherever ``S > 1e-8`` (an rms error above 1e-4), and
    never more than 1 % below it; and one particle's rms error at ``l = dx`` and ``2 dx``."""
    from scipy.special import jv

    p = np.arange(-80, 81)
    k = np.hypot(*np.meshgrid(p, p)).ravel()
    k = k[k > 0]
    ratios = np.geomspace(0.3, 6.0, 200)
    direct = np.array(
        [np.sum((384.0 * jv(4, z) / z**4) ** 2) for z in (2 * np.pi * ratios[:, None] * k)]
    )
    table = quadrature_variance(ratios)
    big = direct > 1e-8
    assert np.all(np.abs(table[big] / direct[big] - 1.0) < 0.05)
    assert np.all(table >= 0.99 * direct)
    assert np.sqrt(quadrature_variance([1.0, 2.0])) == pytest.approx([0.159, 0.00704], rel=0.01)


# --------------------------------------------------------------------------------------
# The cases
# --------------------------------------------------------------------------------------


def _check_within(ds, tmp_path):
    """The budget recomputed from the written file equals the result's, within tolerance.

    The file stores the maps as float32 (relative rounding 6e-8 per cell), so the recomputed
    budget agrees to 1e-6 of the erupted volume, not to the bit.
    """
    path = write_netcdf(ds, tmp_path / "case.nc")
    back = open_result(path)
    per, final = raster_volume_error(back)
    np.testing.assert_allclose(per, ds["raster_volume_error"].values, rtol=0.0, atol=1e-6)
    assert final == pytest.approx(ds.attrs["final_raster_volume_error"], abs=1e-6)
    tol = back["raster_volume_tolerance"].values
    assert np.all(np.abs(per) <= tol), (per, tol)
    assert abs(final) <= ds.attrs["final_raster_volume_tolerance"]
    assert ds.attrs["max_raster_volume_error_ratio"] <= 1.0
    return per, tol


TIMES = "run.output_times=[60.0, 300.0, 600.0]"


@pytest.mark.parametrize(
    "path", ["huppert_constant_volume.toml", "huppert_constant_flux.toml"]
)  # fmt: skip
def test_huppert_cases_keep_their_volume_on_the_raster(path, tmp_path):
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / path, ["run.duration=600", TIMES])
    per, tol = _check_within(lh.simulate(sc), tmp_path)
    assert np.max(tol) < 6e-3  # particles of 2 m on 2.5 m nodes: the bound is tight


def test_cliff_keeps_its_volume_on_the_raster(tmp_path):
    sc = test_cliff._cliff(5.0, [21, 41], 2.5, 900.0, "euler").with_overrides(
        ["run.output_times=[150, 300, 450, 600, 750, 900]"]
    )
    _check_within(lh.simulate(sc), tmp_path)


@pytest.mark.parametrize("effects", [[], ["cooling", "solidification"]], ids=["hot", "freezing"])
def test_nodata_sea_keeps_its_volume_on_the_raster(effects, tmp_path):
    """Lava into the nodata sea (the outflow is a third of the volume when hot); frozen before
    the sea with cooling and solidification (solidus 1400 K), the deposit counted per
    snapshot."""
    dem = coast._coast_dem(tmp_path / "coast.asc")
    over = ["run.output_times=[150, 300, 450, 600, 750, 900]"]
    if effects:
        over += [f"physics.effects={effects}", "lava.solidus_temperature=1400"]
    ds = lh.simulate(coast._coast_scene(dem, 3.5, 900.0, "euler").with_overrides(over))
    _check_within(ds, tmp_path)
    # the lava on the maps lies on land: the columns that reach the sea give their share to the
    # land's nodes, so the raster holds the particles' volume without drawing any over the sea
    sea = terrain_arrays(lh.terrain.read_esri_ascii(dem)[0]).closed  # not the holes: land
    assert sea.sum() > 300
    assert np.all(ds["lava_thickness_snapshots"].values[:, sea] == 0.0)
    assert np.all(ds["lava_thickness"].values[sea] == 0.0)
    assert np.all(ds["max_lava_thickness"].values[sea] == 0.0)
    assert np.all(np.isnan(ds["arrival_time"].values[sea]))
    if effects:
        assert ds["solidified_volume"].values[-1] > 0.1 * ds.attrs["emitted_volume_m3"]
        deposit = ds["deposit_thickness_snapshots"].values.sum(axis=(1, 2)) * 25.0
        np.testing.assert_allclose(deposit, ds["solidified_volume"].values, rtol=1e-9)
    else:
        assert ds.attrs["outflow_volume_m3"] > 0.3 * ds.attrs["emitted_volume_m3"]
        coast_row = np.flatnonzero(sea.all(axis=1))[-1] + 1  # the first row of land
        assert ds["max_lava_thickness"].values[coast_row].max() > 0.1  # the lava reached it


def test_cooling_and_solidification_keep_their_volume_on_the_raster(tmp_path):
    """A vent on a plane whose lava freezes (solidus 1415 K) as it flows: most of it ends as
    deposit."""
    data = {
        "run": {"duration": 900.0, "output_times": [100.0, 300.0, 600.0, 900.0], "seed": 3},
        "terrain": {"kind": "plane", "shape": [81, 81], "spacing": 5.0},
        "lava": {"viscosity": 1.0e4, "solidus_temperature": 1415.0},
        "physics": {"effects": ["cooling", "solidification"]},
        "vents": [{"x": 200.0, "y": 300.0, "radius": 6.0, "effusion_rate": 4.0}],
        "numerics": {"particle_spacing": 2.5},
        "output": {"record_interval": 5.0},
    }
    ds = lh.simulate(lh.Scenario.from_dict(data))
    _check_within(ds, tmp_path)
    assert ds.attrs["solidified_volume_m3"] > 0.5 * ds.attrs["emitted_volume_m3"]


# --------------------------------------------------------------------------------------
# Maps that lose lava
# --------------------------------------------------------------------------------------


def _lossy(scenario):
    ds = lh.simulate(scenario)
    per, tol = ds["raster_volume_error"].values, ds["raster_volume_tolerance"].values
    assert ds.attrs["max_raster_volume_error_ratio"] == pytest.approx(np.max(np.abs(per) / tol))
    return per, tol


@pytest.mark.parametrize(("reconstruction", "lost"), [("kernel", 0.005), ("columns", 0.002)])
def test_lava_running_off_the_raster_shows_in_the_budget(reconstruction, lost):
    """A vent 40 m from the east edge of a 10 degree plane: the flow crosses the edge, and the
    kernels of the particles still on the raster reach past it. From 300 s on the maps miss
    more than twice the tolerance: over 0.5 % of the volume with the whole kernels, over 0.2 %
    with the columns (measured 0.24-0.47 %), whose kernels reach only the nodes within 0.9
    particle spacings of a particle."""
    data = {
        "run": {"duration": 600.0, "output_times": [100.0, 300.0, 400.0, 600.0]},
        "terrain": {
            "kind": "plane", "shape": [81, 161], "spacing": 2.5, "slope_deg": 10.0,
            "aspect_deg": 90.0,
        },
        "lava": {"viscosity": 1.0e4},
        "vents": [{"x": 360.0, "y": 100.0, "radius": 5.0, "effusion_rate": 5.0}],
        "numerics": {"particle_spacing": 2.5},
        "output": {"reconstruction": reconstruction},
    }  # fmt: skip
    per, tol = _lossy(lh.Scenario.from_dict(data))
    assert np.all(per[1:] < -lost) and np.all(-per[1:] > 2.0 * tol[1:]), (per, tol)


@pytest.mark.parametrize("reconstruction", ["kernel", "columns"])
def test_a_body_on_the_raster_edge_shows_in_the_budget(reconstruction):
    """A box of lava against the west edge: with the whole kernels the particles beside the edge
    spread a share of their volume past it from the start; the columns of the initial lattice
    lie on the raster (its first particles half a spacing inside), so their maps keep the
    volume at 1 s and miss it once the lava spreads to the edge (0.1 % at 100 s, 0.3 % at
    300 s). The same body away from the edge keeps its budget."""
    data = {
        "run": {"duration": 300.0, "output_times": [1.0, 100.0, 300.0]},
        "terrain": {"kind": "flat", "shape": [81, 81], "spacing": 2.5},
        "lava": {"viscosity": 1.0e5},
        "initial": {
            "shape": "box", "x_min": 0.0, "x_max": 40.0, "y_min": 60.0, "y_max": 140.0,
            "thickness": 2.0,
        },
        "numerics": {"particle_spacing": 2.5},
        "output": {"reconstruction": reconstruction},
    }  # fmt: skip
    per, tol = _lossy(lh.Scenario.from_dict(data))
    if reconstruction == "kernel":
        assert np.all(per < 0.0), (per, tol)
    else:
        assert abs(per[0]) <= tol[0] and np.all(per[1:] < 0.0), (per, tol)
    assert -per[-1] > 3.0 * tol[-1], (per, tol)
    data["initial"].update(x_min=60.0, x_max=100.0)
    inside = lh.simulate(lh.Scenario.from_dict(data))
    assert np.all(np.abs(inside["raster_volume_error"]) <= inside["raster_volume_tolerance"])


def test_whole_kernels_cut_by_the_nodata_sea_show_in_the_budget(tmp_path):
    """With the whole kernels (``reconstruction = "kernel"``) the tails of the particles at the
    coast reach sea nodes, where the maps hold no lava: once the lava is there (600 s on) the
    maps miss more than twice the tolerance (0.9-1.1 % of the erupted volume, measured)."""
    dem = coast._coast_dem(tmp_path / "coast.asc")
    over = ["run.output_times=[150, 300, 450, 600, 750, 900]", "output.reconstruction=kernel"]
    per, tol = _lossy(coast._coast_scene(dem, 3.5, 900.0, "euler").with_overrides(over))
    assert np.all(np.abs(per[:3]) <= tol[:3]), (per, tol)  # the lava is not at the coast yet
    assert np.all(per[3:] < -2.0 * tol[3:]), (per, tol)


def test_a_deposit_at_the_nodata_sea_keeps_its_volume_on_land(tmp_path):
    """Lava freezing at the coast (vent 12 m from it, solidus 1415 K): the deposit's kernels
    reach sea nodes, and each frozen particle's volume goes to the land's nodes under its kernel
    only, so the maps hold the solidified volume at every snapshot. Spread over the whole kernel,
    the sea's share was lost: from 400 s on the maps missed more than twice the tolerance."""
    dem = coast._coast_dem(tmp_path / "coast.asc")
    sc = coast._coast_scene(dem, 2.5, 600.0, "euler").with_overrides(
        ["run.output_times=[100, 300, 400, 600]", "physics.effects=['cooling','solidification']",
         "lava.solidus_temperature=1415", "vents.0.y=55", "vents.0.x=30"]
    )  # fmt: skip
    ds = lh.simulate(sc)
    per, tol = ds["raster_volume_error"].values, ds["raster_volume_tolerance"].values
    assert np.all(np.abs(per) <= tol), (per, tol)
    solid = ds["solidified_volume"].values
    assert solid[-1] > 0.05 * ds.attrs["emitted_volume_m3"]  # the case freezes at the coast
    deposit = ds["deposit_thickness_snapshots"].values.sum(axis=(1, 2)) * coast.SPACING**2
    np.testing.assert_allclose(deposit, solid, rtol=1e-9)
