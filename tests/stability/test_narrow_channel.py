"""Hard case 9: a channel one grid cell wide."""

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
    terrain_grid,
    vent_thickness,
)

SPACING = 5.0  # m: the channel is this wide, one node row
DEPTH = 5.0  # m
RATE, MU, RADIUS = 1.0, 1.0e4, 2.5  # m3 s-1, Pa s, m
CENTRE_Y = 50.0  # m, the channel's node row
VENT_X = 20.0  # m

#: Cases an integrator cannot pass (conftest.py): strict xfails with the measured figure.
INTEGRATOR_XFAIL = {
    ("test_lava_stays_in_a_one_cell_channel[ci]", "picard"): (
        "closest pair 0.095 m against the bound 0.25 m (0.1 spacing): " + SUBCELL_BUNCHING
    ),
}


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("particle_spacing", "duration"),
    [
        pytest.param(2.5, 1200.0, id="ci"),
        pytest.param(1.25, 1200.0, id="full", marks=pytest.mark.slow),
    ],
)
def test_lava_stays_in_a_one_cell_channel(particle_spacing, duration, integrator, report):
    """A 1 m3/s vent in a 5 m deep channel one node row wide (``channel`` terrain, width =
    spacing = 5 m) cut in a 5 degree plane, running towards +x for 300 m.

    Bound. The lava is confined: its surface can rise no higher than the banks plus the
    current a vent feeds beyond them, ``h <= depth + 1.5 h_vent`` (:func:`vent_thickness` with
    the walls' centred slope, 0.51: 7.4 m); the speed at most :func:`physical_speed_bound` of that
    column over the raster's relief, 41.8 m/s.

    Case check. The lava stays in the channel: every particle in the trough (``|y - 50| < dx``,
    where the bilinear terrain lies below the banks) and 90 % of the volume over the channel's
    own node row (``|y - 50| <= dx / 2``); it advances along it (front 50 m past the vent or
    more; the channel's lubrication flow, ``(3 mu Q / (w rho g sin(theta)))^(1/3) = 1.4 m`` thick,
    moves at about 0.15 m/s); and the particles stay distinct (closest pair above a tenth of the
    particle spacing).

    The hard part: the trough's 45 degree walls (5 m over one cell) drive the particles onto
    the centre line, into single file, where the difference-form gradient pushes equal columns
    no further apart; before the separation push (``[numerics] min_separation``) pairs met at
    ``r = 0`` by 350 s, the thickness spiked to 5.4 m and a particle ran back up the channel at
    49 m/s. Measured (CI): 1.8 m/s, 2.4 m thick, closest pair 0.58 m (0.23 spacings), front at
    213 m; full size 3.2 m/s, 2.7 m, 0.35 m (0.28 spacings), front at 275 m.
    """
    sc = scene(
        duration=duration,
        integrator=integrator,
        terrain={
            "kind": "channel",
            "shape": [21, 61],
            "spacing": SPACING,
            "width": SPACING,
            "depth": DEPTH,
            "slope_deg": 5.0,
            "axis": "x",
        },
        lava={"viscosity": MU},
        vents=[{"x": VENT_X, "y": CENTRE_Y, "radius": RADIUS, "effusion_rate": RATE}],
        numerics={"particle_spacing": particle_spacing},
    )
    grid = terrain_grid(sc)
    z = grid.at_node["topographic__elevation"].reshape(grid.shape)
    assert (z[:, 1] < z[0, 1] - 1.0).sum() == 1  # one node row is the channel
    low, high = raster_relief(grid)
    h_vent = vent_thickness(RATE, MU, RADIUS, math.hypot(300.0, 100.0), steepest_slope(grid))
    h_max = DEPTH + 1.5 * h_vent
    bound = physical_speed_bound(h_max, MU, high - low)
    ds, watch = run_case(sc, speed_bound=bound, thickness_bound=h_max, why="(physical_speed_bound)")
    s = watch.solver
    off = np.abs(s.y - CENTRE_Y)
    in_row = float(s.volume[off <= SPACING / 2].sum() / s.volume.sum())
    report(
        f"{watch.summary()}; |y - 50| <= {off.max():.2f} m, {in_row:.3f} of the volume over the "
        f"channel row; front at x = {s.x.max():.1f} m"
    )
    assert off.max() < SPACING
    assert in_row >= 0.9
    assert s.x.max() > VENT_X + 50.0
    assert watch.min_pair_distance > 0.1 * particle_spacing
