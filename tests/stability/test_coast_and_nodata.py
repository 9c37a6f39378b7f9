"""Hard case 6: a DEM with nodata holes and a nodata sea, with lava running into the sea."""

import math

import numpy as np
import pytest
from stability_invariants import (
    SUBCELL_BUNCHING,
    physical_speed_bound,
    raster_relief,
    run_case,
    scene,
    steepest_slope,
    vent_thickness,
)

import lavahazard as lh

SHAPE = (41, 41)
SPACING = 5.0  # m
RATE, MU, RADIUS = 5.0, 1.0e3, 5.0  # m3 s-1, Pa s, m
VENT = (100.0, 150.0)  # m
HOLES = ((100.0, 120.0), (90.0, 100.0), (115.0, 135.0), (60.0, 140.0))  # m, nodata on land


#: Cases an integrator cannot pass (conftest.py): strict xfails with the measured figure.
INTEGRATOR_XFAIL = {
    ("test_lava_runs_into_a_nodata_sea[ci]", "picard"): (
        "thickness 1.748 m at t = 675.7 s (step 30) against the bound 1.736 m: " + SUBCELL_BUNCHING
    ),
}


def _coast_scene(dem, particle_spacing, duration, integrator):
    return scene(
        duration=duration,
        integrator=integrator,
        terrain={"kind": "file", "path": str(dem)},
        lava={"viscosity": MU},
        vents=[{"x": VENT[0], "y": VENT[1], "radius": RADIUS, "effusion_rate": RATE}],
        numerics={"particle_spacing": particle_spacing},
    )


def _bounds(grid):
    """``h_max`` and the speed bound of the coast scene (see the tests)."""
    low, high = raster_relief(grid)
    h_max = 1.5 * vent_thickness(RATE, MU, RADIUS, math.hypot(200.0, 200.0), steepest_slope(grid))
    return h_max, physical_speed_bound(h_max, MU, high - low)


def _coast_dem(path):
    """A 5 degree plane descending towards the south (-y), 5 m high at its centre; every node
    below 0 m is sea (nodata: the coast runs at y = 42.9 m, the south fifth of the raster) and
    four single land nodes, three of them in the lava's path, are nodata holes. Written as ESRI
    ASCII (NODATA_value -9999) and read back as a scenario's DEM."""
    grid = lh.terrain.plane(SHAPE, SPACING, slope_deg=5.0, aspect_deg=180.0, elevation=5.0)
    z = grid.at_node["topographic__elevation"].reshape(SHAPE)
    nodata = z < 0.0
    for x, y in HOLES:
        nodata[int(round(y / SPACING)), int(round(x / SPACING))] = True
    z[nodata] = np.nan
    grid.status_at_node[nodata.ravel()] = grid.BC_NODE_IS_CLOSED
    return lh.terrain.write_esri_ascii(grid, path)


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("particle_spacing", "duration"),
    [
        pytest.param(3.5, 900.0, id="ci"),
        pytest.param(2.0, 1200.0, id="full", marks=pytest.mark.slow),
    ],
)
def test_lava_runs_into_a_nodata_sea(tmp_path, particle_spacing, duration, integrator, report):
    """A 5 m3/s vent 107 m up the slope from the coast; the lava runs past the holes and into the
    sea, where it leaves the domain as outflow.

    Bound: :func:`vent_thickness` times 1.5 (the plane drains; holes and sea only remove lava),
    ``h_max = 1.74 m``; the speed at most :func:`physical_speed_bound` of that column over the
    land's 13.75 m relief, 24.6 m/s.

    Case check: lava reaches the sea (outflow > 5 % of the erupted volume); the outflow is
    counted exactly, an integer number of whole particles (every particle carries ``V_p``);
    no particle ever sits on a nodata node (checked after every step).
    """
    dem = _coast_dem(tmp_path / "coast.asc")
    grid, _ = lh.terrain.read_esri_ascii(dem)
    closed = (grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(SHAPE)
    assert closed[0].all() and not closed[-1].any()  # the sea is in the south
    assert sum(closed[int(round(y / SPACING)), int(round(x / SPACING))] for x, y in HOLES) == 4
    sc = _coast_scene(dem, particle_spacing, duration, integrator)
    h_max, bound = _bounds(grid)
    ds, watch = run_case(sc, speed_bound=bound, thickness_bound=h_max, why="(physical_speed_bound)")
    s = watch.solver
    v_p = s.numerics.particle_volume
    report(
        f"{watch.summary()}; outflow {s.outflow_volume:.1f} m3 = {s.outflow_volume / v_p:.6f} "
        f"particles of {v_p:.4f} m3, of {s.emitted_volume:.0f} m3 erupted; {s.n} active"
    )
    assert s.outflow_volume > 0.05 * s.emitted_volume
    removed = s.outflow_volume / v_p
    assert removed == pytest.approx(round(removed), abs=1e-9)
    assert round(s.emitted_volume / v_p) - s.n == round(removed)
    # the rasters: nodata stays nodata, lava is mapped on land down to the coast
    assert np.isnan(ds.topographic__elevation.values[closed]).all()
    reached = ds.max_lava_thickness.values >= sc.output.thickness_threshold
    coast = int(np.flatnonzero(~closed.all(axis=1))[0])  # the southmost row with land
    assert reached[coast : coast + 2].any()  # lava mapped on the coast's first rows of land


@pytest.mark.timeout(600)
def test_nodata_holes_on_land_keep_the_lava(tmp_path, integrator, report):
    """Before the lava reaches the coast, nothing may leave: a nodata hole on land is missing
    data, not a sink. Same DEM and vent as the sea test, stopped at 350 s, when the front is
    still 15 m or more north of the coast (checked; the southmost particle at y = 68.7 m with
    explicit Euler, 72.1 m with the Newton step, 62.1 m with the Picard step, the coast at
    42.9 m); the outflow must then be zero.
    """
    dem = _coast_dem(tmp_path / "coast.asc")
    grid, _ = lh.terrain.read_esri_ascii(dem)
    h_max, bound = _bounds(grid)
    ds, watch = run_case(
        _coast_scene(dem, 2.5, 350.0, integrator),
        speed_bound=bound,
        thickness_bound=h_max,
        why="(physical_speed_bound)",
    )
    s = watch.solver
    report(f"{watch.summary()}; front at y = {s.y.min():.1f} m; outflow {s.outflow_volume:.1f} m3")
    assert s.y.min() > 42.9 + 15.0
    assert s.outflow_volume == 0.0
