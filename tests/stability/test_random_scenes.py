"""Hard case 10: random terrains, vents and lava from hypothesis keep every invariant.

Each example draws a synthetic terrain (any kind, its parameters within the documented ranges),
a point or fissure vent and a Newtonian lava, builds the solver and takes a fixed number of
steps under the watch of :mod:`stability_invariants`. The scenes stay within the lubrication
model's validity (the Reynolds number of the vent's flow below 1): the inertial regime is hard
cases 4 and 5.
"""

import math

import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st
from stability_invariants import (
    DENSITY,
    PICARD_VENT_PILE,
    VENT_PILE_UP,
    StepWatch,
    lubrication_speed,
    physical_speed_bound,
    raster_relief,
    scene,
    steepest_slope,
    terrain_grid,
    vent_thickness,
)

from lavahazard.simulation import build_solver


@st.composite
def terrains(draw):
    """A synthetic terrain section and the depth of its deepest closed depression (m)."""
    kind = draw(st.sampled_from(["flat", "plane", "cone", "bowl", "step", "channel"]))
    spacing = draw(st.floats(2.5, 10.0))
    shape = [draw(st.integers(9, 21)), draw(st.integers(9, 21))]
    width, height = (shape[1] - 1) * spacing, (shape[0] - 1) * spacing
    params, pit = {}, 0.0
    if kind == "plane":
        params = {
            "slope_deg": draw(st.floats(0.0, 60.0)),
            "aspect_deg": draw(st.floats(0.0, 360.0)),
        }
    elif kind == "cone":
        params = {
            "height": draw(st.floats(10.0, 100.0)),
            "crater_depth": draw(st.floats(0.0, 10.0)),
            "n_gullies": draw(st.integers(0, 8)),
            "gully_depth": draw(st.floats(0.0, 5.0)),
            "roughness": draw(st.floats(0.0, 1.0)),
            "seed": draw(st.integers(0, 100)),
        }
        pit = params["crater_depth"] + params["gully_depth"] + 6.0 * params["roughness"]
    elif kind == "bowl":
        params = {"depth": draw(st.floats(1.0, 10.0))}
        pit = params["depth"]
    elif kind == "step":
        params = {
            "height": draw(st.floats(0.0, 20.0)),
            "slope_deg": draw(st.floats(0.0, 15.0)),
            "position": draw(st.floats(0.3, 0.7)) * width,
        }
    elif kind == "channel":
        axis = draw(st.sampled_from(["x", "y"]))
        cross = height if axis == "x" else width
        params = {
            "depth": draw(st.floats(0.5, 5.0)),
            "slope_deg": draw(st.floats(0.0, 15.0)),
            "width": min(draw(st.floats(1.0, 3.0)) * spacing, 0.5 * cross),
            "axis": axis,
        }
        pit = params["depth"]
    return {"kind": kind, "shape": shape, "spacing": spacing, **params}, pit


@st.composite
def scenes(draw, integrator):
    """A scenario, its thickness bound and its speed bound (see :func:`_bounds`)."""
    terrain, pit = draw(terrains())
    spacing = terrain["spacing"]
    width = (terrain["shape"][1] - 1) * spacing
    height = (terrain["shape"][0] - 1) * spacing
    viscosity = 10.0 ** draw(st.floats(3.5, 7.0))
    rate = 10.0 ** draw(st.floats(-1.0, 1.5))
    radius = draw(st.floats(1.0, 2.0)) * spacing
    vent = {
        "x": draw(st.floats(0.25, 0.75)) * width,
        "y": draw(st.floats(0.25, 0.75)) * height,
        "radius": radius,
        "effusion_rate": rate,
    }
    if draw(st.booleans()):
        vent["x2"] = draw(st.floats(0.25, 0.75)) * width
        vent["y2"] = draw(st.floats(0.25, 0.75)) * height
        assume(math.hypot(vent["x2"] - vent["x"], vent["y2"] - vent["y"]) > 1.0)
    sc = scene(
        duration=1.0e6,
        integrator=integrator,
        terrain=terrain,
        lava={"viscosity": viscosity},
        vents=[vent],
        numerics={"particle_spacing": draw(st.floats(0.4, 0.8)) * spacing},
    )
    grid = terrain_grid(sc)
    low, high = raster_relief(grid)
    # Bounds: the vent's lubrication thickness on the steepest bed (a fissure spreads the same
    # flux over a longer source: thinner) times 1.5 for the SPH vent noise, plus the deepest
    # depression the lava may fill; the physical speed bound of that column over the relief.
    h_vent = vent_thickness(
        rate, viscosity, radius, math.hypot(width, height), steepest_slope(grid)
    )
    h_max = 1.5 * h_vent + pit
    speed = physical_speed_bound(h_max, viscosity, high - low)
    reynolds = DENSITY * lubrication_speed(h_vent, 1.0, viscosity) * h_vent / viscosity
    assume(reynolds <= 1.0)
    return sc, h_max, speed


def _check(sc, h_max, speed, n_steps):
    solver, _, _ = build_solver(sc)
    with StepWatch(speed, h_max, n_steps + 1, why="(random scene)") as watch:
        for _ in range(n_steps):
            solver.step(1.0e6)
    assert watch.n_steps == n_steps
    assert solver.emitted_volume > 0.0


#: Cases an integrator cannot pass (conftest.py): strict xfails with the measured figure.
INTEGRATOR_XFAIL = {
    ("test_random_scenes_keep_the_invariants", "picard"): (
        "the first failing scene (of the fixed 12, reported unshrunk): thickness 7.377 m at "
        "t = 47 797 s (step 38) against its bound 7.349 m: " + PICARD_VENT_PILE
    ),
    ("test_random_scenes_keep_the_invariants_long", "picard"): (
        "a scene of the 80 overshoots its thickness bound: " + PICARD_VENT_PILE
    ),
    ("test_random_scenes_keep_the_invariants_long", "implicit"): (
        "the first failing scene of the 80 (unshrunk): thickness 15.81 m at t = 525 255 s "
        "(step 22) against its bound 10.63 m: " + VENT_PILE_UP
    ),
    ("test_random_scenes_keep_the_invariants", "implicit"): (
        "the first failing scene (of the fixed 12, reported unshrunk): thickness 5.376 m at "
        "t = 8.89e6 s (step 12) against its bound 5.329 m: " + VENT_PILE_UP
    ),
}


@pytest.mark.timeout(600)
@settings(
    max_examples=12,
    deadline=None,
    derandomize=True,
    # a failing scene is reported as drawn: shrinking it costs minutes
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(data=st.data())
def test_random_scenes_keep_the_invariants(integrator, data):
    """12 scenes (fixed by ``derandomize``, so CI sees the same ones), 150 steps each."""
    _check(*data.draw(scenes(integrator)), n_steps=150)


@pytest.mark.timeout(1800)
@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    # unshrunk, as the CI-size test: shrinking a failing scene of 600 steps costs many minutes
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(data=st.data())
def test_random_scenes_keep_the_invariants_long(integrator, data):
    """80 scenes (fixed by ``derandomize``, so CI sees the same ones), 600 steps each."""
    _check(*data.draw(scenes(integrator)), n_steps=600)
