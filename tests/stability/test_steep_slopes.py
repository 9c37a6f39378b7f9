"""Hard case 3: slopes of 45 and 60 degrees, where the small-slope lubrication law breaks down.

The lubrication law holds for a layer thin normal to its bed. A column of vertical thickness
``h`` on a bed of angle ``theta`` is ``h cos(theta)`` thick normal to it and slides along the
bed at ``rho g (h cos(theta))^2 sin(theta) / (3 mu)``; its horizontal speed is that times
``cos(theta)``: ``rho g h^2 sin(theta) cos^3(theta) / (3 mu)``. The small-slope formula,
``rho g h^2 tan(theta) / (3 mu)``, is ``1/cos^4(theta)`` times faster: 4 at 45 degrees, 16 at 60.
The solver multiplies its mobility by ``cos^4(theta) = (1 + |grad H|^2)^-2``
(:mod:`lavahazard.physics.rheology`), which gives the former; these tests check that it does,
and that the flow stays stable and bounded there.
"""

import math

import numpy as np
import pytest
from stability_invariants import DENSITY, GRAVITY, lubrication_speed, run_case, scene

from lavahazard.simulation import build_solver

H0 = 2.0  # m, thickness of the initial body
MU = 1.0e4  # Pa s
BOX = {"shape": "box", "x_min": 20.0, "x_max": 40.0, "y_min": 40.0, "y_max": 60.0, "thickness": H0}


def _slope(theta_deg, spacing, shape, particle_spacing, duration, integrator):
    return scene(
        duration=duration,
        integrator=integrator,
        terrain={
            "kind": "plane",
            "shape": shape,
            "spacing": spacing,
            "slope_deg": theta_deg,
            "aspect_deg": 90.0,
        },
        lava={"viscosity": MU},
        initial=BOX,
        numerics={"particle_spacing": particle_spacing},
        output={"record_interval": 10.0},
    )


SIZES = [
    pytest.param(5.0, [21, 41], 2.5, 300.0, id="ci"),
    pytest.param(2.5, [41, 81], 1.25, 600.0, id="full", marks=pytest.mark.slow),
]


@pytest.mark.timeout(600)
@pytest.mark.parametrize("theta_deg", [45.0, 60.0])
@pytest.mark.parametrize(("spacing", "shape", "particle_spacing", "duration"), SIZES)
def test_steep_slope_is_stable_and_bounded(
    theta_deg, spacing, shape, particle_spacing, duration, integrator, report
):
    """A 2 m thick, 20 m square body of lava released on a 45 or 60 degree plane.

    Bound. Thickness: on a plane the lubrication equation keeps a maximum principle,
    ``h <= h0``; times 1.25 for the SPH thickness of a sheet that stretches (measured up to
    1.12 h0 at 60 degrees). Speed: the along-slope lubrication speed of the thickest column,
    ``rho g h_max^2 sin(theta) / (3 mu)`` (module docstring; it takes the vertical thickness,
    which exceeds the normal one). A front may be steeper than the bed, up to vertical, which
    raises ``sin`` to at most 1 while the thickness normal to the bed stays ``h cos(theta)``:
    ``cos^2(theta) <= sin(theta)`` for ``theta >= 38.2`` degrees, so the same bound holds there.
    Measured (CI): 1.11 m/s against 3.6 m/s at 45 degrees, 0.48 against 4.4 at 60; thickness up
    to 1.09 and 1.12 h0 (full size: 1.07 and 1.11 h0; it reached 1.28 h0 before the separation
    push kept particles from pairing up, ``docs/physics.md``).

    Case check: the lava goes downhill only (nothing uphill of the body's rear edge) and its
    front advances.
    """
    sc = _slope(theta_deg, spacing, shape, particle_spacing, duration, integrator)
    theta = math.radians(theta_deg)
    h_max = 1.25 * H0
    bound = lubrication_speed(h_max, math.sin(theta), MU)
    ds, watch = run_case(
        sc, speed_bound=bound, thickness_bound=h_max, why="(along-slope lubrication, sin(theta))"
    )
    s = watch.solver
    report(f"{watch.summary()}; front at x = {s.x.max():.1f} m, rear at {s.x.min():.1f} m")
    assert s.x.min() >= BOX["x_min"]
    assert s.x.max() > BOX["x_max"] + 20.0


@pytest.mark.parametrize("theta_deg", [45.0, 60.0])
def test_steep_slope_uses_the_bed_normal_thickness(theta_deg, integrator, report):
    """Inside a uniform sheet (``grad h = 0``) the first step's speed is the horizontal component
    of the along-slope lubrication speed of the bed-normal thickness,
    ``rho g h^2 sin(theta) cos^3(theta) / (3 mu)``, within 5 %; the small-slope law would be 4 times
    (45 degrees) or 16 times (60 degrees) faster.

    Measured: 1.0000 of it at both angles (0.84 m/s at 45 degrees, 0.36 at 60, against 3.37 and
    5.83 m/s for the small-slope law).
    """
    box = {**BOX, "x_min": 60.0, "x_max": 100.0, "y_min": 30.0, "y_max": 70.0}
    sc = scene(
        duration=1.0,
        integrator=integrator,
        terrain={
            "kind": "plane",
            "shape": [21, 41],
            "spacing": 5.0,
            "slope_deg": theta_deg,
            "aspect_deg": 90.0,
        },
        lava={"viscosity": MU},
        initial=box,
        numerics={"particle_spacing": 2.5},
    )
    s, _, _ = build_solver(sc)
    s.step(1e-3)
    theta = math.radians(theta_deg)
    inner = (np.abs(s.x - 80.0) < 8.0) & (np.abs(s.y - 50.0) < 8.0)
    assert inner.sum() >= 16
    h = s.thickness[inner]
    bed_normal = DENSITY * GRAVITY * h**2 * math.sin(theta) * math.cos(theta) ** 3 / (3.0 * MU)
    small_slope = DENSITY * GRAVITY * h**2 * math.tan(theta) / (3.0 * MU)
    ratio = s.ux[inner] / bed_normal
    report(
        f"interior speed {s.ux[inner].mean():.3f} m/s = {ratio.mean():.4f} x the bed-normal law "
        f"(small-slope law: {small_slope.mean():.3f} m/s)"
    )
    np.testing.assert_allclose(ratio, 1.0, rtol=0.05)
    np.testing.assert_allclose(s.uy[inner], 0.0, atol=0.05 * bed_normal.mean())
