"""Hard case 1: lava pours over a vertical cliff, a 20 m drop within one grid cell."""

import math

import pytest
from stability_invariants import (
    physical_speed_bound,
    raster_relief,
    run_case,
    scene,
    steepest_slope,
    terrain_grid,
    vent_thickness,
)

CLIFF_X = 100.0  # m
VISCOSITY = 1.0e4  # Pa s
RATE = 5.0  # m3 s-1
VENT = {"x": 60.0, "y": 50.0, "radius": 5.0, "effusion_rate": RATE}


def _cliff(spacing, shape, particle_spacing, duration, integrator):
    terrain = {
        "kind": "step",
        "shape": shape,
        "spacing": spacing,
        "height": 20.0,
        "position": CLIFF_X,
        "slope_deg": 5.0,
    }
    return scene(
        duration=duration,
        integrator=integrator,
        terrain=terrain,
        lava={"viscosity": VISCOSITY},
        vents=[VENT],
        numerics={"particle_spacing": particle_spacing},
    )


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("spacing", "shape", "particle_spacing", "duration"),
    [
        pytest.param(5.0, [21, 41], 2.5, 900.0, id="ci"),
        pytest.param(2.5, [41, 81], 1.25, 1800.0, id="full", marks=pytest.mark.slow),
    ],
)
def test_lava_pours_over_a_cliff(spacing, shape, particle_spacing, duration, integrator, report):
    """A 5 m3/s vent on a 5 degree plane 40 m above a 20 m cliff (``step`` terrain: the whole drop
    lies between two adjacent node columns, within one cell, so the raster holds a 76 degree facet
    in CI and 83 degrees at full size).

    Bound. Thickness: the vent's axisymmetric lubrication profile (:func:`vent_thickness`,
    reach = the raster's diagonal) is the thickest the lava gets on a plane that drains downhill,
    in thickness normal to the bed; a column on the cliff's face, whose centred gradient is
    ``20 m / 2 dx + tan(5)`` = 2.09, is up to ``sqrt(1 + 2.09^2)`` = 2.3 times thicker vertically;
    times 1.5 for the SPH thickness of randomly placed vent particles: ``h_max = 7.0 m`` (CI).
    Speed: :func:`physical_speed_bound`, the smaller of the lubrication speed of that column on
    the steepest possible surface, a vertical one (``sin(theta) = 1``), 40.5 m/s, and the
    inviscid bound (a dam break of that column, then a free fall through the 37.5 m relief),
    43.7 m/s.
    Measured (CI): 0.76 m/s; 2.72 m thick, at the cliff's lip, where the steep-slope mobility
    slows the lava (2.02 m over the vent on flat ground).

    Case check: the lava crosses the cliff (a quarter of its volume is below it, its front 20 m
    beyond) and the budget holds at every step.
    """
    sc = _cliff(spacing, shape, particle_spacing, duration, integrator)
    grid = terrain_grid(sc)
    low, high = raster_relief(grid)
    reach = math.hypot(*(n * spacing for n in shape))
    h_max = 1.5 * vent_thickness(RATE, VISCOSITY, VENT["radius"], reach, steepest_slope(grid))
    bound = physical_speed_bound(h_max, VISCOSITY, high - low)
    ds, watch = run_case(sc, speed_bound=bound, thickness_bound=h_max, why="(physical_speed_bound)")
    s = watch.solver
    below = s.volume[s.x > CLIFF_X].sum() / s.volume.sum()
    report(f"{watch.summary()}; volume below the cliff {below:.2f}, front at x = {s.x.max():.1f} m")
    assert below > 0.25
    assert s.x.max() > CLIFF_X + 20.0
    # the map shows it too: lava recorded on the low side of the cliff
    low_side = ds.max_lava_thickness.sel(x=slice(CLIFF_X + spacing, None))
    assert float(low_side.max()) >= sc.output.thickness_threshold
