"""Tests of lavahazard.sph.motion: surface gradient, lubrication velocity, smoothing, step limits.

Independent references: exact gradients of linear fields and of a lake at rest over a
quadratic terrain, and NumPy all-pairs transcriptions of each sum in the module docstring.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lavahazard.sph.motion import (
    MIN_CORRECTION_EIGENVALUE,
    lubrication_velocity,
    reduced_reynolds,
    separation_push,
    separation_pushes,
    smooth_velocity,
    step_limits,
    surface_gradient,
)
from lavahazard.sph.neighbours import build_cell_list

# --- helpers: run a kernel in cell order, return results in the caller's order ------------


def _cells(x, y, smoothing):
    cl = build_cell_list(x, y, 1.1 * float(smoothing.max()))
    return cl, (cl.cell_start, cl.x_min, cl.y_min, cl.cell_size, cl.n_cx, cl.n_cy)


def _unpermute(order, *arrays):
    outs = []
    for a in arrays:
        b = np.empty_like(a)
        b[order] = a
        outs.append(b)
    return outs


RHO, G, MU = 2500.0, 9.81, 1.0e4  # Newtonian lava of the solver's defaults


def gradient_and_mobility(
    x, y, volume, thickness, smoothing, tz, tgx, tgy, *, well_balanced, correct,
    adjoint=True, rho=RHO, g=G, mu=MU,
):  # fmt: skip
    """Run the kernel in cell order; ``(gx, gy, M)`` in the caller's order (Newtonian)."""
    cl, cargs = _cells(x, y, smoothing)
    o = cl.order
    n = x.size
    mu = np.atleast_1d(np.asarray(mu, dtype=float))
    mu = mu[o] if mu.size > 1 else mu
    tau = np.zeros(1)
    gx, gy, mob = (np.empty(n) for _ in range(3))
    surface_gradient(
        x[o], y[o], volume[o], thickness[o], smoothing[o], tz[o], tgx[o], tgy[o], *cargs,
        well_balanced, correct, adjoint, gx, gy, 0, rho, g, mu, tau, mob, 0.0, 1.0, np.empty(n),
        np.empty(n),
    )  # fmt: skip
    return _unpermute(o, gx, gy, mob)


def grad_by_code(*args, **kwargs):
    return gradient_and_mobility(*args, **kwargs)[:2]


def spiky_dw_ref(r, ell):
    return np.where(r < ell, -30.0 / (np.pi * ell**5) * (ell - r) ** 2, 0.0)


def poly6_dw_ref(r, ell):
    return np.where(r < ell, -24.0 / (np.pi * ell**8) * r * (ell**2 - r**2) ** 2, 0.0)


def grad_ref(
    x, y, volume, thickness, smoothing, tz, tgx, tgy, *, well_balanced, correct, adjoint=True
):
    """All-pairs NumPy transcription of the module docstring's formula."""
    rx = x[None, :] - x[:, None]  # x_j - x_i, row i
    ry = y[None, :] - y[:, None]
    r = np.hypot(rx, ry)
    if adjoint:  # neighbour j's own Poly6, weights V_j / h_i
        lij = np.broadcast_to(smoothing[None, :], r.shape)
        dw = poly6_dw_ref
        a = volume[None, :] / thickness[:, None]
    else:  # spiky with the pair's mean radius, weights A_j = V_j / h_j
        lij = 0.5 * (smoothing[:, None] + smoothing[None, :])
        dw = spiky_dw_ref
        a = (volume / thickness)[None, :]
    inside = (r < lij) & (r > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(inside, -dw(r, lij) / r, 0.0)
    wx, wy = f * rx, f * ry
    if well_balanced:
        s = thickness + tz
        d = s[None, :] - s[:, None] - (tgx[:, None] * rx + tgy[:, None] * ry)
    else:
        d = thickness[None, :] - thickness[:, None]
    gx = (a * d * wx).sum(1)
    gy = (a * d * wy).sum(1)
    if correct:
        mxx = (a * wx * rx).sum(1)
        mxy = (a * wx * ry).sum(1)
        myx = (a * wy * rx).sum(1)
        myy = (a * wy * ry).sum(1)
        for i in range(x.size):
            m = np.array([[mxx[i], mxy[i]], [myx[i], myy[i]]])
            lam = np.linalg.eigvalsh(0.5 * (m + m.T)).min()
            if lam > MIN_CORRECTION_EIGENVALUE and np.linalg.det(m) > 0.0:
                gx[i], gy[i] = np.linalg.solve(m, [gx[i], gy[i]])
    return tgx + gx, tgy + gy


def correction_eigenvalue(x, y, volume, thickness, smoothing):
    rx = x[None, :] - x[:, None]
    ry = y[None, :] - y[:, None]
    r = np.hypot(rx, ry)
    lij = 0.5 * (smoothing[:, None] + smoothing[None, :])
    inside = (r < lij) & (r > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(inside, -spiky_dw_ref(r, lij) / r, 0.0)
    a = (volume / thickness)[None, :]
    mxx = (a * f * rx * rx).sum(1)
    mxy = (a * f * rx * ry).sum(1)
    myy = (a * f * ry * ry).sum(1)
    return 0.5 * (mxx + myy) - np.sqrt((0.5 * (mxx - myy)) ** 2 + mxy**2)


def jittered_square(n, s, jitter, seed):
    rng = np.random.default_rng(seed)
    g = np.arange(n) * s
    gx, gy = np.meshgrid(g, g)
    x = gx.ravel() + rng.uniform(-jitter, jitter, gx.size) * s
    y = gy.ravel() + rng.uniform(-jitter, jitter, gx.size) * s
    return x, y


S, ETA = 2.0, 2.0


@pytest.fixture(scope="module")
def cloud():
    """A 24 x 24 jittered lattice: interior, four straight fronts and four corners."""
    x, y = jittered_square(24, S, 0.3, seed=7)
    rng = np.random.default_rng(8)
    area = S * S * rng.uniform(0.85, 1.15, x.size)  # A_j = V_j / h_j, about s^2 as in a flow
    smoothing = ETA * S * rng.uniform(0.9, 1.3, x.size)
    return x, y, area, smoothing


# --- exactness of the corrected gradient ----------------------------------------------


@pytest.mark.parametrize("well_balanced", [True, False])
def test_corrected_gradient_exact_for_linear_thickness_with_fronts(cloud, well_balanced):
    x, y, area, smoothing = cloud
    a, b, c = 5.0, 0.03, -0.02
    h = a + b * x + c * y
    volume = area * h
    zero = np.zeros_like(x)
    # every particle, corners included, has a correctable matrix here
    lam = correction_eigenvalue(x, y, volume, h, smoothing)
    assert lam.min() > MIN_CORRECTION_EIGENVALUE
    gx, gy = grad_by_code(
        x, y, volume, h, smoothing, zero, zero, zero, well_balanced=well_balanced, correct=True
    )
    np.testing.assert_allclose(gx, b, rtol=0, atol=1e-10)
    np.testing.assert_allclose(gy, c, rtol=0, atol=1e-10)


def test_corrected_gradient_exactness_does_not_depend_on_the_volumes(cloud):
    # the correction makes the sum exact for ANY positive weights A_j, as long as M is invertible
    x, y, area, smoothing = cloud
    h = 3.0 - 0.01 * x + 0.04 * y
    volume = area * np.random.default_rng(5).uniform(2.0, 9.0, x.size)
    assert correction_eigenvalue(x, y, volume, h, smoothing).min() > MIN_CORRECTION_EIGENVALUE
    zero = np.zeros_like(x)
    gx, gy = grad_by_code(
        x, y, volume, h, smoothing, zero, zero, zero, well_balanced=True, correct=True
    )
    np.testing.assert_allclose(gx, -0.01, atol=1e-10)
    np.testing.assert_allclose(gy, 0.04, atol=1e-10)


def test_corrected_gradient_exact_for_linear_surface_on_a_plane(cloud):
    # S = h + H linear with H an inclined plane: grad S exact, well-balanced or not
    x, y, area, smoothing = cloud
    h = 4.0 + 0.05 * x - 0.01 * y
    volume = area * h
    tz = 100.0 - 0.2 * x + 0.1 * y
    tgx = np.full_like(x, -0.2)
    tgy = np.full_like(x, 0.1)
    for wb in (True, False):
        gx, gy = grad_by_code(
            x, y, volume, h, smoothing, tz, tgx, tgy, well_balanced=wb, correct=True
        )
        np.testing.assert_allclose(gx, 0.05 - 0.2, atol=1e-10)
        np.testing.assert_allclose(gy, -0.01 + 0.1, atol=1e-10)


def quadratic_terrain(x, y):
    z = 50.0 + 0.3 * x - 0.2 * y + 0.004 * x * x - 0.003 * x * y + 0.006 * y * y
    gx = 0.3 + 0.008 * x - 0.003 * y
    gy = -0.2 - 0.003 * x + 0.012 * y
    return z, gx, gy


def lake(cloud):
    x, y, area, smoothing = cloud
    tz, tgx, tgy = quadratic_terrain(x, y)
    h = tz.max() + 1.0 - tz  # S = const, h between 1 m and ~30 m over the curved bed
    return x, y, area * h, h, smoothing, tz, tgx, tgy


def test_lake_at_rest_is_exactly_at_rest_well_balanced(cloud):
    x, y, volume, h, smoothing, tz, tgx, tgy = lake(cloud)
    assert h.min() > 0.5 and np.hypot(tgx, tgy).max() > 0.3
    assert correction_eigenvalue(x, y, volume, h, smoothing).min() > MIN_CORRECTION_EIGENVALUE
    gx, gy = grad_by_code(
        x, y, volume, h, smoothing, tz, tgx, tgy, well_balanced=True, correct=True
    )
    # round-off only: |grad H| is O(0.5), its terms cancel to ~1e-16
    assert np.abs(gx).max() < 1e-12
    assert np.abs(gy).max() < 1e-12


def test_lake_at_rest_is_not_at_rest_without_well_balancing(cloud):
    # the plain split grad H + grad h: h is not linear where H curves, a spurious slope
    x, y, volume, h, smoothing, tz, tgx, tgy = lake(cloud)
    gx, gy = grad_by_code(
        x, y, volume, h, smoothing, tz, tgx, tgy, well_balanced=False, correct=True
    )
    assert np.hypot(gx, gy).max() > 1e-3


def test_lake_at_rest_where_the_correction_falls_back():
    # A lone fringe particle with a single neighbour: M is singular, the plain sum is used
    # and grad S = (I - M) grad H is not zero (it slides, as an isolated particle does).
    x = np.array([0.0, 1.0])
    y = np.array([0.0, 0.0])
    tz, tgx, tgy = quadratic_terrain(x, y)
    h = tz.max() + 1.0 - tz
    gx, gy = grad_by_code(
        x, y, h, h, np.full(2, 4.0), tz, tgx, tgy, well_balanced=True, correct=True
    )
    assert np.all(np.hypot(gx, gy) > 1e-3)


@pytest.mark.parametrize(
    ("adjoint", "dw_ref", "lattice_m_xx"),
    [(False, spiky_dw_ref, 0.8865), (True, poly6_dw_ref, 1.0146)],
)
def test_uncorrected_gradient_is_underestimated_at_a_front(cloud, adjoint, dw_ref, lattice_m_xx):
    x, y, area, smoothing = cloud
    b = 0.03
    h = 5.0 + b * x
    volume = area * h
    zero = np.zeros_like(x)
    gx, _ = grad_by_code(
        x, y, volume, h, smoothing, zero, zero, zero, well_balanced=True, correct=False,
        adjoint=adjoint,
    )  # fmt: skip
    reach = smoothing.max()
    interior = (
        (x > x.min() + reach)
        & (x < x.max() - reach)
        & (y > y.min() + reach)
        & (y < y.max() - reach)
    )
    left_front = x < x.min() + 0.5 * S
    ratio_in = gx[interior] / b
    ratio_front = gx[left_front] / b
    # interior: the plain sum is off by the lattice sum of its moment,
    # M_xx = s^2 sum_k (-W'(r_k)/r_k) x_k^2 on a square lattice at l = 2 s (computed below,
    # independently of the code): spiky 0.886, Poly6 1.015; jitter and the varied l move it
    # by a few % (measured medians 0.883 and 0.975).
    k = np.arange(-4, 5)
    kx, ky = (a.ravel().astype(float) for a in np.meshgrid(k, k))
    rk = np.hypot(kx, ky)
    m_xx = sum(-dw_ref(r_, ETA) / r_ * x_ * x_ for r_, x_ in zip(rk, kx, strict=True) if r_ > 0)
    assert m_xx == pytest.approx(lattice_m_xx, abs=1e-4)
    assert np.median(ratio_in) == pytest.approx(m_xx, abs=0.05)
    # front: about half (half a neighbourhood, and a thinner one); measured median 0.39
    # (spiky) and 0.50 (adjoint)
    assert np.all(ratio_front < 0.8)
    assert 0.35 < np.median(ratio_front) < 0.6
    # the corrected value at the same particles is exact
    gxc, _ = grad_by_code(
        x, y, volume, h, smoothing, zero, zero, zero, well_balanced=True, correct=True,
        adjoint=adjoint,
    )  # fmt: skip
    np.testing.assert_allclose(gxc[left_front], b, atol=1e-10)


def test_isolated_particle_slides_down_the_terrain_gradient():
    x = np.array([0.0, 100.0])
    y = np.array([0.0, 0.0])
    one = np.ones(2)
    gx, gy = grad_by_code(
        x, y, one, one, one, np.zeros(2), np.array([0.1, -0.2]), np.array([0.3, 0.0]),
        well_balanced=True, correct=True,
    )  # fmt: skip
    np.testing.assert_array_equal(gx, [0.1, -0.2])
    np.testing.assert_array_equal(gy, [0.3, 0.0])


def test_collinear_neighbours_fall_back_to_the_plain_sum():
    # particles on a line: M is singular (no y extent), the plain sum is used, finite
    x = np.arange(6) * 1.0
    y = np.zeros(6)
    h = 1.0 + 0.1 * x
    v = np.ones(6)
    ell = np.full(6, 2.5)
    zero = np.zeros(6)
    gx, gy = grad_by_code(x, y, v, h, ell, zero, zero, zero, well_balanced=True, correct=True)
    gx_plain, gy_plain = grad_by_code(
        x, y, v, h, ell, zero, zero, zero, well_balanced=True, correct=False
    )
    np.testing.assert_array_equal(gx, gx_plain)
    np.testing.assert_array_equal(gy, 0.0)
    assert np.all(np.isfinite(gx))


@st.composite
def gradient_inputs(draw):
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(1, 70))
    rng = np.random.default_rng(seed)
    box = draw(st.floats(2.0, 25.0))
    x = rng.uniform(0, box, n)
    y = rng.uniform(0, box, n)
    if n > 3 and draw(st.booleans()):
        x[1] = x[0]  # a duplicate: r = 0 must be skipped
        y[1] = y[0]
    volume = rng.uniform(0.5, 10.0, n)
    thickness = rng.uniform(0.2, 8.0, n)
    smoothing = rng.uniform(1.0, 4.0, n)
    tz = rng.uniform(-5, 5, n)
    tgx = rng.uniform(-1, 1, n)
    tgy = rng.uniform(-1, 1, n)
    return x, y, volume, thickness, smoothing, tz, tgx, tgy


@settings(max_examples=120, deadline=None)
@given(gradient_inputs(), st.booleans(), st.booleans(), st.booleans())
def test_surface_gradient_agrees_with_numpy_reference(inputs, well_balanced, correct, adjoint):
    kw = dict(well_balanced=well_balanced, correct=correct, adjoint=adjoint)
    gx, gy = grad_by_code(*inputs, **kw)
    rx, ry = grad_ref(*inputs, **kw)
    scale = 1.0 + np.abs(rx).max() + np.abs(ry).max()
    np.testing.assert_allclose(gx, rx, rtol=1e-10, atol=1e-10 * scale)
    np.testing.assert_allclose(gy, ry, rtol=1e-10, atol=1e-10 * scale)


# --- lubrication velocity --------------------------------------------------------------


def newtonian_mobility_ref(h, tgx, tgy, rho, g, mu):
    """``rho g h^2 / (3 mu)``, times the steep-bed factor ``1 / (1 + |grad H|^2)^2``."""
    return np.where(h > 0, rho * g * h**2 / (3.0 * mu), 0.0) / (1.0 + tgx**2 + tgy**2) ** 2


@settings(max_examples=60, deadline=None)
@given(gradient_inputs(), st.floats(1000.0, 3500.0), st.floats(1.0, 1e8), st.booleans())
def test_mobility_is_the_newtonian_law(inputs, rho, mu, per_particle):
    h, tgx, tgy = inputs[3], inputs[6], inputs[7]
    mu_arr = mu * np.linspace(1.0, 3.0, h.size) if per_particle else mu
    gx, gy, mob = gradient_and_mobility(
        *inputs, well_balanced=True, correct=True, rho=rho, g=G, mu=mu_arr
    )
    np.testing.assert_allclose(mob, newtonian_mobility_ref(h, tgx, tgy, rho, G, mu_arr), rtol=1e-13)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0, 20), st.floats(-2, 2), st.floats(-2, 2)), min_size=1, max_size=40
    ),
    st.floats(1000, 3500),
    st.floats(1.0, 10.0),
    st.floats(1e-1, 1e8),
)
def test_lubrication_velocity_on_flat_ground_is_the_newtonian_law(rows, rho, g, mu):
    # the kernel's mobility on flat ground, then u = -M grad S = -(rho g h^2 / 3 mu) grad S
    h, sx, sy = (np.array(c) for c in zip(*rows, strict=True))
    n = h.size
    m = newtonian_mobility_ref(h, np.zeros(n), np.zeros(n), rho, g, mu)
    ux, uy = lubrication_velocity(sx, sy, m, np.empty(n), np.empty(n))
    np.testing.assert_allclose(ux, -(rho * g * h**2 / (3.0 * mu)) * sx, rtol=1e-13, atol=0)
    np.testing.assert_allclose(uy, -(rho * g * h**2 / (3.0 * mu)) * sy, rtol=1e-13, atol=0)


def test_velocity_hand_value_through_the_kernels():
    # Flat ground, a linear surface h = 2 + 0.1 x on a lattice: grad S = (0.1, 0) exactly,
    # so at h = 2 m: u = -(2500 * 9.81 * 4 / (3 * 1e4)) * 0.1 = -0.327 m/s.
    x, y = jittered_square(12, 1.0, 0.0, seed=0)
    h = 2.0 + 0.1 * (x - x[40])
    zero = np.zeros_like(x)
    gx, gy, mob = gradient_and_mobility(
        x, y, h * 1.0, h, np.full(x.size, 2.0), zero, zero, zero, well_balanced=True, correct=True
    )
    ux, uy = lubrication_velocity(gx, gy, mob, np.empty(x.size), np.empty(x.size))
    assert ux[40] == pytest.approx(-0.327, rel=1e-10)
    assert abs(uy[40]) < 1e-12


def test_steep_bed_slows_the_flow():
    # same surface slope, bed at 45 degrees (|grad H| = 1): the mobility is a quarter
    x, y = jittered_square(8, 1.0, 0.0, seed=0)
    h = np.full(x.size, 3.0)
    zero = np.zeros_like(x)
    one = np.ones_like(x)
    _, _, flat = gradient_and_mobility(x, y, h, h, 2 * one, zero, zero, zero,
                                       well_balanced=True, correct=True)  # fmt: skip
    _, _, steep = gradient_and_mobility(x, y, h, h, 2 * one, x.copy(), one, zero,
                                        well_balanced=True, correct=True)  # fmt: skip
    np.testing.assert_allclose(steep, 0.25 * flat, rtol=1e-14)


# --- viscosity-kernel velocity smoothing --------------------------------------------------


def smooth_by_code(x, y, volume, thickness, smoothing, ux, uy, strength):
    cl, cargs = _cells(x, y, smoothing)
    o = cl.order
    n = x.size
    ox, oy = smooth_velocity(
        x[o], y[o], volume[o], thickness[o], smoothing[o], ux[o], uy[o], *cargs, strength,
        np.empty(n), np.empty(n),
    )  # fmt: skip
    return _unpermute(o, ox, oy)


def smooth_ref(x, y, volume, thickness, smoothing, ux, uy, strength):
    r = np.hypot(x[None, :] - x[:, None], y[None, :] - y[:, None])
    lij = 0.5 * (smoothing[:, None] + smoothing[None, :])
    w = (volume / thickness)[None, :] * np.where(r < lij, 40.0 / (np.pi * lij**5) * (lij - r), 0.0)
    avg_x = (w * ux[None, :]).sum(1) / w.sum(1)
    avg_y = (w * uy[None, :]).sum(1) / w.sum(1)
    return (1 - strength) * ux + strength * avg_x, (1 - strength) * uy + strength * avg_y


def test_smoothing_strength_zero_is_the_identity(cloud):
    x, y, area, smoothing = cloud
    volume = 5.0 * area
    rng = np.random.default_rng(3)
    ux, uy = rng.normal(size=(2, x.size))
    h = np.full(x.size, 5.0)
    ox, oy = smooth_by_code(x, y, volume, h, smoothing, ux, uy, 0.0)
    np.testing.assert_array_equal(ox, ux)
    np.testing.assert_array_equal(oy, uy)


def test_smoothing_strength_one_preserves_a_uniform_velocity(cloud):
    x, y, area, smoothing = cloud
    h = np.random.default_rng(4).uniform(1, 9, x.size)
    volume = area * h
    ux = np.full(x.size, 0.37)
    uy = np.full(x.size, -1.2)
    ox, oy = smooth_by_code(x, y, volume, h, smoothing, ux, uy, 1.0)
    np.testing.assert_allclose(ox, 0.37, rtol=1e-14)
    np.testing.assert_allclose(oy, -1.2, rtol=1e-14)


@settings(max_examples=80, deadline=None)
@given(gradient_inputs(), st.floats(0.0, 1.0))
def test_smooth_velocity_agrees_with_numpy_reference(inputs, strength):
    x, y, volume, thickness, smoothing, tz, tgx, tgy = inputs
    ox, oy = smooth_by_code(x, y, volume, thickness, smoothing, tgx, tgy, strength)
    rx, ry = smooth_ref(x, y, volume, thickness, smoothing, tgx, tgy, strength)
    np.testing.assert_allclose(ox, rx, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(oy, ry, rtol=1e-12, atol=1e-14)


# --- time-step limits ------------------------------------------------------------------


def step_limits_ref(ell, h, ux, uy, mob, wave_g, k=1.0):
    speed = k * np.hypot(ux, uy) + np.sqrt(wave_g * h)
    d = mob * h
    with np.errstate(divide="ignore"):
        adv = np.where(speed > 0, ell / speed, np.inf)
        dif = np.where(d > 0, ell * ell / d, np.inf)
    i_adv = int(np.argmin(adv)) if np.isfinite(adv).any() else -1
    i_dif = int(np.argmin(dif)) if np.isfinite(dif).any() else -1
    return adv.min(), dif.min(), i_adv, i_dif


@settings(max_examples=150, deadline=None)
@given(
    st.integers(1, 60),
    st.integers(0, 2**32 - 1),
    st.floats(0.0, 1.0),
    st.sampled_from([0.0, 9.81]),
    st.sampled_from([1.0, 3.0]),
)
def test_step_limits_agree_with_numpy_reference(n, seed, frac_still, wave_g, k):
    rng = np.random.default_rng(seed)
    ell = rng.uniform(0.5, 5.0, n)
    h = rng.uniform(0.01, 10.0, n)
    ux = rng.normal(size=n)
    uy = rng.normal(size=n)
    mob = rng.uniform(0.0, 100.0, n)
    still = rng.random(n) < frac_still
    ux[still] = 0.0
    uy[still] = 0.0
    mob[still] = 0.0
    got = step_limits(ell, h, ux, uy, mob, wave_g, k)
    r_adv, r_dif, ri_adv, ri_dif = step_limits_ref(ell, h, ux, uy, mob, wave_g, k)
    assert got[0] == pytest.approx(r_adv, rel=1e-14)
    assert got[1] == pytest.approx(r_dif, rel=1e-14)
    assert got[2:] == (ri_adv, ri_dif)


def test_step_limits_nothing_moves():
    z = np.zeros(3)
    adv, dif, i_adv, i_dif = step_limits(np.ones(3), np.ones(3), z, z, z, 0.0)
    assert adv == np.inf and dif == np.inf and i_adv == -1 and i_dif == -1


def test_step_limits_hand_values():
    ell = np.array([2.0, 1.0])
    h = np.array([2.0, 1.0])
    ux = np.array([1.0, 0.0])
    uy = np.array([0.0, 0.25])
    mob = np.array([4.0, 0.5])
    # l/|u| = 2, 4 ; D = M h = 8, 0.5 ; l^2/D = 0.5, 2
    assert step_limits(ell, h, ux, uy, mob, 0.0) == (2.0, 0.5, 0, 0)
    # with gravity waves c = sqrt(g h), g = 2: l/(|u| + c) = 2/(1 + 2) and 1/(0.25 + sqrt 2)
    adv, _, i_adv, _ = step_limits(ell, h, ux, uy, mob, 2.0)
    assert adv == pytest.approx(1.0 / (0.25 + math.sqrt(2.0)), rel=1e-14) and i_adv == 1
    # the kinematic wave, k = 3: l/(3 |u|) = 2/3 and 4/3
    adv, _, i_adv, _ = step_limits(ell, h, ux, uy, mob, 0.0, 3.0)
    assert adv == pytest.approx(2.0 / 3.0, rel=1e-14) and i_adv == 0


# --- the separation push ---------------------------------------------------------------------


def lattice(n, s):
    """An ``n x n`` square lattice of spacing ``s`` (m), flattened."""
    g = s * np.arange(n, dtype=float)
    xx, yy = np.meshgrid(g, g)
    return xx.ravel(), yy.ravel()


def push_by_code(x, y, volume, thickness, smoothing, alpha):
    """The push ``surface_gradient`` returns, in the caller's order (flat terrain)."""
    cl, cargs = _cells(x, y, smoothing)
    o = cl.order
    n = x.size
    z = np.zeros(n)
    gx, gy, mob, px, py = (np.empty(n) for _ in range(5))
    surface_gradient(
        x[o], y[o], volume[o], thickness[o], smoothing[o], z, z, z, *cargs, True, True, True,
        gx, gy, 0, RHO, G, np.array([MU]), np.zeros(1), mob, alpha, 1.0, px, py,
    )  # fmt: skip
    return _unpermute(o, px, py)


def test_separation_push_hand_values():
    # areas 1 m2 each (reference 9): s_ij = 1, alpha 0.5 -> d_min 0.5; a pair 0.2 m apart overlaps by
    # 0.3 m and i moves a quarter of it away from j
    px, py = separation_push(0, 1, 0.2, 0.0, 0.04, 1.0, 1.0, 0.5, 9.0)
    assert px == pytest.approx(-0.075, rel=1e-14) and py == 0.0
    # areas 4 and 3 (reference 9): s_ij = sqrt(3); along y, 0.5 m apart: overlap 0.5 sqrt(3) - 0.5
    px, py = separation_push(0, 1, 0.0, -0.5, 0.25, 4.0, 3.0, 0.5, 9.0)
    assert px == 0.0 and py == pytest.approx(0.25 * (0.5 * math.sqrt(3.0) - 0.5), rel=1e-14)
    # a thin front column (area 100) next to a reference one (area 4): the reference spacing
    px, py = separation_push(0, 1, 0.5, 0.0, 0.25, 100.0, 100.0, 0.5, 4.0)
    assert px == pytest.approx(-0.25 * (1.0 - 0.5), rel=1e-14) and py == 0.0
    # at or beyond the minimum separation: nothing
    assert separation_push(0, 1, 0.5, 0.0, 0.25, 1.0, 1.0, 0.5, 9.0) == (0.0, 0.0)
    assert separation_push(0, 1, 0.9, 0.0, 0.81, 1.0, 1.0, 0.5, 9.0) == (0.0, 0.0)


def test_coincident_particles_part_in_opposite_directions():
    a = separation_push(3, 7, 0.0, 0.0, 0.0, 4.0, 4.0, 0.5, 9.0)
    b = separation_push(7, 3, 0.0, 0.0, 0.0, 4.0, 4.0, 0.5, 9.0)
    assert a[0] == -b[0] and a[1] == -b[1]
    assert math.hypot(*a) == pytest.approx(0.25 * 0.5 * 2.0, rel=1e-14)  # a quarter of d_min


def test_push_from_the_gradient_pass_is_equal_and_opposite_and_off_at_zero():
    rng = np.random.default_rng(4)
    x, y = lattice(9, 1.0)
    x = x + rng.uniform(-0.05, 0.05, x.size)
    y = y + rng.uniform(-0.05, 0.05, x.size)
    x[0], y[0] = x[1] + 0.1, y[1]  # one close pair, 0.1 m apart
    volume = np.ones(x.size)
    thickness = np.ones(x.size)  # areas 1 m2: the lattice's own spacing
    smoothing = np.full(x.size, 2.0)
    px, py = push_by_code(x, y, volume, thickness, smoothing, 0.5)
    pair = np.zeros(x.size, dtype=bool)
    pair[:2] = True
    # the pair moves apart, symmetrically, by a quarter of its 0.4 m overlap each
    np.testing.assert_allclose([px[0], px[1]], [0.1, -0.1], rtol=1e-12)
    np.testing.assert_allclose(py[:2], 0.0, atol=1e-15)
    # every other particle is more than half a spacing from its neighbours: left alone
    assert np.all(px[~pair] == 0.0) and np.all(py[~pair] == 0.0)
    px0, py0 = push_by_code(x, y, volume, thickness, smoothing, 0.0)
    assert np.all(px0 == 0.0) and np.all(py0 == 0.0)


def pushes_by_numpy(x, y, area, alpha, area_ref):
    """All pairs: each particle moves a quarter of the overlap ``alpha s_ij - r`` away from
    every neighbour closer than ``alpha s_ij``, ``s_ij = sqrt(min(A_i, A_j, A_ref))``; the sum is
    capped at a quarter of ``sqrt(min(A_i, A_ref))``."""
    rx = x[None, :] - x[:, None]
    ry = y[None, :] - y[:, None]
    r = np.hypot(rx, ry)
    d_min = alpha * np.sqrt(np.minimum(np.minimum(area[:, None], area[None, :]), area_ref))
    near = (r < d_min) & (r > 0.0)
    f = np.where(near, -0.25 * (d_min - r) / np.where(near, r, 1.0), 0.0)
    px, py = (f * rx).sum(axis=1), (f * ry).sum(axis=1)
    p = np.hypot(px, py)
    cap = 0.25 * np.sqrt(np.minimum(area, area_ref))
    scale = np.where(p > cap, cap / np.where(p > 0.0, p, 1.0), 1.0)
    return px * scale, py * scale


@settings(max_examples=25, deadline=None)
@given(
    st.integers(2, 60),
    st.floats(0.1, 0.9),
    st.integers(0, 2**31 - 1),
)
def test_pushes_from_given_areas_match_all_pairs(n, alpha, seed):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 6.0, n)
    y = rng.uniform(0.0, 6.0, n)
    area = rng.uniform(0.2, 6.0, n)
    area_ref = 4.0
    cl = build_cell_list(x, y, alpha * math.sqrt(area_ref))
    o = cl.order
    px, py = separation_pushes(
        x[o], y[o], area[o], cl.cell_start, cl.x_min, cl.y_min, cl.cell_size, cl.n_cx,
        cl.n_cy, alpha, area_ref, np.empty(n), np.empty(n),
    )  # fmt: skip
    px, py = _unpermute(o, px, py)
    ex, ey = pushes_by_numpy(x, y, area, alpha, area_ref)
    np.testing.assert_allclose(px, ex, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(py, ey, rtol=1e-12, atol=1e-14)


def test_pushes_from_given_areas_part_a_crowd_the_gradient_pass_keeps():
    """A crowd of even density: spaced by its own SPH thickness (areas V/h of the crowd) no
    pair is closer than 0.9 spacings, and the gradient pass leaves it; spaced by a thickness four
    times smaller (the lava around it), the crowd's edge is pushed outwards."""
    x, y = lattice(6, 0.5)
    n = x.size
    volume = np.full(n, 0.25)
    thickness = np.ones(n)  # areas 0.25 m2: the crowd's own spacing of 0.5 m
    smoothing = np.full(n, 1.0)
    px, py = push_by_code(x, y, volume, thickness, smoothing, 0.9)
    # 0.5 m apart against 0.9 * 0.5 = 0.45 m: left alone
    assert np.all(px == 0.0) and np.all(py == 0.0)
    area = volume / 0.25  # 1 m2: a spacing of 1 m, so pairs 0.5 m apart are within 0.9 m
    cl = build_cell_list(x, y, 0.9 * 1.0)
    o = cl.order
    qx, qy = separation_pushes(
        x[o], y[o], area[o], cl.cell_start, cl.x_min, cl.y_min, cl.cell_size, cl.n_cx,
        cl.n_cy, 0.9, 4.0, np.empty(n), np.empty(n),
    )  # fmt: skip
    qx, qy = _unpermute(o, qx, qy)
    edge = (x == 0.0) | (x == 2.5) | (y == 0.0) | (y == 2.5)
    assert np.all(np.hypot(qx, qy)[edge] > 0.0)
    # the crowd spreads: every edge particle moves outwards, away from the centre
    cx = cy = 1.25
    assert np.all(((x - cx) * qx + (y - cy) * qy)[edge] > 0.0)
    # pairwise equal and opposite: the crowd's centroid stays
    assert abs(qx.sum()) < 1e-12 and abs(qy.sum()) < 1e-12


def test_reduced_reynolds_hand_values():
    # Re* = 3 |u| M / (g l): (3 * 5 * 2 / (10 * 1), 3 * 0 ..., 3 * 1 * 1 / (10 * 2))
    ux = np.array([3.0, 0.0, 1.0])
    uy = np.array([4.0, 0.0, 0.0])
    mob = np.array([2.0, 7.0, 1.0])
    ell = np.array([1.0, 1.0, 2.0])
    vol = np.array([1.0, 2.0, 5.0])
    re, i, share = reduced_reynolds(ux, uy, mob, ell, vol, 10.0, 1.0)
    assert re == pytest.approx(3.0, rel=1e-14) and i == 0
    assert share == pytest.approx(1.0 / 8.0, rel=1e-14)  # only the first (1 m3 of 8) above 1
    assert reduced_reynolds(ux, uy, mob, ell, vol, 10.0, 0.1)[2] == pytest.approx(6.0 / 8.0)
    z = np.zeros(0)
    assert reduced_reynolds(z, z, z, z, z, 10.0, 1.0) == (0.0, -1, 0.0)


@pytest.mark.parametrize("per_particle_viscosity", [False, True])
def test_column_mobility_is_the_lubrication_law_with_the_steep_slope_factor(
    per_particle_viscosity,
):
    """``M = rho g h^2 / (3 mu) / (1 + |grad H|^2)^2`` by hand, and the gradient kernel's value."""
    from lavahazard.sph.motion import column_mobility

    rng = np.random.default_rng(4)
    n = 60
    x, y = rng.uniform(0.0, 30.0, n), rng.uniform(0.0, 30.0, n)
    thickness = rng.uniform(0.05, 12.0, n)
    thickness[3] = 0.0
    tgx, tgy = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n)
    mu = rng.uniform(1e2, 1e6, n) if per_particle_viscosity else np.array([MU])
    got = column_mobility(thickness, tgx, tgy, 0, RHO, G, mu, np.zeros(1), np.empty(n))
    expected = RHO * G * thickness**2 / (3.0 * mu) / (1.0 + tgx**2 + tgy**2) ** 2
    np.testing.assert_allclose(got, expected, rtol=1e-13)
    assert got[3] == 0.0
    smoothing = np.full(n, 8.0)
    _, _, mob = gradient_and_mobility(
        x, y, np.full(n, 4.0), np.maximum(thickness, 1e-3), smoothing, np.zeros(n), tgx, tgy,
        well_balanced=True, correct=True, mu=mu,
    )  # fmt: skip
    wet = thickness > 0.0
    np.testing.assert_allclose(got[wet], mob[wet], rtol=1e-12)
