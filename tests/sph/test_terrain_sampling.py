"""Tests of lavahazard.sph.terrain_sampling: bilinear sampling, node gradients, the outside mask.

Independent references: fields whose interpolant or differences are known exactly
(bilinear, planar, quadratic), scipy's RegularGridInterpolator for bilinear sampling of a
random field, the truncation order of the forward difference, and hand-placed points
around a closed node.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from lavahazard.sph.terrain_sampling import (
    outside_mask,
    sample_elevation,
    sample_terrain,
    terrain_gradient,
)

X0, Y0, DX = 100.0, -50.0, 2.5
N_ROWS, N_COLS = 7, 9


def node_coords(n_rows=N_ROWS, n_cols=N_COLS, x0=X0, y0=Y0, dx=DX):
    """Node x, y (row 0 at the south, at y0), shape (n_rows, n_cols)."""
    x = x0 + np.arange(n_cols) * dx
    y = y0 + np.arange(n_rows) * dx
    return np.meshgrid(x, y)


def bilinear_field(x, y):
    return 3.0 + 0.2 * (x - X0) - 0.7 * (y - Y0) + 0.05 * (x - X0) * (y - Y0)


def sample(x, y, z, gx=None, gy=None, x0=X0, y0=Y0, dx=DX):
    gx = np.zeros_like(z) if gx is None else gx
    gy = np.zeros_like(z) if gy is None else gy
    n = x.size
    return sample_terrain(x, y, z, gx, gy, x0, y0, dx, np.empty(n), np.empty(n), np.empty(n))


inside_x = st.floats(X0, X0 + (N_COLS - 1) * DX)
inside_y = st.floats(Y0, Y0 + (N_ROWS - 1) * DX)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(inside_x, inside_y), min_size=1, max_size=50))
def test_bilinear_sampling_is_exact_for_a_bilinear_field(points):
    px = np.array([p[0] for p in points])
    py = np.array([p[1] for p in points])
    nx, ny = node_coords()
    z = bilinear_field(nx, ny)
    # the gradient slots get other bilinear fields, to check each is sampled on its own
    gx = 2.0 * z - 1.0
    gy = -z
    oz, ogx, ogy = sample(px, py, z, gx, gy)
    exact = bilinear_field(px, py)
    np.testing.assert_allclose(oz, exact, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ogx, 2.0 * exact - 1.0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ogy, -exact, rtol=1e-12, atol=1e-12)


def test_sampling_at_nodes_and_raster_corners_returns_node_values():
    nx, ny = node_coords()
    z = np.random.default_rng(0).normal(size=nx.shape)
    oz, _, _ = sample(nx.ravel(), ny.ravel(), z)
    np.testing.assert_allclose(oz, z.ravel(), rtol=0, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.tuples(inside_x, inside_y), min_size=1, max_size=50))
def test_sampling_agrees_with_scipy_bilinear(seed, points):
    """Both samplers against SciPy's bilinear interpolant; ``sample_elevation`` (the grid
    step's bed) bit for bit the elevation ``sample_terrain`` gives (outside points clamped
    alike)."""
    z = np.random.default_rng(seed).normal(size=(N_ROWS, N_COLS))
    xs = X0 + np.arange(N_COLS) * DX
    ys = Y0 + np.arange(N_ROWS) * DX
    ref = RegularGridInterpolator((ys, xs), z, method="linear")
    px = np.array([p[0] for p in points])
    py = np.array([p[1] for p in points])
    expected = ref(np.column_stack([py, px]))
    oz, _, _ = sample(px, py, z)
    np.testing.assert_allclose(oz, expected, rtol=1e-12, atol=1e-12)
    oz = sample_elevation(px, py, z, X0, Y0, DX, np.empty(px.size))
    np.testing.assert_allclose(oz, expected, rtol=1e-12, atol=1e-12)
    far_x, far_y = np.append(px, X0 - 10.0), np.append(py, Y0 + 99.0)
    np.testing.assert_array_equal(
        sample_elevation(far_x, far_y, z, X0, Y0, DX, np.empty(far_x.size)),
        sample(far_x, far_y, z)[0],
    )


def test_sampling_outside_clamps_to_the_edge():
    nx, ny = node_coords()
    z = bilinear_field(nx, ny)
    x_far = X0 + (N_COLS - 1) * DX
    px = np.array([X0 - 10.0, x_far + 10.0])
    py = np.array([Y0 + DX, Y0 + DX])
    oz, _, _ = sample(px, py, z)
    np.testing.assert_allclose(oz, [z[1, 0], z[1, -1]], atol=1e-12)


# --- node gradients -------------------------------------------------------------------


def quadratic(x, y):
    z = 10.0 + 0.3 * x - 0.2 * y + 0.01 * x * x - 0.02 * x * y + 0.015 * y * y
    return z, 0.3 + 0.02 * x - 0.02 * y, -0.2 - 0.02 * x + 0.03 * y


def test_central_gradient_exact_for_a_quadratic_in_the_interior():
    nx, ny = node_coords(12, 15)
    z, ex, ey = quadratic(nx, ny)
    gx, gy = terrain_gradient(z, DX, "central")
    np.testing.assert_allclose(gx[1:-1, 1:-1], ex[1:-1, 1:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(gy[1:-1, 1:-1], ey[1:-1, 1:-1], rtol=0, atol=1e-12)
    # gx is centred along x for every row (the edge rows too), likewise gy along y
    np.testing.assert_allclose(gx[:, 1:-1], ex[:, 1:-1], atol=1e-12)
    np.testing.assert_allclose(gy[1:-1, :], ey[1:-1, :], atol=1e-12)


@pytest.mark.parametrize("scheme", ["central", "forward", "sobel"])
def test_orientation_row_zero_is_south(scheme):
    # z grows northwards (with the row index) and eastwards (with the column index)
    nx, ny = node_coords()
    z = 0.1 * nx + 0.4 * ny
    gx, gy = terrain_gradient(z, DX, scheme)
    assert gx[3, 4] == pytest.approx(0.1, rel=1e-12)
    assert gy[3, 4] == pytest.approx(0.4, rel=1e-12)


def forward_error(dx, f, fx, fy):
    """Max gradient error of the forward scheme at the nodes common to every dx."""
    n = int(round(40.0 / dx)) + 1
    x = np.arange(n) * dx
    gxx, gyy = np.meshgrid(x, x)
    gx, gy = terrain_gradient(f(gxx, gyy), dx, "forward")
    step = int(round(4.0 / dx))  # nodes at multiples of 4 m
    sl = (slice(0, -1, step), slice(0, -1, step))
    return max(np.abs(gx - fx(gxx, gyy))[sl].max(), np.abs(gy - fy(gxx, gyy))[sl].max())


def test_forward_gradient_is_first_order():
    # quadratic: the forward error is exactly a dx (a = curvature/2), so it halves exactly
    q = (lambda x, y: 0.01 * x * x + 0.02 * y * y, lambda x, y: 0.02 * x, lambda x, y: 0.04 * y)
    errs = [forward_error(dx, *q) for dx in (2.0, 1.0, 0.5)]
    assert errs[0] == pytest.approx(0.02 * 2.0, rel=1e-9)
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=1e-9)
    assert errs[1] / errs[2] == pytest.approx(2.0, rel=1e-9)
    # a smooth non-polynomial field: the ratio tends to 2
    k = 2 * np.pi / 40.0
    w = (
        lambda x, y: np.sin(k * x) * np.cos(k * y),
        lambda x, y: k * np.cos(k * x) * np.cos(k * y),
        lambda x, y: -k * np.sin(k * x) * np.sin(k * y),
    )
    errs = [forward_error(dx, *w) for dx in (2.0, 1.0, 0.5)]
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(2.0, rel=0.03)


@pytest.mark.parametrize("scheme", ["central", "forward", "sobel"])
def test_gradient_exact_for_a_plane_in_the_interior(scheme):
    nx, ny = node_coords(10, 11)
    z = 40.0 - 0.35 * nx + 0.12 * ny
    gx, gy = terrain_gradient(z, DX, scheme)
    np.testing.assert_allclose(gx[1:-1, 1:-1], -0.35, rtol=1e-12)
    np.testing.assert_allclose(gy[1:-1, 1:-1], 0.12, rtol=1e-12)


@pytest.mark.parametrize("scheme", ["central", "forward", "sobel"])
def test_gradient_exact_for_a_plane_on_the_edge_nodes(scheme):
    # Sobel with mode="nearest" alone halves the normal slope on the outermost rows and
    # columns (the reflected neighbour repeats the edge value); found by this test and
    # fixed in fdaa370 with one-sided differences there.
    nx, ny = node_coords(10, 11)
    z = 40.0 - 0.35 * nx + 0.12 * ny
    gx, gy = terrain_gradient(z, DX, scheme)
    np.testing.assert_allclose(gx, -0.35, rtol=1e-12)
    np.testing.assert_allclose(gy, 0.12, rtol=1e-12)


def test_unknown_scheme_is_refused():
    with pytest.raises(ValueError, match="sobel"):
        terrain_gradient(np.zeros((3, 3)), 1.0, "upwind")


# --- outside mask ---------------------------------------------------------------------


def mask(px, py, closed, x0=X0, y0=Y0, dx=DX):
    px = np.asarray(px, float)
    py = np.asarray(py, float)
    return outside_mask(px, py, closed, x0, y0, dx, np.empty(px.size, dtype=np.bool_))


def test_outside_mask_flags_points_off_the_raster():
    closed = np.zeros((N_ROWS, N_COLS), dtype=bool)
    x1 = X0 + (N_COLS - 1) * DX
    y1 = Y0 + (N_ROWS - 1) * DX
    eps = 1e-9
    px = [X0, x1, X0 + 3.0, X0 - eps, x1 + eps, X0 + 3.0, X0 + 3.0, np.nan]
    py = [Y0, y1, Y0 + 3.0, Y0 + 3.0, Y0 + 3.0, Y0 - eps, y1 + eps, Y0]
    # corners and edges themselves are inside; a hair beyond is outside; NaN is outside
    assert mask(px, py, closed).tolist() == [False, False, False, True, True, True, True, True]


def test_outside_mask_flags_points_nearest_a_closed_node():
    closed = np.zeros((N_ROWS, N_COLS), dtype=bool)
    r, c = 3, 4
    closed[r, c] = True
    xc, yc = X0 + c * DX, Y0 + r * DX
    h = 0.49 * DX
    px = [xc, xc + h, xc - h, xc, xc, xc + h, xc + 0.51 * DX, xc, xc - 0.51 * DX]
    py = [yc, yc, yc, yc + h, yc - h, yc - h, yc, yc + 0.51 * DX, yc]
    assert mask(px, py, closed).tolist() == [True] * 6 + [False] * 3


def test_outside_mask_on_landlab_closed_boundary():
    from lavahazard.terrain import flat, terrain_arrays

    grid = flat(shape=(5, 6), spacing=10.0)
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    ta = terrain_arrays(grid)
    assert ta.closed[0].all() and not ta.closed[1:-1, 1:-1].any()
    out = mask([25.0, 25.0, 3.0], [25.0, 3.0, 25.0], ta.closed, ta.x0, ta.y0, ta.dx)
    assert out.tolist() == [False, True, True]
