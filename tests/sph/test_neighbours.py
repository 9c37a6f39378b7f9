"""Tests of lavahazard.sph.neighbours: the cell list and the fixed-radius pair search.

The reference is brute force over all pairs: ``(i, j)``, ``i != j``, with
``|x_i - x_j| < max(radius_i, radius_j)``. Hypothesis draws particle sets that stress the
binning: positions that are integer multiples of the cell size (on cell edges, and the
grid border), duplicated particles, a single particle.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lavahazard.sph.neighbours import CELL_FRACTION, build_cell_list, cells_within, neighbour_pairs


def brute_force_pairs(x, y, radius):
    """Set of index pairs (original order) closer than the larger of the two radii."""
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    r = np.maximum(radius[:, None], radius[None, :])
    close = dx * dx + dy * dy < r * r
    np.fill_diagonal(close, False)
    i, j = np.nonzero(close)
    return set(zip(i.tolist(), j.tolist(), strict=True))


def cell_list_pairs(x, y, radius, cell_size):
    """The pairs the cell list finds, mapped back to the original particle indices."""
    cl = build_cell_list(x, y, cell_size)
    o = cl.order
    pairs = neighbour_pairs(
        x[o], y[o], radius[o], cl.cell_start, cl.x_min, cl.y_min, cl.cell_size, cl.n_cx, cl.n_cy
    )
    found = [(int(o[a]), int(o[b])) for a, b in pairs]
    assert len(found) == len(set(found)), "a pair was reported twice"
    return set(found)


def check_cell_list(x, y, cell_size):
    cl = build_cell_list(x, y, cell_size)
    n = x.shape[0]
    assert sorted(cl.order.tolist()) == list(range(n)), "order is not a permutation"
    assert cl.cell_start[0] == 0 and cl.cell_start[-1] == n
    assert np.all(np.diff(cl.cell_start) >= 0)
    assert cl.cell_start.shape == (cl.n_cx * cl.n_cy + 1,)
    # every particle lies inside (or on the edge of) the cell it was sorted into
    cell_of = np.repeat(np.arange(cl.n_cx * cl.n_cy), np.diff(cl.cell_start))
    lo_x = cl.x_min + (cell_of % cl.n_cx) * cl.cell_size
    lo_y = cl.y_min + (cell_of // cl.n_cx) * cl.cell_size
    xs, ys = x[cl.order], y[cl.order]
    tol = 1e-9 * cl.cell_size
    assert np.all(xs >= lo_x - tol) and np.all(xs <= lo_x + cl.cell_size + tol)
    assert np.all(ys >= lo_y - tol) and np.all(ys <= lo_y + cl.cell_size + tol)


cell_sizes = st.sampled_from([0.1, 0.7, 1.0, 2.0, 3.3])


@st.composite
def particle_sets(draw):
    """Random sets mixing free positions, cell-edge positions and duplicates."""
    cell = draw(cell_sizes)
    n_free = draw(st.integers(0, 40))
    n_edge = draw(st.integers(0, 30))
    coord = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
    free = draw(st.lists(st.tuples(coord, coord), min_size=n_free, max_size=n_free))
    # on cell edges: integer multiples of the cell size (the grid origin is x.min())
    ints = st.integers(-6, 6)
    edge = draw(st.lists(st.tuples(ints, ints), min_size=n_edge, max_size=n_edge))
    pts = [(float(a), float(b)) for a, b in free] + [(a * cell, b * cell) for a, b in edge]
    if not pts:
        pts = [(draw(coord), draw(coord))]
    n_dup = draw(st.integers(0, min(10, len(pts))))
    pts += draw(st.lists(st.sampled_from(pts), min_size=n_dup, max_size=n_dup))
    x = np.array([p[0] for p in pts])
    y = np.array([p[1] for p in pts])
    # radii up to 4 cell sizes, often exactly one (cells may be smaller than the reach: the
    # solver's are CELL_FRACTION of the largest radius)
    frac = draw(
        st.lists(
            st.one_of(st.just(1.0), st.just(1.0 / CELL_FRACTION), st.floats(0.05, 4.0)),
            min_size=len(pts),
            max_size=len(pts),
        )
    )
    radius = cell * np.array(frac)
    return x, y, radius, cell


@settings(max_examples=300, deadline=None)
@given(particle_sets())
def test_pairs_agree_with_brute_force(data):
    x, y, radius, cell = data
    check_cell_list(x, y, cell)
    assert cell_list_pairs(x, y, radius, cell) == brute_force_pairs(x, y, radius)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.integers(0, 8), min_size=2, max_size=60),
    st.lists(st.integers(0, 8), min_size=2, max_size=60),
    cell_sizes,
)
def test_lattice_on_cell_edges_radius_equal_to_cell(ix, iy, cell):
    # Every particle exactly on a cell corner, radius = cell size: the nearest lattice
    # neighbours (distance = cell) are NOT pairs (strict <), diagonal ones neither;
    # duplicates (distance 0) are.
    m = min(len(ix), len(iy))
    x = np.array(ix[:m], float) * cell
    y = np.array(iy[:m], float) * cell
    radius = np.full(m, cell)
    assert cell_list_pairs(x, y, radius, cell) == brute_force_pairs(x, y, radius)


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.integers(0, 8), min_size=2, max_size=60),
    st.lists(st.integers(0, 8), min_size=2, max_size=60),
    cell_sizes,
)
def test_lattice_on_cell_edges_radius_just_above_spacing(ix, iy, cell):
    # Same positions, lattice spacing 0.999 cell: the four lattice neighbours are pairs,
    # and some of them sit across a cell border from the particle.
    m = min(len(ix), len(iy))
    s = 0.999 * cell
    x = np.array(ix[:m], float) * s
    y = np.array(iy[:m], float) * s
    radius = np.full(m, cell)
    assert cell_list_pairs(x, y, radius, cell) == brute_force_pairs(x, y, radius)


def test_single_particle():
    x = np.array([3.0])
    y = np.array([-1.0])
    cl = build_cell_list(x, y, 1.0)
    assert cl.order.tolist() == [0]
    assert (cl.n_cx, cl.n_cy) == (1, 1)
    assert cell_list_pairs(x, y, np.array([1.0]), 1.0) == set()


def test_no_particle():
    cl = build_cell_list(np.empty(0), np.empty(0), 1.0)
    assert cl.order.shape == (0,)
    assert cl.cell_start.tolist() == [0, 0]


def test_duplicates_are_neighbours_of_each_other():
    x = np.array([1.0, 1.0, 1.0, 5.0])
    y = np.array([2.0, 2.0, 2.0, 2.0])
    pairs = cell_list_pairs(x, y, np.full(4, 1.0), 1.0)
    assert pairs == {(a, b) for a in range(3) for b in range(3) if a != b}


def test_particles_at_the_grid_border():
    # The extreme particles (x.max(), y.max()) sit on the far edge of the last cell;
    # a pair straddling the border of the grid is found, in both directions.
    cell = 2.0
    x = np.array([0.0, 10.0, 10.0, 8.5, 0.0])
    y = np.array([0.0, 10.0, 8.5, 10.0, 1.9])
    cl = build_cell_list(x, y, cell)
    assert cl.n_cx == 6 and cl.n_cy == 6  # 10 / 2 = 5 whole cells, the far edge in a 6th
    got = cell_list_pairs(x, y, np.full(5, cell), cell)
    assert got == {(0, 4), (4, 0), (1, 2), (2, 1), (1, 3), (3, 1)}
    assert got == brute_force_pairs(x, y, np.full(5, cell))


def test_different_radii_use_the_larger():
    # distance 1.5: the pair is found because one particle has radius 2, whichever is i
    x = np.array([0.0, 1.5])
    y = np.array([0.0, 0.0])
    assert cell_list_pairs(x, y, np.array([0.5, 2.0]), 2.0) == {(0, 1), (1, 0)}


@pytest.mark.parametrize("n", [500, 3000])
def test_random_cloud_agrees_with_brute_force(n):
    rng = np.random.default_rng(n)
    x = rng.uniform(-50, 50, n)
    y = rng.uniform(0, 30, n)
    radius = rng.uniform(0.5, 2.0, n)
    assert cell_list_pairs(x, y, radius, 2.0) == brute_force_pairs(x, y, radius)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-50.0, 50.0),
    st.floats(-50.0, 50.0),
    st.floats(0.0, 30.0),
    st.integers(1, 6),
    st.integers(1, 6),
)
def test_cells_within_is_clamped_to_the_grid(px, py, reach, n_cx, n_cy):
    # 0 <= lo <= hi <= n, also for a query far outside the grid (then the range is empty), so
    # cell_start[row + lo] .. cell_start[row + hi] never leaves its row
    gx_lo, gx_hi, gy_lo, gy_hi = cells_within(px, py, reach, 0.0, 0.0, 1.5, n_cx, n_cy)
    assert 0 <= gx_lo <= gx_hi <= n_cx and 0 <= gy_lo <= gy_hi <= n_cy
    # and the ranges are the cells whose square meets the disc's bounding box
    for gx in range(n_cx):
        meets = gx * 1.5 <= px + reach and (gx + 1) * 1.5 > px - reach
        assert (
            meets == (gx_lo <= gx < gx_hi)
            or abs(px - reach - gx * 1.5) < 1e-9
            or abs(px + reach - (gx + 1) * 1.5) < 1e-9
        )
