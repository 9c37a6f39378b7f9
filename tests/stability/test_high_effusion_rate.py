"""Hard case 5: a high effusion rate, 1000 m3/s, from a vent of 5 m radius."""

import dataclasses
import math
import warnings

import pytest
from stability_invariants import (
    InviscidFromThickestColumn,
    physical_speed_bound,
    raster_relief,
    run_case,
    scene,
    steepest_slope,
    terrain_grid,
    vent_thickness,
)

from lavahazard.errors import LavaHazardWarning

RATE = 1000.0  # m3 s-1
RADIUS = 5.0  # m
MU = 1.0e4  # Pa s, the scenario default


def _vent(particle_spacing, duration, effects, seed, integrator):
    sc = scene(
        duration=duration,
        integrator=integrator,
        terrain={
            "kind": "plane",
            "shape": [41, 41],
            "spacing": 5.0,
            "slope_deg": 2.0,
            "aspect_deg": 90.0,
        },
        lava={"viscosity": MU},
        vents=[{"x": 100.0, "y": 100.0, "radius": RADIUS, "effusion_rate": RATE}],
        numerics={"particle_spacing": particle_spacing},
        physics={"effects": list(effects)},
    )
    return dataclasses.replace(sc, run=dataclasses.replace(sc.run, seed=seed))


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    ("particle_spacing", "duration", "seed"),
    [
        pytest.param(4.0, 10.0, 1, id="ci"),
        pytest.param(4.0, 10.0, 2, id="ci-seed2"),
        pytest.param(4.0, 10.0, 6, id="ci-seed6"),
        pytest.param(2.5, 20.0, 1, id="full", marks=pytest.mark.slow),
    ],
)
@pytest.mark.parametrize(
    "effects",
    [
        pytest.param(("viscous",), id="lubrication"),
        pytest.param(("viscous", "inertia"), id="inertia"),
    ],
)
def test_high_effusion_rate_from_a_small_vent(
    effects, particle_spacing, duration, seed, integrator, report
):
    """1000 m3/s (a large fissure eruption's rate) through a 5 m radius vent on a 2 degree plane;
    particles of ``s^2 h_ref`` (``h_ref = (3 mu Q / rho g)^(1/4) = 5.9 m``) are emitted every few
    hundredths of a second into a disc that holds about five of them (CI, 4 m particles).

    CI size and seeds: at 5 m particles (a disc holding three) the outcome hung on the emitter's
    seed, for either surface gradient: over seeds 1-8 the lubrication run's largest speed was
    15.9-55.5 m/s with the seed's spiky gradient (seed 2 above the bound) and 12.4-40.1 m/s with
    the adjoint one (seeds 1 and 6 above). At 4 m all eight stay at 13.7-15.9 m/s (adjoint;
    spiky 16.7-23.5) and at full size 24.8-28.8 m/s (spiky 27.1-31.6): CI runs 4 m with three
    seeds, two of them those that broke the 5 m case.

    Bound, lubrication: the vent's thickness (:func:`vent_thickness`, 7.7 m) times 1.5 for the
    SPH vent noise, ``h_max = 11.6 m``; the speed at most :func:`physical_speed_bound`, here the
    inviscid one (a dam break of that column over the plane's 7 m relief), 33 m/s: the
    lubrication speed of the column, 110 m/s, is not reached at this Reynolds number (about
    50). The lubrication law is out of its range here, and the run must say so: a
    ``LavaHazardWarning`` and the dataset's ``lubrication_advisory`` (more than 5 % of the lava,
    by volume and time, with a reduced Reynolds number above 1). With inertia the lava must
    accelerate away from the vent, which builds a mound no lubrication argument bounds
    (measured 17.9 m): the bound is the inviscid speed of the thickest column so far
    (:class:`InviscidFromThickestColumn`), no thickness bound is checked, and no advisory is
    given. Measured (CI, seeds 1/2/6): 14.2/14.4/15.0 m/s without inertia (26.7 m/s at full
    size), 9.4/10.0/9.4 m/s with.

    Case check: the vent's volume is all there: emitted = Q t to within one particle.
    """
    sc = _vent(particle_spacing, duration, effects, seed, integrator)
    grid = terrain_grid(sc)
    low, high = raster_relief(grid)
    slope = steepest_slope(grid)
    h_max = 1.5 * vent_thickness(RATE, MU, RADIUS, math.hypot(200.0, 200.0), slope)
    if "inertia" in effects:
        bound = InviscidFromThickestColumn(high - low)
        ds, watch = run_case(sc, speed_bound=bound, why="(inviscid)")
        assert "lubrication_advisory" not in ds.attrs
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LavaHazardWarning)
            ds, watch = run_case(
                sc,
                speed_bound=physical_speed_bound(h_max, MU, high - low),
                thickness_bound=h_max,
                why="(inviscid)",
            )
        advised = [w for w in caught if "add 'inertia' to [physics] effects" in str(w.message)]
        share = ds.attrs["inertial_volume_share"]
        assert advised and share > 0.05, (
            f"no lubrication advisory: {share:.1%} of the lava above a reduced Reynolds number "
            f"of 1 (max {ds.attrs['max_reduced_reynolds']:.3g}); warnings {caught}"
        )
    s = watch.solver
    report(
        f"{watch.summary()}; {s.n} particles, emitted {s.emitted_volume:.0f} m3; reduced "
        f"Reynolds number up to {ds.attrs['max_reduced_reynolds']:.3g}, above 1 for "
        f"{ds.attrs['inertial_volume_share']:.1%} of the lava"
    )
    v_p = s.numerics.particle_volume
    assert 0.0 <= RATE * duration - s.emitted_volume < v_p * (1 + 1e-9)
