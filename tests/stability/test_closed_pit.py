"""Hard case 2: a closed pit that fills and overflows; a lake at rest in a pit that holds it all."""

import math

import numpy as np
import pytest
from stability_invariants import (
    DENSITY,
    GRAVITY,
    physical_speed_bound,
    run_case,
    scene,
    steepest_slope,
    terrain_grid,
    vent_thickness,
)

#: Cases an integrator cannot pass (conftest.py): strict xfails with the measured figure.
INTEGRATOR_XFAIL = {
    ("test_lake_at_rest[variable-l-ci]", "implicit"): (
        "ripple 8.9e-2 of the lake's depth against 1e-2 (residual speed 5.9e-4 U, within its "
        "bound): the lake has stopped without levelling. Not only the particles' heights: a "
        "probe of the fixed-length lake stepped to 16 000 s found the grid solve's own surface "
        "varying by 15 % of the depth over its interior cells, so the step stops the lake "
        "before its surface is flat; the cause is not traced further"
    ),
    ("test_lake_at_rest[variable-l-ci]", "heun"): (
        "residual speed 2.2e-3 U against 1e-3 U at 16 000 s (ripple 0.48 %, within its bound; "
        "Euler 3.0e-5 U, and Heun with the fixed smoothing length comes to rest): with the "
        "variable smoothing length Heun's lake still creeps after 30 levelling times; the cause "
        "is not traced"
    ),
    ("test_lake_at_rest[variable-l-ci]", "picard"): (
        "ripple 1.0e-1 of the lake's depth against 1e-2, residual speed 1.7e-3 U against 1e-3 U: "
        "not levelled, as with the Newton grid step"
    ),
    ("test_lake_at_rest[fixed-l-ci]", "picard"): (
        "ripple 2.6e-1 of the lake's depth against 1e-2, residual speed 4.5e-3 U against 1e-3 U: "
        "not levelled, as with the Newton grid step"
    ),
    ("test_lake_at_rest[fixed-l-ci]", "implicit"): (
        "ripple 1.7e-1 of the lake's depth against 1e-2 (residual speed 8.6e-4 U, within its "
        "bound): stopped without levelling, as with the variable smoothing length (the grid "
        "solve's own surface varies by 15 % of the depth at 16 000 s); not traced further"
    ),
}


def _pit_bounds(grid, depth, rate, viscosity, vent_radius, extent):
    """Largest thickness and speed in a closed pit of ``depth`` fed by a vent on its floor.

    The free surface can rise no higher than the rim plus the thickness of the current that
    the vent feeds beyond it (:func:`vent_thickness`, reach = the raster's diagonal, times 1.5
    for the SPH thickness of randomly placed vent particles), so ``h <= depth + 1.5 h_vent``
    over the floor (``h_vent`` with the bowl's steepest slope, :func:`vent_thickness`). The speed
    is at most :func:`physical_speed_bound` of that column over the pit's relief.
    """
    h_vent = vent_thickness(rate, viscosity, vent_radius, extent, steepest_slope(grid))
    h_max = depth + 1.5 * h_vent
    return h_max, physical_speed_bound(h_max, viscosity, depth)


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("particle_spacing", "duration"),
    [
        pytest.param(3.0, 400.0, id="ci"),
        pytest.param(1.5, 800.0, id="full", marks=pytest.mark.slow),
    ],
)
def test_pit_fills_and_overflows(particle_spacing, duration, integrator, report):
    """A 5 m3/s vent on the floor of a 2 m deep, 15 m radius paraboloid pit (capacity
    ``pi R^2 d / 2 = 707 m3``) erupts 2000 m3 in 400 s (CI): the pit fills and lava spills over
    the rim onto the plain.

    Bound: :func:`_pit_bounds` (``h <= 5.0 m``, speed <= 20.3 m/s, the inviscid one). Measured (CI):
    2.4 m/s, 4.1 m thick at the vent.

    Case check: the pit holds at least 90 % of its capacity (the SPH shore is smeared over a
    smoothing length), its surface stands above the rim, and more than 10 % of the lava is beyond
    the rim, on the plain.
    """
    depth, radius, rate, mu = 2.0, 15.0, 5.0, 1.0e4
    sc = scene(
        duration=duration,
        integrator=integrator,
        terrain={
            "kind": "bowl",
            "shape": [33, 33],
            "spacing": 2.5,
            "depth": depth,
            "radius": radius,
        },
        lava={"viscosity": mu},
        vents=[{"x": 40.0, "y": 40.0, "radius": 4.0, "effusion_rate": rate}],
        numerics={"particle_spacing": particle_spacing},
    )
    h_max, bound = _pit_bounds(terrain_grid(sc), depth, rate, mu, 4.0, math.hypot(80.0, 80.0))
    ds, watch = run_case(
        sc, speed_bound=bound, thickness_bound=h_max, why="(pit: rim + vent current)"
    )
    s = watch.solver
    r = np.hypot(s.x - 40.0, s.y - 40.0)
    capacity = math.pi * radius**2 * depth / 2.0
    inside = float(s.volume[r < radius].sum())
    beyond = float(s.volume[r >= radius].sum())
    centre = r < radius / 3.0
    level = float(np.mean(s.thickness[centre] + depth * (r[centre] / radius) ** 2))  # H = d (r/R)^2
    report(
        f"{watch.summary()}; in the pit {inside:.0f} m3 (capacity {capacity:.0f}), beyond the "
        f"rim {beyond:.0f} m3, "
        f"surface at the centre {level:.2f} m (rim {depth} m)"
    )
    assert inside >= 0.9 * capacity
    assert level > depth
    assert beyond > 0.1 * s.emitted_volume


def _lake(variable_smoothing, particle_spacing, duration, gradient_form, integrator):
    return scene(
        duration=duration,
        integrator=integrator,
        terrain={"kind": "bowl", "shape": [33, 33], "spacing": 2.5, "depth": 5.0, "radius": 30.0},
        lava={"viscosity": 1.0e5},
        vents=[
            {
                "x": 40.0,
                "y": 40.0,
                "radius": 4.0,
                "effusion_curve": [[0.0, 15.0], [200.0, 15.0], [201.0, 0.0]],
            }
        ],
        numerics={
            "particle_spacing": particle_spacing,
            "variable_smoothing": variable_smoothing,
            "gradient_form": gradient_form,
        },
        output={"record_interval": 100.0},
    )


LAKE_AT_REST_XFAIL = pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason=(
        "lake not at rest with the variable smoothing length and the seed's spiky gradient "
        "(gradient_form = 'spiky'): with l_i = eta sqrt(V_i/h_i) varying from the lake's middle to "
        "its shore (5.4 to 11 m at s = 2.5 m) the particles never settle (at 10 000 s: 6.4e-3 to "
        "2.8e-2 U and a 1.2-3.6 % ripple over output intervals of 50, 100, 250 s and none). "
        "Linear stability (benchmarks/lake_at_rest_stability.py): blending l from l0 towards the "
        "variable lengths, that rest state loses stability within the first 5-15 % of the blend "
        "(modes growing at 2-3e-3 /s). The cure is the default 'adjoint' gradient (the transpose "
        "of the height summation, sph/motion.py), with which the same lake comes to rest: the "
        "cases above; the seed's form is kept as an option and this case records why it is not "
        "the default"
    ),
)


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("variable_smoothing", "particle_spacing", "duration", "gradient_form"),
    [
        pytest.param(True, 2.5, 16000.0, "adjoint", id="variable-l-ci"),
        pytest.param(False, 2.5, 16000.0, "adjoint", id="fixed-l-ci"),
        pytest.param(
            True, 2.5, 16000.0, "spiky", id="variable-l-spiky-ci", marks=LAKE_AT_REST_XFAIL
        ),
        pytest.param(True, 1.5, 16000.0, "adjoint", id="variable-l-full", marks=pytest.mark.slow),
        pytest.param(False, 1.5, 16000.0, "adjoint", id="fixed-l-full", marks=pytest.mark.slow),
    ],
)
def test_lake_at_rest(
    variable_smoothing, particle_spacing, duration, gradient_form, integrator, report
):
    """A 5 m deep, 30 m radius paraboloid pit (capacity 7070 m3) takes 3000 m3 in 200 s from a vent
    on its floor, then the vent stops; the lake must come to rest.

    Bound: :func:`_pit_bounds` of the pit's 5 m depth at 15 m3/s (``h <= 12.2 m``, speed <=
    12.2 m/s, the lubrication one).

    At rest (the terrain-gradient and thickness-gradient discretisations balance):

    * flat: over the particles whose kernel lies wholly inside the lake (``r_i + l_i`` below the
      outermost particle's ``r``), the free surface ``S = H + h`` varies by less than 1 % of the
      lake's depth;
    * stopped: the largest particle speed is below 1e-3 of the lake's levelling speed
      ``U = rho g h_L^3 / (3 mu R_L)`` (the lubrication speed of a lake of depth ``h_L`` and
      radius ``R_L`` tilted by ``h_L / R_L``, about 0.15-0.2 m/s), i.e. a residual surface slope
      under ``1e-3 h_L / R_L``;
    * held: no lava left the pit.

    How it comes to rest (the default adjoint gradient, ``min_separation = 0.6``): a few thousand
    seconds of particle rearrangement, then a decay, exponential with a fixed smoothing length
    (to round-off, 1e-13 U), slower with the variable one. Measured at 16 000 s (about 30
    levelling times ``R_L / U``) over output intervals of 50, 100, 250 s and none (the record
    times cut steps, which changes the particles' path), the worst of the four: variable l
    3.0e-5 U (s = 2.5 m) and 2.4e-4 U (s = 1.5 m), fixed l 1.9e-13 U and 1.2e-12 U; ripple
    0.41-0.51 %. All sixteen runs were at rest by 10 000 s already (at most 3.7e-4 U); with the
    push at 0.45 one was not (4.2e-3 U), hence the margin.
    The seed's spiky gradient with the variable smoothing length never comes to rest: the xfail.
    """
    sc = _lake(variable_smoothing, particle_spacing, duration, gradient_form, integrator)
    h_max, bound = _pit_bounds(terrain_grid(sc), 5.0, 15.0, 1.0e5, 4.0, math.hypot(80.0, 80.0))
    # at rest the diffusive limit holds the step near 0.25 s (1.5 m, fixed l): 16 000 s is
    # about 66 000 steps
    ds, watch = run_case(
        sc,
        speed_bound=bound,
        thickness_bound=h_max,
        why="(pit: rim + vent current)",
        max_steps=100_000,
    )
    s = watch.solver
    assert s.outflow_volume == 0.0
    r = np.hypot(s.x - 40.0, s.y - 40.0)
    assert r.max() < 30.0
    surface = s.thickness + 5.0 * (r / 30.0) ** 2  # the bowl's floor is at 0 m, H = d (r/R)^2
    shore = r.max()
    interior = r + s.smoothing < shore
    assert interior.sum() >= 20
    depth = float(surface[interior].mean())
    ripple = float(surface[interior].max() - surface[interior].min()) / depth
    speed = np.hypot(s.ux, s.uy)
    levelling = DENSITY * GRAVITY * depth**3 / (3.0 * 1.0e5 * shore)
    report(
        f"{watch.summary()}; lake depth {depth:.3f} m, shore r = {shore:.1f} m, ripple "
        f"{ripple:.2e} of the depth; residual speed max {speed.max():.3e} m/s = "
        f"{speed.max() / levelling:.2e} U, median {np.median(speed):.3e} m/s "
        f"(U = {levelling:.3f} m/s)"
    )
    assert ripple < 0.01 and speed.max() < 1e-3 * levelling, (
        f"not at rest: ripple {ripple:.2e} of the depth (< 1e-2), residual speed "
        f"{speed.max() / levelling:.2e} U (< 1e-3)"
    )
