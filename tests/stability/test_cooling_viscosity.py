"""Effects hard case: cooling lava whose viscosity climbs by 10^6 and more.

A vent on a 5 degree plane erupts 2 m3/s for 30 minutes; the lava cools (radiation and
convection from its surface, effect ``cooling``) and its viscosity follows its temperature
(``temperature_viscosity``, the exponential law ``mu = mu_e exp(b (T_e - T))`` with the default
``b = 0.04 K^-1``: a factor 10^6 for 345 K of cooling). Over the two hours simulated the
coolest lava's viscosity climbs from 10^4 Pa s to about 10^13 Pa s, and the flow must slow to a
halt without the step collapsing or the budget drifting.
"""

import math

import numpy as np
import pytest
from stability_invariants import (
    PICARD_VENT_PILE,
    VENT_PILE_UP,
    physical_speed_bound,
    raster_relief,
    run_case,
    scene,
    steepest_slope,
    terrain_grid,
    vent_thickness,
    viscosity_from_temperature,
)

RATE = 2.0  # m3 s-1
RADIUS = 5.0  # m
MU = 1.0e4  # Pa s at the eruption temperature


#: Cases an integrator cannot pass (conftest.py): strict xfails with the measured figure.
INTEGRATOR_XFAIL = {
    ("test_cooling_flow_stiffens_by_a_million_and_stops[ci]", "picard"): (
        "thickness 2.732 m at t = 1139 s (step 22) against the bound 2.515 m: " + PICARD_VENT_PILE
    ),
    ("test_cooling_flow_stiffens_by_a_million_and_stops[ci]", "implicit"): (
        "thickness 2.568 m at t = 1458 s (step 14) against the bound 2.515 m: " + VENT_PILE_UP
    ),
}


def _cooling_flow(particle_spacing, duration, integrator):
    return scene(
        duration=duration,
        integrator=integrator,
        terrain={
            "kind": "plane",
            "shape": [41, 81],
            "spacing": 5.0,
            "slope_deg": 5.0,
            "aspect_deg": 90.0,
        },
        lava={"viscosity": MU},
        vents=[
            {
                "x": 40.0,
                "y": 100.0,
                "radius": RADIUS,
                "effusion_curve": [[0.0, RATE], [1800.0, RATE], [1801.0, 0.0]],
            }
        ],
        numerics={"particle_spacing": particle_spacing},
        physics={"effects": ["viscous", "cooling", "temperature_viscosity"]},
    )


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    "particle_spacing",
    [pytest.param(2.5, id="ci"), pytest.param(1.25, id="full", marks=pytest.mark.slow)],
)
def test_cooling_flow_stiffens_by_a_million_and_stops(particle_spacing, integrator, report):
    """Bound: the vent's thickness (:func:`vent_thickness` at the eruption viscosity) times 1.5,
    and :func:`physical_speed_bound` of that column at the eruption viscosity (the most fluid
    the lava ever is). The watch checks every step against the diffusive limit with each
    particle's own viscosity (:func:`viscosity_from_temperature`).

    Case checks: the coolest lava's viscosity has climbed by more than 10^6 and the hottest's by
    more than 10^2; the lava has stopped (the fastest particle at the end under 10^-3 of the
    fastest during the eruption); the steps grew as the lava stiffened instead of collapsing
    (the last hour's median step over ten times the eruption's: measured 68 times, 0.82 s to
    56 s, at CI size and 76 times at full size, the cooling's own step limit then binding).
    Measured (CI): viscosity 5.6e7 to 1.8e13 Pa s at 7200 s (temperatures 890-1207 K), front
    still at x = 120 m from 5400 s on, fastest particle 0.31 m/s (bound 5.2 m/s) during the
    eruption and 4.4e-5 m/s at the end, 2725 steps of which 3 after 5400 s; every step within
    its diffusive limit at the particles' own viscosities.
    """
    sc = _cooling_flow(particle_spacing, 7200.0, integrator)
    grid = terrain_grid(sc)
    low, high = raster_relief(grid)
    slope = steepest_slope(grid)
    h_max = 1.5 * vent_thickness(RATE, MU, RADIUS, math.hypot(400.0, 200.0), slope)
    ds, watch = run_case(
        sc,
        speed_bound=physical_speed_bound(h_max, MU, high - low),
        thickness_bound=h_max,
        why="(lubrication at the eruption viscosity)",
    )
    s = watch.solver
    mu = viscosity_from_temperature(s.temperature, s.lava)
    speed = float(np.hypot(s.ux, s.uy).max())
    report(
        f"{watch.summary()}; {s.n} particles, temperature {s.temperature.min():.0f}-"
        f"{s.temperature.max():.0f} K, viscosity {mu.min():.3g}-{mu.max():.3g} Pa s; "
        f"speed at the end {speed:.3g} m/s; front at x = {s.x.max():.1f} m"
    )
    assert mu.max() > 1.0e6 * MU
    assert mu.min() > 1.0e2 * MU
    assert speed < 1.0e-3 * watch.max_speed
    assert watch.n_dt_checked > 0
    # the steps grew as the lava stiffened (a collapse would shrink them): the last hour's
    # median step is over ten times the eruption's (just after the eruption, while the lava still
    # spreads, single steps are as short as the eruption's: 0.74 s against its median 0.82 s)
    t, dt = np.array(watch.step_start), np.array(watch.step_dt)
    erupting, late = np.median(dt[t < 1800.0]), np.median(dt[t >= 3600.0])
    after = dt[t >= 1800.0][:-1]
    report(
        f"median step {erupting:.3g} s while erupting, {late:.3g} s in the last hour; shortest "
        f"after the eruption {after.min():.3g} s"
    )
    assert late > 10.0 * erupting
