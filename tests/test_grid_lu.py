"""The grid systems' sparse LU (lavahazard.grid_lu) against SciPy's, and its nested dissection."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from hypothesis import given, settings
from hypothesis import strategies as st

import lavahazard.lubrication_grid as lg
from lavahazard import grid_lu


def _five_point(mask, rng, advection=True, identity=True):
    """A conservative five-point system on the cells of ``mask``: ``I + A`` or ``A``.

    Each face carries diffusion of mobility ``w`` (10^-8 to 10^3, as on a cooling flow) and,
    with ``advection``, an upwind flux out of its lower cell: the columns of ``A`` sum to zero,
    its off-diagonal entries are non-positive (an M-matrix once the identity is added, or
    a singular Laplacian without it).
    """
    n_rows, n_cols = mask.shape
    cells = np.flatnonzero(mask)
    unknown = np.full(mask.size, -1)
    unknown[cells] = np.arange(cells.size)
    r, c, v = [], [], []
    for k in cells:
        row, col = divmod(k, n_cols)
        for nb in ((row * n_cols + col + 1) if col + 1 < n_cols else -1,
                   ((row + 1) * n_cols + col) if row + 1 < n_rows else -1):  # fmt: skip
            if nb < 0 or unknown[nb] < 0:
                continue
            a, b = unknown[k], unknown[nb]
            w = 10.0 ** rng.uniform(-8.0, 3.0)
            u = rng.uniform(0.0, 1.0) * w if advection else 0.0
            # diffusion both ways, advection from a to b: a's column loses w + u to b
            r += [b, a, a, b]
            c += [a, b, a, b]
            v += [-(w + u), -w, w + u, w]
    m = cells.size
    a = sp.csc_matrix((v, (r, c)), shape=(m, m))
    if identity:
        a = a + sp.identity(m, format="csc")
    a = sp.csc_matrix(a)
    a.sort_indices()
    return cells, a


def _blob(n_rows, n_cols, rng, fill=0.6):
    """A random grid region: a channel of varying width with holes, possibly in pieces."""
    rows, cols = np.mgrid[:n_rows, :n_cols]
    axis = n_rows / 2 + n_rows / 4 * np.sin(cols / max(n_cols, 1) * 3.0 + rng.uniform(0, 6))
    width = n_rows / 4 * (1.0 + 0.5 * np.sin(cols / 7.0))
    mask = np.abs(rows - axis) <= width
    return mask & (rng.uniform(size=mask.shape) < fill + 0.4)


@pytest.mark.parametrize("shape", [(1, 1), (1, 17), (9, 1), (30, 80), (64, 64)])
def test_solves_as_superlu_does(shape):
    rng = np.random.default_rng(sum(shape))
    mask = _blob(*shape, rng) if min(shape) > 1 else np.ones(shape, bool)
    cells, a = _five_point(mask, rng)
    b = rng.uniform(0.0, 3.0, cells.size)
    lu = grid_lu.factor(cells, shape[1], a.data, a.indices, a.indptr)
    x = lu.solve(b)
    reference = spla.spsolve(a, b)
    assert np.max(np.abs(x - reference)) <= 1e-11 * np.max(np.abs(reference))
    assert np.max(np.abs(a @ x - b)) <= 1e-12 * np.max(np.abs(b))


@settings(max_examples=25, deadline=None)
@given(
    st.integers(1, 40), st.integers(1, 40), st.integers(0, 2**31 - 1), st.booleans()
)  # fmt: skip
def test_random_regions_solve_to_round_off(n_rows, n_cols, seed, advection):
    rng = np.random.default_rng(seed)
    mask = _blob(n_rows, n_cols, rng)
    if not mask.any():
        mask[0, 0] = True
    cells, a = _five_point(mask, rng, advection)
    b = rng.standard_normal(cells.size)
    lu = grid_lu.factor(cells, n_cols, a.data, a.indices, a.indptr)
    assert lu is not None  # an M-matrix: every pivot positive
    x = lu.solve(b)
    assert np.max(np.abs(a @ x - b)) <= 1e-11 * max(np.max(np.abs(b)), 1.0)


def test_nested_dissection_is_an_order_with_less_fill_than_rows():
    # a square grid: row-major order fills the band (n^1.5), nested dissection n log n
    n = 48
    rows, cols = np.divmod(np.arange(n * n), n)
    order = grid_lu.nested_dissection(rows, cols)
    assert np.array_equal(np.sort(order), np.arange(n * n))
    rng = np.random.default_rng(3)
    cells, a = _five_point(np.ones((n, n), bool), rng)
    ours = grid_lu._factor(cells, n, a.data, a.indices.astype(np.int64),
                           a.indptr.astype(np.int64))  # fmt: skip
    fill_nd = ours[1][-1]
    band = spla.splu(a, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    fill_rows = band.L.nnz - n * n  # below the diagonal, as ours counts
    # the separator of the whole grid is its middle row or column, eliminated last
    last = order[-n:]
    assert len(set(rows[last])) == 1 or len(set(cols[last])) == 1
    assert fill_nd < 0.5 * fill_rows


def test_a_matrix_that_needs_pivoting_falls_back_on_superlu():
    # a zero diagonal: not an M-matrix, its first pivot is zero
    a = sp.csc_matrix(np.array([[0.0, 1.0, 0.0], [1.0, 2.0, 1.0], [0.0, 1.0, 3.0]]))
    cells = np.arange(3)
    assert grid_lu.factor(cells, 3, a.data, a.indices, a.indptr) is None
    lu = lg._grid_lu(cells, 3, a.data, a.indices, a.indptr)
    b = np.array([1.0, 2.0, 3.0])
    np.testing.assert_allclose(a @ lu.solve(b), b, rtol=1e-14)


def test_shifted_laplacian_of_the_loop_free_volumes():
    # the potential system: a Laplacian with no sink, singular but for its diagonal shift;
    # a change summing to zero has a solution, which one step of refinement recovers
    rng = np.random.default_rng(7)
    cells, a = _five_point(np.ones((24, 60), bool), rng, advection=False, identity=False)
    a = sp.csc_matrix(a + sp.diags(a.diagonal() * lg.POTENTIAL_SHIFT))
    a.sort_indices()
    change = rng.standard_normal(cells.size)
    change -= change.mean()
    lu = grid_lu.factor(cells, 60, a.data, a.indices, a.indptr)
    assert lu is not None
    phi = lu.solve(change)
    phi += lu.solve(change - a @ phi)
    scale = np.max(np.abs(change))
    assert np.max(np.abs(a @ phi - change)) <= 1e-6 * scale
