"""The test oracle lavahazard.analytical.thin_layer_1d against Huppert's (1982) similarity
solutions, which it must approach once the current has forgotten its start."""

import math

import numpy as np
import pytest

from lavahazard import analytical as an

MU, RHO = 1.0e4, 2500.0  # Pa s, kg m-3: the shipped Huppert scenarios' lava


def test_thin_layer_1d_slumping_cylinder_reaches_the_similarity_front():
    # a cylinder 50 m x 5 m, 3600 s: the front has run 2.6 radii, far enough for the
    # similarity solution to hold to a fraction of a per cent (docs/accuracy.md: -0.05 % on
    # 0.125 m cells; 0.3 % leaves room for these coarser ones)
    dx, radius, h_cyl, t = 0.5, 50.0, 5.0, 3600.0
    r = an.r_cells(200.0, dx)
    h0 = np.where(r < radius, h_cyl, 0.0)
    r, h = an.thin_layer_1d("axisymmetric", 200.0, dx, h0, t, viscosity=MU, density=RHO)
    area = 2.0 * math.pi * r * dx
    volume = math.pi * radius**2 * h_cyl
    assert np.sum(h * area) == pytest.approx(np.sum(h0 * area), rel=1e-12)  # exact budget
    front = math.sqrt(np.sum(r**2 * h * area) / np.sum(h * area) / an.CONSTANT_VOLUME_MOMENT)
    exact = float(an.constant_volume_front(t, volume, MU, RHO))
    assert front == pytest.approx(exact, rel=0.003)
    assert np.all(h >= 0.0)


def test_thin_layer_1d_fed_current_reaches_the_similarity_front():
    # 10 m3/s from a 5 m vent, 600 s: the moment front against zeta_N (beta Q^3)^(1/8) t^(1/2)
    # (docs/accuracy.md: -0.08 % on 0.125 m cells)
    dx, q, vent, t = 0.25, 10.0, 5.0, 600.0
    r = an.r_cells(100.0, dx)
    source = np.where(r < vent, q / (math.pi * vent**2), 0.0)
    r, h = an.thin_layer_1d(
        "axisymmetric", 100.0, dx, np.zeros_like(r), t, source=source, viscosity=MU, density=RHO
    )
    assert np.sum(h * 2.0 * math.pi * r * dx) == pytest.approx(q * t, rel=1e-9)
    front = math.sqrt(np.sum(r**3 * h) / np.sum(r * h) / an.constant_flux_profile()[1])
    assert front == pytest.approx(float(an.constant_flux_front(t, q, MU, RHO)), rel=0.003)


def test_level_crossing_of_a_linear_ramp():
    # h = 1 - x on [0, 1]: it crosses 0.25 at x = 0.75 exactly (linear interpolation is exact)
    x = np.linspace(0.0, 1.0, 11)
    assert an.level_crossing(x, 1.0 - x, 0.25) == pytest.approx(0.75, abs=1e-12)


def test_smith_source_profile_solves_the_steady_thin_film_equation_and_carries_the_flux():
    """Smith (1973): the parabola carries the source's flux across every section,
    ``int A h^3 dy = Q`` (quadrature), and satisfies ``A d(h^3)/dx = B d/dy(h^3 dh/dy)`` inside
    the stream (centred finite differences, relative to the terms' size)."""
    q, mu, slope = 5.0, 1000.0, 5.0
    a = np.radians(slope)
    along, across = 2500.0 * 9.81 * np.sin(a) / 3000.0, 2500.0 * 9.81 * np.cos(a) / 3000.0
    y = np.linspace(-200.0, 200.0, 40_001)
    for x in (300.0, 1000.0):
        h = an.smith_source_profile(x, y, q, mu, slope)
        assert along * np.trapezoid(h**3, y) == pytest.approx(q, rel=1e-6)
    dx, dy = 0.01, 0.01
    x0 = 600.0
    b = float(an.smith_source_half_width(x0, q, mu, slope))
    for y0 in (0.0, 0.3 * b, 0.7 * b):

        def h(xx, yy):
            return an.smith_source_profile(xx, yy, q, mu, slope)

        lhs = along * (h(x0 + dx, y0) ** 3 - h(x0 - dx, y0) ** 3) / (2 * dx)
        flux_y = [
            across * h(x0, yy) ** 3 * (h(x0, yy + dy / 2) - h(x0, yy - dy / 2)) / dy
            for yy in (y0 - dy / 2, y0 + dy / 2)
        ]
        rhs = (flux_y[1] - flux_y[0]) / dy
        assert lhs == pytest.approx(rhs, rel=1e-3, abs=1e-9)
    # widens as x^(3/7)
    w = an.smith_source_half_width(np.array([100.0, 12800.0]), q, mu, slope)
    assert w[1] / w[0] == pytest.approx(128.0 ** (3.0 / 7.0), rel=1e-12)
