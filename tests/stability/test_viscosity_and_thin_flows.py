"""Hard case 4: very low (0.1 Pa s) and very high (1e8 Pa s) viscosity, and very thin flows.

Each releases a 20 m square body of lava on a 10 degree plane (or flat ground), descending
towards +x over 200 m, and checks the invariants of :mod:`stability_invariants`. On a plane the
lubrication equation keeps a maximum principle, ``h <= h0``; every thickness bound here is
``1.25 h0``, the 25 % being the SPH thickness of a sheet that stretches (measured up to 1.18 h0
on the steep slopes, 1.4 % on flat ground).
"""

import math

import pytest
from stability_invariants import (
    lubrication_speed,
    physical_speed_bound,
    raster_relief,
    run_case,
    scene,
    terrain_grid,
)

from lavahazard.errors import LavaHazardWarning

SLOPE = 10.0  # degrees


def _body(
    viscosity,
    thickness,
    duration,
    integrator,
    *,
    particle_spacing=2.5,
    effects=("viscous",),
    slope=SLOPE,
):
    terrain = (
        {"kind": "plane", "shape": [21, 41], "spacing": 5.0, "slope_deg": slope, "aspect_deg": 90.0}
        if slope
        else {"kind": "flat", "shape": [21, 41], "spacing": 5.0}
    )
    return scene(
        duration=duration,
        integrator=integrator,
        terrain=terrain,
        lava={"viscosity": viscosity},
        initial={
            "shape": "box",
            "x_min": 20.0,
            "x_max": 40.0,
            "y_min": 40.0,
            "y_max": 60.0,
            "thickness": thickness,
        },
        numerics={"particle_spacing": particle_spacing},
        physics={"effects": list(effects)},
        output={"thickness_threshold": thickness / 4.0},
    )


def _bounds(sc, viscosity, h_max):
    """:func:`physical_speed_bound` of the thickest column over the raster's relief (a released
    body's walls are vertical: ``sin(theta) = 1`` in the lubrication speed)."""
    low, high = raster_relief(terrain_grid(sc))
    return physical_speed_bound(h_max, viscosity, high - low)


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    "effects",
    [
        pytest.param(("viscous",), id="lubrication"),
        pytest.param(("viscous", "inertia"), id="inertia"),
    ],
)
def test_very_low_viscosity(effects, integrator, report):
    """0.1 Pa s (a thousand times more fluid than a hot basalt), a 0.1 m thick body, 30 s.

    With inertia (what this scene calls for). Bound: the inviscid one, ``2 sqrt(g h_max) +
    sqrt(2 g 35.3 m) = 28.5 m/s``. No thickness bound is checked: a shallow-water flow may
    thicken at a bore, and the maximum principle is the lubrication equation's. Measured: 21 m/s
    at the bottom edge, 0.10 m thick.

    Without inertia the lubrication (Stokes) law runs far outside its range (Reynolds number
    ``rho u h / mu ~ 1e5``): its speed, ``rho g h^2 sin(theta) / (3 mu)``, has no inertial limit
    (the body's edge moves at 145 m/s in the first step, five times the inviscid bound). The
    run must then keep every other invariant, stay under the law's own bound (the lubrication
    speed on a vertical surface, 1277 m/s), and say so: a ``LavaHazardWarning`` and the
    dataset's ``lubrication_advisory`` name the reduced Reynolds number and the fix (the
    ``inertia`` effect). Measured: 185 m/s, reduced Reynolds number up to 1.2e4.
    """
    h0, mu = 0.1, 0.1
    sc = _body(mu, h0, 30.0, integrator, effects=effects)
    h_max = 1.25 * h0
    inertia = "inertia" in effects
    inviscid = _bounds(sc, mu, h_max)
    if inertia:
        ds, watch = run_case(
            sc, speed_bound=inviscid, max_steps=20_000, why="(physical_speed_bound)"
        )
        assert "lubrication_advisory" not in ds.attrs
    else:
        with pytest.warns(LavaHazardWarning, match="add 'inertia' to \\[physics\\] effects"):
            ds, watch = run_case(
                sc,
                speed_bound=lubrication_speed(h_max, 1.0, mu),
                thickness_bound=h_max,
                max_steps=20_000,
                why="(the lubrication law's own bound)",
            )
        assert watch.max_speed > inviscid  # the law is out of its range: what the advisory says
        assert ds.attrs["max_reduced_reynolds"] > 1e3
        assert "reduced Reynolds number" in ds.attrs["lubrication_advisory"]
    s = watch.solver
    report(
        f"{watch.summary()}; outflow {s.outflow_volume:.2f} m3; reduced Reynolds number up to "
        f"{ds.attrs['max_reduced_reynolds']:.3g}"
    )
    assert s.x.max() > 100.0 or s.outflow_volume > 0.0  # a fluid lava runs down the plane


@pytest.mark.timeout(600)
def test_very_high_viscosity(integrator, report):
    """1e8 Pa s (a dacite dome lava), a 5 m thick body, 1e6 s (11.6 days).

    Bound: ``h_max = 1.25 h0``; the lubrication speed on a vertical surface (the released body's
    walls), ``rho g h_max^2 / (3 mu) = 3.2e-3 m/s``. Measured: 1.2e-3 m/s at the body's front just
    after release, 5.07 m thick.

    Case check: the lava creeps downhill (its front advances 20 m or more), nothing goes uphill.
    """
    h0, mu = 5.0, 1.0e8
    sc = _body(mu, h0, 1.0e6, integrator)
    h_max = 1.25 * h0
    ds, watch = run_case(
        sc, speed_bound=_bounds(sc, mu, h_max), thickness_bound=h_max, why="(lubrication)"
    )
    s = watch.solver
    report(f"{watch.summary()}; front at x = {s.x.max():.1f} m")
    assert s.x.max() > 60.0
    assert s.x.min() >= 20.0


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("slope", "particle_spacing"),
    [
        pytest.param(SLOPE, 2.5, id="slope-ci"),
        pytest.param(0.0, 2.5, id="flat-ci"),
        pytest.param(SLOPE, 1.25, id="slope-full", marks=pytest.mark.slow),
    ],
)
def test_very_thin_flow(slope, particle_spacing, integrator, report):
    """A 2 cm thick body of 100 Pa s lava (fluid enough to move in the run), 20000 s.

    Bound: ``h_max = 1.25 h0``; the lubrication speed on a vertical surface,
    ``rho g h_max^2 / (3 mu) = 0.051 m/s`` (the sheet itself moves at 5.6e-3 m/s on 10 degrees).
    Measured on flat ground: 6e-5 m/s, 1.014 h0; on the slope 7.6e-3 m/s and 1.18 h0 (CI and full
    size), at the front of the stretching box. The slope is the hard part: the sheet's
    Peclet number ``tan(theta) l / h`` is about 40, so the flow is a kinematic wave (speed
    ``3 u``), which the advective step limit follows (``KINEMATIC_WAVE_FACTOR``; with the particle
    speed alone the sheet grew to 1.67 h0), and down-slope lines of particles close in, which
    the separation push keeps apart (``[numerics] min_separation``; without it a merged pair's
    shrinking smoothing length raised the thickness to 23 h0).

    Case check: the sheet neither thickens nor goes uphill, and on the slope it runs downhill.
    """
    h0, mu = 0.02, 100.0
    sc = _body(mu, h0, 20_000.0, integrator, particle_spacing=particle_spacing, slope=slope)
    h_max = 1.25 * h0
    ds, watch = run_case(
        sc, speed_bound=_bounds(sc, mu, h_max), thickness_bound=h_max, why="(lubrication)"
    )
    s = watch.solver
    report(f"{watch.summary()}; x from {s.x.min():.1f} to {s.x.max():.1f} m")
    if slope:
        assert s.x.min() >= 20.0
        assert s.x.max() > 60.0
    assert math.isfinite(s.active_volume)
