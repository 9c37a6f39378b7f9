"""Sparse LU of the grid's M-matrices: nested dissection order, no pivoting, compiled.

The linearly implicit grid step (:func:`lavahazard.lubrication_grid.advance_picard`) solves
two five-point systems per step, ``(I + dt A) h = h_0 + dt q`` with ``A`` the two-point
diffusion of the frozen face mobilities plus the bed's upwind advection, and a third,
the mobility-weighted Laplacian of :func:`lavahazard.lubrication_grid.loop_free_volumes`.
Both have a symmetric pattern (a face couples its two cells both ways) and are M-matrices
(positive diagonal, non-positive off-diagonal, column diagonally dominant: the fluxes
conserve volume), or symmetric positive definite. Gaussian elimination of such a matrix needs no
pivoting: its pivots stay positive and its growth is bounded (Golub and Van Loan 2013, on
diagonally dominant and positive definite systems), so the order can be chosen for fill alone,
before any value is seen.

The order is a geometric nested dissection (George 1973): the cells are split by a row or
a column of cells (a grid line of cells separates a five-point graph), the one with the fewest
cells of those that leave at least a third of the part on either side, the two sides are
ordered first and the separator last, recursively, down to :data:`LEAF_CELLS`. The
factorisation is up-looking (Davis 2006, chap. 4: the elimination tree and the up-looking
Cholesky factorisation, here an LU with a symmetric pattern): row ``k`` of ``L`` and column
``k`` of ``U`` share the pattern of the reach of ``k`` in the elimination tree, and each is one
sparse triangular solve. One call does the order, the symbolic and the numeric factorisation in
compiled code, without the GIL (the grid step factorises two systems at once on two threads).
On the ten-day scene's systems (about 3 100 cells) a factorisation takes two thirds of
SuperLU's time with its minimum-degree order (2.67 against 4.00 ms), for 1.6 times its fill
(docs/performance.md, "The grid LU").

A pivot that is not positive (a matrix outside this class, or one singular in floating
point) is reported: :func:`factor` then returns ``None`` and the caller falls back on a
pivoting LU.

References
----------
George, A. (1973). Nested dissection of a regular finite element mesh. SIAM J. Numer. Anal. 10,
345-363. https://doi.org/10.1137/0710032
Davis, T. A. (2006). Direct Methods for Sparse Linear Systems. SIAM.
https://doi.org/10.1137/1.9780898718881
Golub, G. H. and Van Loan, C. F. (2013). Matrix Computations, 4th ed. Johns Hopkins University
Press.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ._jit import JIT

#: Cells at or below which a part of the nested dissection is ordered as it comes.
LEAF_CELLS = 8


class GridLU:
    """The factors of one system: ``solve(b)`` returns ``x`` with ``A x = b``."""

    __slots__ = ("_factors",)

    def __init__(self, factors):
        self._factors = factors

    def solve(self, b):
        """The solution (float64 array, shape of ``b``) for the right-hand side ``b``."""
        return _solve(*self._factors, np.ascontiguousarray(b, dtype=np.float64))


def factor(cells, n_cols, data, indices, indptr):
    """:class:`GridLU` of the CSC matrix (symmetric pattern) whose unknowns are grid ``cells``.

    Parameters
    ----------
    cells : (m,) int array
        Flat grid index (``row * n_cols + col``) of each unknown: the geometry of the order.
    n_cols : int
        Columns of the grid.
    data, indices, indptr : arrays
        The matrix in compressed sparse column form, with a structurally symmetric pattern
        and every diagonal entry present.

    Returns
    -------
    GridLU or None
        None where a pivot is not positive (the matrix needs a pivoting LU).
    """
    out = _factor(
        np.asarray(cells, dtype=np.int64), int(n_cols), np.asarray(data, dtype=np.float64),
        np.asarray(indices, dtype=np.int64), np.asarray(indptr, dtype=np.int64),
    )  # fmt: skip
    if not out[-1]:
        return None
    return GridLU(out[:-1])


@nb.njit(**JIT)
def nested_dissection(rows, cols, leaf=LEAF_CELLS):
    """The elimination order (old index of each position) of cells at ``rows``, ``cols``.

    Each part is split by the grid line (a row or a column of cells) with the fewest cells of
    those that leave at least a third of the part on either side (where none does, the median
    line across the longer side of its bounding box): the cells before the line and those after
    it are ordered first (each recursively), the line's own cells last. Parts of at most
    ``leaf`` cells keep their order.
    """
    m = rows.shape[0]
    idx = np.arange(m)
    order = np.empty(m, dtype=np.int64)
    scratch = np.empty(m, dtype=np.int64)
    # parts still to order, as [lo, hi) of idx; filled into order from the back
    stack_lo = np.empty(m + 1, dtype=np.int64)
    stack_hi = np.empty(m + 1, dtype=np.int64)
    top = 0
    stack_lo[0], stack_hi[0] = 0, m
    top = 1
    pos = m
    while top > 0:
        top -= 1
        lo, hi = stack_lo[top], stack_hi[top]
        size = hi - lo
        if size == 0:
            continue
        r0, r1, c0, c1 = rows[idx[lo]], rows[idx[lo]], cols[idx[lo]], cols[idx[lo]]
        for p in range(lo, hi):
            i = idx[p]
            r0, r1 = min(r0, rows[i]), max(r1, rows[i])
            c0, c1 = min(c0, cols[i]), max(c1, cols[i])
        if size <= leaf or (r0 == r1 and c0 == c1):
            for p in range(hi - 1, lo - 1, -1):
                pos -= 1
                order[pos] = idx[p]
            continue
        # the separator: of the lines across either side that leave at least a third of the
        # part on each side, the one with the fewest cells (the longer side's on a tie)
        best = size + 1
        by_rows = True
        mid = 0
        for side in range(2):
            rows_side = (side == 0) == ((r1 - r0) >= (c1 - c0))
            lo_v = r0 if rows_side else c0
            span = (r1 - r0 if rows_side else c1 - c0) + 1
            if span < 3:
                continue
            count = _line_counts(idx[lo:hi], rows if rows_side else cols, lo_v, span)
            run = 0
            for v in range(span):
                before = run
                run += count[v]
                if 3 * before >= size and 3 * (size - run) >= size and count[v] < best:
                    best, by_rows, mid = count[v], rows_side, v + lo_v
        if best > size:  # no balanced line: the median line of the longer side
            by_rows = (r1 - r0) >= (c1 - c0)
            lo_v = r0 if by_rows else c0
            span = (r1 - r0 if by_rows else c1 - c0) + 1
            count = _line_counts(idx[lo:hi], rows if by_rows else cols, lo_v, span)
            run = 0
            for v in range(span):
                run += count[v]
                if 2 * run >= size:
                    mid = v + lo_v
                    break
        # three-way partition: before the line, after it, on it
        n_a = n_b = 0
        for p in range(lo, hi):
            i = idx[p]
            v = rows[i] if by_rows else cols[i]
            if v < mid:
                n_a += 1
            elif v > mid:
                n_b += 1
        a, b, s = lo, lo + n_a, lo + n_a + n_b
        for p in range(lo, hi):
            i = idx[p]
            v = rows[i] if by_rows else cols[i]
            if v < mid:
                scratch[a] = i
                a += 1
            elif v > mid:
                scratch[b] = i
                b += 1
            else:
                scratch[s] = i
                s += 1
        for p in range(lo, hi):
            idx[p] = scratch[p]
        # the separator last, the part after it before it, the part before it first
        for p in range(hi - 1, lo + n_a + n_b - 1, -1):
            pos -= 1
            order[pos] = idx[p]
        stack_lo[top], stack_hi[top] = lo, lo + n_a
        top += 1
        stack_lo[top], stack_hi[top] = lo + n_a, lo + n_a + n_b
        top += 1
    return order


@nb.njit(**JIT)
def _line_counts(part, lines, first, span):
    """Cells of ``part`` on each grid line ``first .. first + span - 1`` (``lines`` per cell)."""
    count = np.zeros(span, dtype=np.int64)
    for i in part:
        count[lines[i] - first] += 1
    return count


@nb.njit(**JIT)
def _permuted(order, data, indices, indptr):
    """``B = P A P^T`` and ``B^T`` (CSC) for the order ``order`` (old index of each position)."""
    m = order.shape[0]
    where = np.empty(m, dtype=np.int64)
    for j in range(m):
        where[order[j]] = j
    nnz = indptr[m]
    bp = np.empty(m + 1, dtype=np.int64)
    bi = np.empty(nnz, dtype=np.int64)
    bx = np.empty(nnz)
    # B's column j is A's column order[j], its rows renamed
    bp[0] = 0
    for j in range(m):
        c = order[j]
        q = bp[j]
        for p in range(indptr[c], indptr[c + 1]):
            bi[q] = where[indices[p]]
            bx[q] = data[p]
            q += 1
        bp[j + 1] = q
    # B^T: the rows of B as columns
    tp = np.zeros(m + 1, dtype=np.int64)
    for p in range(nnz):
        tp[bi[p] + 1] += 1
    for j in range(m):
        tp[j + 1] += tp[j]
    fill = tp[:m].copy()
    ti = np.empty(nnz, dtype=np.int64)
    tx = np.empty(nnz)
    for j in range(m):
        for p in range(bp[j], bp[j + 1]):
            i = bi[p]
            ti[fill[i]] = j
            tx[fill[i]] = bx[p]
            fill[i] += 1
    return bp, bi, bx, tp, ti, tx


@nb.njit(**JIT)
def _etree(bp, bi, m):
    """Elimination tree (parent of each node, -1 at a root) of the symmetric pattern of B."""
    parent = np.full(m, -1, dtype=np.int64)
    ancestor = np.full(m, -1, dtype=np.int64)
    for k in range(m):
        for p in range(bp[k], bp[k + 1]):
            i = bi[p]
            while i != -1 and i < k:
                nxt = ancestor[i]
                ancestor[i] = k  # path compression
                if nxt == -1:
                    parent[i] = k
                i = nxt
    return parent


@nb.njit(**JIT)
def _reach(k, bp, bi, parent, flag, stack):
    """Pattern of row ``k`` of ``L`` (column ``k`` of ``U``): ``stack[top:]``, topological."""
    m = parent.shape[0]
    top = m
    flag[k] = k
    for p in range(bp[k], bp[k + 1]):
        i = bi[p]
        if i >= k:
            continue
        n = 0
        while flag[i] != k:
            stack[n] = i
            n += 1
            flag[i] = k
            i = parent[i]
        while n > 0:
            top -= 1
            n -= 1
            stack[top] = stack[n]
    return top


@nb.njit(**JIT)
def _factor(cells, n_cols, data, indices, indptr):
    """Order, symbolic and numeric factorisation: ``(order, lp, li, lx, ux, d, ok)``."""
    order = nested_dissection(cells // n_cols, cells % n_cols)
    return _factor_in_order(order, data, indices, indptr)


@nb.njit(**JIT)
def _factor_in_order(order, data, indices, indptr):
    """Symbolic and numeric factorisation in a given order: ``(order, lp, li, lx, ux, d, ok)``.

    ``order`` holds the old index of each position: ``P A P^T = L U``.
    """
    m = order.shape[0]
    bp, bi, bx, tp, ti, tx = _permuted(order, data, indices, indptr)
    parent = _etree(bp, bi, m)
    flag = np.full(m, -1, dtype=np.int64)
    stack = np.empty(m, dtype=np.int64)
    # symbolic: the count of each column of L (= each row of U)
    count = np.zeros(m, dtype=np.int64)
    for k in range(m):
        top = _reach(k, bp, bi, parent, flag, stack)
        for p in range(top, m):
            count[stack[p]] += 1
    lp = np.zeros(m + 1, dtype=np.int64)
    for j in range(m):
        lp[j + 1] = lp[j] + count[j]
    nnz = lp[m]
    # L by columns (rows below its unit diagonal) and U by rows (columns right of the
    # diagonal) share one pattern, li: row j of U has the pattern of column j of L
    li = np.empty(nnz, dtype=np.int64)
    lx = np.empty(nnz)
    ux = np.empty(nnz)
    d = np.empty(m)  # U's diagonal: the pivots
    fill = lp[:m].copy()
    x = np.zeros(m)  # column k of B, becoming column k of U
    y = np.zeros(m)  # row k of B, becoming row k of L times the pivots
    flag[:] = -1
    ok = True
    for k in range(m):
        top = _reach(k, bp, bi, parent, flag, stack)
        dkk = 0.0
        for p in range(bp[k], bp[k + 1]):
            i = bi[p]
            if i < k:
                x[i] = bx[p]
            elif i == k:
                dkk = bx[p]
        for p in range(tp[k], tp[k + 1]):
            j = ti[p]
            if j < k:
                y[j] = tx[p]
        for p in range(top, m):
            j = stack[p]
            u_jk = x[j]
            l_kj = y[j] / d[j]
            x[j] = 0.0
            y[j] = 0.0
            for q in range(lp[j], fill[j]):
                i = li[q]
                x[i] -= lx[q] * u_jk
                y[i] -= ux[q] * l_kj
            dkk -= l_kj * u_jk
            q = fill[j]
            li[q], lx[q], ux[q] = k, l_kj, u_jk
            fill[j] = q + 1
        if not dkk > 0.0:
            ok = False
            break
        d[k] = dkk
    return order, lp, li, lx, ux, d, ok


@nb.njit(**JIT)
def _solve(order, lp, li, lx, ux, d, b):
    """``x`` with ``A x = b`` from the factors of ``P A P^T = L U``."""
    m = order.shape[0]
    w = np.empty(m)
    for j in range(m):
        w[j] = b[order[j]]
    for j in range(m):  # L w = P b, L unit lower, by columns
        wj = w[j]
        if wj != 0.0:
            for q in range(lp[j], lp[j + 1]):
                w[li[q]] -= lx[q] * wj
    for j in range(m - 1, -1, -1):  # U v = w, U by rows
        s = w[j]
        for q in range(lp[j], lp[j + 1]):
            s -= ux[q] * w[li[q]]
        w[j] = s / d[j]
    x = np.empty(m)
    for j in range(m):
        x[order[j]] = w[j]
    return x
