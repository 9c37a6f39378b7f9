"""The lubrication equation on a background grid: the height solve of the grid implicit step.

The thin-layer (Stokes-limit) equation the particles obey is a nonlinear diffusion,

``dh/dt = div(K(h) grad S) + q``,  ``K = rho g h^3 / (3 mu)``,  ``S = b + h``,

with ``q`` the vents' supply (m s-1). On a grid of square cells it is discretised with two-point
fluxes: across the face between cells ``L`` and ``R`` the volume flux per unit width is
``K_f (S_L - S_R) / dx`` with ``K_f`` the mean of the two cells' mobilities, capped at twice the
upwind cell's (:meth:`LubricationGrid._face_mobility`), so a dry cell beside a wet one is wetted,
a dry bank is never drained, and a front advances by as many cells in a step as the physics asks.
Each implicit stage is solved by Newton's method on the full
nonlinearity (the mobility at the new time level), so the step is bounded by accuracy only
(:func:`advance`); the linearly implicit alternative, ``[numerics] implicit_step = "picard"``,
freezes the face mobilities and the bed's velocities and takes two sparse solves per step,
and a third for the faces' volumes the particles follow (:func:`advance_picard`,
:func:`loop_free_volumes`).

The grid carries nothing between steps: the particles are deposited on it at the start of a step
(each spread over its own smoothing length), the heights are advanced there, and the particles
move with the lava, along the mass-preserving map between the start and end heights that the
faces' volumes define (:func:`transport`). Mass stays in the particles.

References
----------
Alexander, R. (1977). Diagonally implicit Runge-Kutta methods for stiff O.D.E.'s. SIAM J. Numer.
Anal. 14, 1006-1021. https://doi.org/10.1137/0714068
Qi, L. and Sun, J. (1993). A nonsmooth version of Newton's method. Math. Program. 58, 353-367.
https://doi.org/10.1007/BF01581275
Huppert, H. E. (1982). The propagation of two-dimensional and axisymmetric viscous gravity
currents over a rigid horizontal surface. J. Fluid Mech. 121, 43-58.
https://doi.org/10.1017/S0022112082001797
"""

from __future__ import annotations

import contextlib
import functools
import math
from concurrent.futures import Future
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import grid_lu
from ._jit import JIT, helper_thread

# Alexander's two-stage, L-stable, second-order SDIRK: both stages implicit, no explicit
# evaluation of the stiff operator (whose value on freshly deposited, noisy heights is large).
SDIRK_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)

# Passes of a 3 x 3 box filter over the error estimate before its norm is taken: the particles'
# disorder puts short-wave noise into every deposit, whose (correct, fast) relaxation within a
# step is not an error of the flow; local sums over a few cells cancel it.
ERROR_SMOOTHING_PASSES = 3

# Share of the volume the second SDIRK stage may ask of dry cells before the step is taken by
# backward Euler instead (see advance).
POSITIVITY_SHARE = 1e-6

# Nonlinear Gauss-Seidel sweeps over the start of each implicit stage, one in each of the four
# diagonal directions (see LubricationGrid.solve_stage). Measured on the first 12 hours of the
# ten-day scene (benchmarks/bench_ten_days.py, the 2-core development machine): 0 / 4 / 8 / 16
# sweeps, Newton iterations 13332 / 6349 / 4728 / 3481, LU factorisations 8401 / 3163 / 2431 /
# 2137, wall time 27.4 / 16.9 / 19.8 / 22.3 s.
SMOOTHING_SWEEPS = 4

# A Newton step with old LU factors (see LubricationGrid.solve_stage) must shrink the residual
# at least this much, or the factors are renewed for the next step.
CHORD_CONTRACTION = 0.25

# The face mobility is the mean of its two cells' but at most this many times the upwind
# cell's (see LubricationGrid._face_mobility). A cap of 1 (the upwind cell's alone where the
# lava flows from thin to thick) made the scheme first order in the bulk of a slope current,
# which thickens towards its front: box on a 10-degree slope, 2 m cells, no particles, front
# and centroid -3.40 / -4.52 % against Huppert (1982, Nature), cap 2 -2.00 / -2.58 %, cap 4
# -1.99 / -2.50 %, the mean alone -1.97 / -2.43 % but a drained bank (lava from dry cells); the
# 1-D thin-layer reference on 0.25 m cells: -1.67 / -2.68 %.
MOBILITY_CAP = 2.0

# A Newton step that raises the residual is still taken (the residual is not smooth: the min,
# the mobility's cap; a non-monotone step gets past a kink), but not beyond this many times
# the smallest residual of the stage so far: the stage stalls instead (see solve_stage). On
# the ten-day scene at 5 m the Gauss-Seidel sweeps of one stage took its residual from 0.7 to
# 3e3 (each cell draws lava its held upslope neighbour does not have: a chain of dry cells on
# the flank filled itself), and Newton's iterates ran away from there, 1.7e3 to 5e5, 2.6e27,
# ..., to NaN heights and a singular matrix. A tighter bound, or dropping the sweeps' result
# where it raised the residual, stalled many stages there that converge otherwise (10 s
# against 0.9 s per step) and cost 1.6 times the Newton iterations over the ten days.
ASCENT_BOUND = 1.0e12


@dataclass
class CellGrid:
    """A window of ``n_rows x n_cols`` square cells of side ``dx`` (m), lower-left at ``x0, y0``."""

    x0: float
    y0: float
    dx: float
    n_rows: int
    n_cols: int

    @property
    def centres(self):
        """Cell-centre coordinates (m), shapes (n_cols,) and (n_rows,)."""
        return (
            self.x0 + (np.arange(self.n_cols) + 0.5) * self.dx,
            self.y0 + (np.arange(self.n_rows) + 0.5) * self.dx,
        )


@nb.njit(**JIT)
def deposit(x, y, weight, x0, y0, dx, n_rows, n_cols, out):
    """Cloud-in-cell sum of ``weight`` onto cell centres (bilinear weights), added into ``out``.

    Weight that would land outside the window is folded onto its edge cells, so the sum of
    ``out`` gains exactly ``sum(weight)``.
    """
    for p in range(x.shape[0]):
        fx = (x[p] - x0) / dx - 0.5
        fy = (y[p] - y0) / dx - 0.5
        i0 = int(math.floor(fx))
        j0 = int(math.floor(fy))
        ax = fx - i0
        ay = fy - j0
        for dj in range(2):
            j = min(max(j0 + dj, 0), n_rows - 1)
            wy = ay if dj else 1.0 - ay
            for di in range(2):
                i = min(max(i0 + di, 0), n_cols - 1)
                wx = ax if di else 1.0 - ax
                out[j, i] += weight[p] * wx * wy
    return out


@nb.njit(**JIT)
def _kernel_span(xp, yp, rad, x0, y0, dx, n_rows, n_cols):
    """Cells whose centres may lie within ``rad`` of a point, clipped to the window."""
    i0 = max(int(math.floor((xp - rad - x0) / dx - 0.5)), 0)
    i1 = min(int(math.floor((xp + rad - x0) / dx - 0.5)) + 1, n_cols - 1)
    j0 = max(int(math.floor((yp - rad - y0) / dx - 0.5)), 0)
    j1 = min(int(math.floor((yp + rad - y0) / dx - 0.5)) + 1, n_rows - 1)
    return i0, i1, j0, j1


@nb.njit(**JIT)
def _kernel_weight(xp, yp, rad, x0, y0, dx, i, j):
    """Poly6 shape ``(1 - r^2 / rad^2)^3`` of the distance from a point to cell (j, i)'s centre."""
    ddx = x0 + (i + 0.5) * dx - xp
    ddy = y0 + (j + 0.5) * dx - yp
    q = 1.0 - (ddx * ddx + ddy * ddy) / (rad * rad)
    return q * q * q if q > 0.0 else 0.0


@nb.njit(**JIT)
def _kernel_total(xp, yp, rad, x0, y0, dx, n_rows, n_cols):
    i0, i1, j0, j1 = _kernel_span(xp, yp, rad, x0, y0, dx, n_rows, n_cols)
    total = 0.0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            total += _kernel_weight(xp, yp, rad, x0, y0, dx, i, j)
    return total


@nb.njit(**JIT)
def deposit_kernel(x, y, radius, weight, x0, y0, dx, n_rows, n_cols, out):
    """Spread each ``weight`` over the cell centres within ``radius`` (m) of its point.

    The weights are the Poly6 shape ``(1 - r^2 / radius^2)^3`` normalised over the cells of the
    window, so the sum of ``out`` gains exactly ``sum(weight)``: the particles' own smoothing
    (their column heights come from the same kernel), where the cloud-in-cell :func:`deposit`
    would put a lone front particle's whole column into one cell. ``radius`` must be at least
    ``dx``; a point beyond the window goes to its nearest cell. ``out`` (C-contiguous) gains the
    deposit and is returned.
    """
    deposit_kernels(x, y, radius, weight.reshape(1, -1), x0, y0, dx, n_rows, n_cols,
                    out.reshape(1, n_rows, n_cols))  # fmt: skip
    return out


@nb.njit(**JIT)
def deposit_kernels(x, y, radius, weights, x0, y0, dx, n_rows, n_cols, out):
    """:func:`deposit_kernel` of several weights per point at once: ``weights[k]`` into ``out[k]``.

    Each point's kernel is evaluated once for all ``k`` (the grid step deposits three fields).
    """
    m = weights.shape[0]
    for p in range(x.shape[0]):
        rad = radius[p]
        total = _kernel_total(x[p], y[p], rad, x0, y0, dx, n_rows, n_cols)
        if total <= 0.0:
            i = min(max(int(math.floor((x[p] - x0) / dx)), 0), n_cols - 1)
            j = min(max(int(math.floor((y[p] - y0) / dx)), 0), n_rows - 1)
            for k in range(m):
                out[k, j, i] += weights[k, p]
            continue
        i0, i1, j0, j1 = _kernel_span(x[p], y[p], rad, x0, y0, dx, n_rows, n_cols)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                w = _kernel_weight(x[p], y[p], rad, x0, y0, dx, i, j)
                if w > 0.0:
                    for k in range(m):
                        out[k, j, i] += weights[k, p] * w / total
    return out


@nb.njit(**JIT)
def _face_terms(h, b, c, left, right):
    """Per face ``K_f``, ``dK_f/dh_L``, ``dK_f/dh_R`` and ``S_L - S_R`` (see ``_face_mobility``)."""
    m = left.shape[0]
    kf = np.empty(m)
    dkf_l = np.empty(m)
    dkf_r = np.empty(m)
    ds = np.empty(m)
    for f in range(m):
        i, j = left[f], right[f]
        hl, hr = h[i], h[j]
        kl, kr = c[i] * hl**3, c[j] * hr**3
        dkl, dkr = 3.0 * c[i] * hl**2, 3.0 * c[j] * hr**2
        d = (b[i] + hl) - (b[j] + hr)
        up_left = d >= 0.0
        mean = 0.5 * (kl + kr)
        k_up = MOBILITY_CAP * (kl if up_left else kr)
        if mean <= k_up:
            kf[f], dkf_l[f], dkf_r[f] = mean, 0.5 * dkl, 0.5 * dkr
        elif up_left:
            kf[f], dkf_l[f], dkf_r[f] = k_up, MOBILITY_CAP * dkl, 0.0
        else:
            kf[f], dkf_l[f], dkf_r[f] = k_up, 0.0, MOBILITY_CAP * dkr
        ds[f] = d
    return kf, dkf_l, dkf_r, ds


@nb.njit(inline="always", **JIT)
def _face_k(hl, hr, bl, br, cl, cr):
    """``K_f`` of one face, as in ``_face_terms`` (without its derivatives)."""
    kl, kr = cl * hl * hl * hl, cr * hr * hr * hr  # products: pow() doubled the sweeps' time
    mean = 0.5 * (kl + kr)
    k_up = MOBILITY_CAP * (kl if (bl + hl) - (br + hr) >= 0.0 else kr)
    return mean if mean <= k_up else k_up


@nb.njit(inline="always", **JIT)
def _face_flux(hl, hr, bl, br, cl, cr):
    """``K_f (S_L - S_R)`` across one face, ``K_f`` as in ``_face_terms``."""
    return _face_k(hl, hr, bl, br, cl, cr) * ((bl + hl) - (br + hr))


@nb.njit(inline="always", **JIT)
def _cell_residual(hc, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols):
    """``G_k = h_k - a_dt F_k - rhs_k`` of cell ``k`` at height ``hc``.

    The neighbours' heights are those of ``h`` (flattened, ``k = row * n_cols + col``).
    """
    row, col = k // n_cols, k % n_cols
    out = 0.0
    if col > 0:
        out += _face_flux(hc, h[k - 1], b[k], b[k - 1], c[k], c[k - 1])
    if col < n_cols - 1:
        out += _face_flux(hc, h[k + 1], b[k], b[k + 1], c[k], c[k + 1])
    if row > 0:
        out += _face_flux(hc, h[k - n_cols], b[k], b[k - n_cols], c[k], c[k - n_cols])
    if row < n_rows - 1:
        out += _face_flux(hc, h[k + n_cols], b[k], b[k + n_cols], c[k], c[k + n_cols])
    return hc - a_dt * q[k] + a_dt_inv_dx2 * out - rhs[k]


@nb.njit(**JIT)
def _relax_cell(k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols):
    """The height of cell ``k`` that solves its own equation, the neighbours held.

    ``0`` where ``G_k(0) >= 0`` (the complementarity condition), else the root of ``G_k``,
    bracketed from the current height, then by false position with the Illinois modification to
    a residual of 1e-10 of the height (the sweeps only prepare Newton's start). ``G_k`` has
    kinks where a face's mobility switches between the mean and the upwind cell's: Newton's
    method took 19.6 evaluations per cell there, false position from ``[0, h]`` 6.8.
    """
    g0 = _cell_residual(0.0, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
    if g0 >= 0.0:
        return 0.0
    lo, g_lo = 0.0, g0
    x0 = h[k]
    g_x = (
        _cell_residual(x0, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
        if x0 > 0.0
        else g0
    )
    if x0 > 0.0 and abs(g_x) <= 1e-10 * x0:
        return x0
    if x0 > 0.0 and g_x >= 0.0:  # the root is below the current height: step down to it
        hi, g_hi = x0, g_x
        trial = 0.8 * x0
        for _ in range(30):
            g_t = _cell_residual(trial, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
            if g_t < 0.0:
                lo, g_lo = trial, g_t
                break
            hi, g_hi = trial, g_t
            trial *= 0.5
    else:  # above it (or the cell is dry): step up from it
        if x0 > 0.0:
            lo, g_lo = x0, g_x
        hi = max(1.25 * x0, -g0, 1e-6)
        g_hi = _cell_residual(hi, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
        for _ in range(200):  # G_k grows at least as fast as h_k: a root is bracketed
            if g_hi >= 0.0:
                break
            lo, g_lo = hi, g_hi
            hi *= 2.0
            g_hi = _cell_residual(hi, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
    x = hi
    side = 0
    for _ in range(100):
        x = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        g = _cell_residual(x, k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
        if abs(g) <= 1e-10 * x or hi - lo <= 1e-10 * hi:
            break
        if g < 0.0:
            lo, g_lo = x, g
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            hi, g_hi = x, g
            if side == 1:
                g_lo *= 0.5
            side = 1
    return x


@nb.njit(**JIT)
def _gauss_seidel(h, b, c, rhs, q, hold, a_dt, inv_dx2, n_rows, n_cols, sweeps):
    """Nonlinear Gauss-Seidel sweeps of the stage equations, in place on ``h`` (flattened).

    Each cell in turn takes the height that solves its own equation given its neighbours'
    latest heights (:func:`_relax_cell`); sweep ``s`` runs along the rows and columns in the
    direction ``s % 4`` (+x+y, -x+y, +x-y, -x-y), so four sweeps carry a front's lava across
    as many cells as it must cross in any direction. Cells in ``hold`` and dry cells that
    neither a wet neighbour, a positive right-hand side nor a supply can wet are skipped.
    """
    a_dt_inv_dx2 = a_dt * inv_dx2
    for s in range(sweeps):
        back_x = s % 2 == 1
        back_y = (s // 2) % 2 == 1
        for rr in range(n_rows):
            row = n_rows - 1 - rr if back_y else rr
            for cc in range(n_cols):
                col = n_cols - 1 - cc if back_x else cc
                k = row * n_cols + col
                if hold[k]:
                    continue
                if h[k] <= 0.0 and rhs[k] <= 0.0 and q[k] <= 0.0:
                    reached = (
                        (col > 0 and h[k - 1] > 0.0)
                        or (col < n_cols - 1 and h[k + 1] > 0.0)
                        or (row > 0 and h[k - n_cols] > 0.0)
                        or (row < n_rows - 1 and h[k + n_cols] > 0.0)
                    )
                    if not reached:
                        continue
                h[k] = _relax_cell(k, h, b, c, rhs, q, a_dt, a_dt_inv_dx2, n_rows, n_cols)
    return h


@nb.njit(**JIT)
def _newton_values(h, b, c, left, right, a_dt_inv_dx2, hold, slot, nnz):
    """The CSC values of ``I - a_dt dF/dh`` in the pattern of :func:`_window_pattern`.

    ``slot`` maps the entries (L,L), (L,R), (R,L), (R,R) of every face, then the diagonal, to
    their place; rows in ``hold`` keep only their diagonal 1.
    """
    kf, dkf_l, dkf_r, ds = _face_terms(h, b, c, left, right)
    m = left.shape[0]
    n = h.shape[0]
    data = np.zeros(nnz)
    for f in range(m):
        i, j = left[f], right[f]
        # flux f leaves L and enters R: dF_L = -df / dx2, dF_R = +df / dx2
        df_dl = (dkf_l[f] * ds[f] + kf[f]) * a_dt_inv_dx2
        df_dr = (dkf_r[f] * ds[f] - kf[f]) * a_dt_inv_dx2
        if not hold[i]:
            data[slot[f]] += df_dl
            data[slot[m + f]] += df_dr
        if not hold[j]:
            data[slot[2 * m + f]] -= df_dl
            data[slot[3 * m + f]] -= df_dr
    for k in range(n):
        data[slot[4 * m + k]] += 1.0
    return data


@nb.njit(**JIT)
def _divergence(flux, left, right, q, inv_dx2):
    """``q`` minus the net outflow of each cell, ``(sum out - sum in) / dx^2``."""
    out = q.copy()
    for f in range(left.shape[0]):
        out[left[f]] -= flux[f] * inv_dx2
        out[right[f]] += flux[f] * inv_dx2
    return out


@functools.lru_cache(maxsize=16)
def _window_pattern(n_rows, n_cols):
    """Faces and the Newton matrix's sparsity pattern of a window of ``n_rows x n_cols`` cells.

    Returns ``(left, right, rows, cols, slot, indices, indptr)``: the faces as (left/lower cell,
    right/upper cell) index pairs; the entries (L,L), (L,R), (R,L), (R,R) of every face and then
    the diagonal, as row and column indices, each one's place in the CSC arrays, and the CSC
    pattern. It depends on the shape only, and a run's windows often come back to a shape (41
    shapes over 86 steps on day 6 of the ten-day scene): computed once per shape (the sort is
    O(n log n) in the window's cells). The arrays are shared: read only.
    """
    n = n_rows * n_cols
    left, right = _window_faces(n_rows, n_cols)
    diag = np.arange(n)
    rows = np.concatenate([left, left, right, right, diag])
    cols = np.concatenate([left, right, left, right, diag])
    keys, slot = np.unique(cols * n + rows, return_inverse=True)
    indices = (keys % n).astype(np.int32)
    indptr = np.searchsorted(keys // n, np.arange(n + 1)).astype(np.int32)
    for a in (rows, cols, slot, indices, indptr):
        a.setflags(write=False)
    return left, right, rows, cols, slot, indices, indptr


@functools.lru_cache(maxsize=16)
def _window_faces(n_rows, n_cols):
    """The faces of a window as (left/lower cell, right/upper cell) index pairs (read only)."""
    idx = np.arange(n_rows * n_cols).reshape(n_rows, n_cols)
    left = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
    right = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
    for a in (left, right):
        a.setflags(write=False)
    return left, right


class LubricationGrid:
    """The discrete operator ``F(h) = div(K(h) grad(b + h)) + q`` on a :class:`CellGrid`.

    Parameters
    ----------
    grid : CellGrid
    bed : ndarray of float, shape (n_rows, n_cols)
        Terrain elevation at the cell centres (m).
    coefficient : ndarray of float, shape (n_rows, n_cols)
        ``rho g / (3 mu)`` per cell (m-1 s-1); the face value is the mean of its two cells.
    supply : ndarray of float, shape (n_rows, n_cols)
        Vent supply ``q`` (m s-1).
    sink : ndarray of bool, shape (n_rows, n_cols), optional
        Cells where lava leaves the domain (the sea, beyond the raster): held dry (``h = 0``),
        so what flows into them is outflow.
    """

    def __init__(self, grid, bed, coefficient, supply, sink=None):
        self.grid = grid
        nr, nc = grid.n_rows, grid.n_cols
        self.shape = (nr, nc)
        # the faces; the Newton matrix's pattern (:attr:`_pattern`) only when a Newton step asks
        self.left, self.right = _window_faces(nr, nc)
        self.n_x_faces = nr * (nc - 1)
        self.c = coefficient.ravel()
        self.sink = np.zeros(nr * nc, dtype=bool) if sink is None else sink.ravel()
        self.b = bed.ravel()
        self.q = supply.ravel()
        self.inv_dx2 = 1.0 / grid.dx**2

    @functools.cached_property
    def _pattern(self):
        """``(rows, cols, slot, indices, indptr)`` of :func:`_window_pattern`."""
        return _window_pattern(*self.shape)[2:]

    def _face_mobility(self, h):
        """Per face: ``K_f``, its derivatives in ``h_L`` and ``h_R``, and ``S_L - S_R``.

        ``K_f = min((K_L + K_R) / 2, 2 K_up)`` (:data:`MOBILITY_CAP`) with ``K = c h^3`` each
        cell's own mobility and ``K_up`` that of the cell with the higher surface (the one the
        lava leaves): the mean (second order) where lava flows from thick to thin (a front cell
        wets the dry one beside it) and where it flows into a cell up to ``3^(1/3) = 1.44``
        times as thick (a slope current thickens towards its front), never more than twice the
        upwind cell's, so a drying cell's outflow vanishes with its height cubed and a dry cell
        never loses lava (the mean alone would let a dry cell on a bank above the lava drain
        lava it does not have); the flux still vanishes with the surface gradient (a lake at
        rest stays at rest). ``K_f`` is continuous in ``h``: the upwind side switches where
        ``S_L = S_R`` and the flux is zero.
        """
        return _face_terms(h, self.b, self.c, self.left, self.right)

    def fluxes(self, h):
        """Per face, the flux ``K_f (S_L - S_R)`` from the left/lower to the right/upper cell.

        In m3 s-1 per m of face times ``dx`` (divide by ``dx^2`` for the rate of ``h``).
        """
        kf, _, _, ds = self._face_mobility(h)
        return kf * ds

    def rate(self, h):
        """``F(h)`` (m s-1), flattened."""
        return _divergence(self.fluxes(h), self.left, self.right, self.q, self.inv_dx2)

    def _jacobian_entries(self, h):
        """The values of ``dF/dh`` for the face entries (L,L), (L,R), (R,L), (R,R)."""
        kf, dkf_l, dkf_r, ds = self._face_mobility(h)
        # flux f leaves L and enters R: dF_L = -df / dx2, dF_R = +df / dx2
        df_dl = (dkf_l * ds + kf) * self.inv_dx2
        df_dr = (dkf_r * ds - kf) * self.inv_dx2
        return np.concatenate([-df_dl, -df_dr, df_dl, df_dr])

    def jacobian(self, h):
        """``dF/dh`` as a sparse matrix."""
        n = h.size
        m = 4 * self.left.size
        rows, cols = self._pattern[:2]
        return sp.csr_matrix((self._jacobian_entries(h), (rows[:m], cols[:m])), shape=(n, n))

    def newton_matrix(self, h, a_dt, fixed=None):
        """``I - a_dt dF/dh`` at ``h`` (CSC), the sinks' (and ``fixed``'s) rows the identity."""
        hold = self.sink if fixed is None else (self.sink | fixed)
        n = h.size
        _, _, slot, indices, indptr = self._pattern
        data = _newton_values(
            h, self.b, self.c, self.left, self.right, a_dt * self.inv_dx2, hold, slot,
            indices.size,
        )  # fmt: skip
        return sp.csc_matrix((data, indices, indptr), shape=(n, n))

    def live_cells(self, h, rhs):
        """The cells a stage can change (bool, flattened).

        Those wet, with a positive right-hand side or supply, and their four neighbours, sinks
        excluded. Every other cell has an identity row in the Newton matrix and a zero residual
        ``min(0, -rhs)``: nothing can reach it within the stage. On a window around a thin lobe
        they are most of the cells, and they are left out of the factorisation.
        """
        live = (h > 0.0) | (rhs > 0.0) | (self.q > 0.0)
        near = live.copy()
        near[self.left[live[self.right]]] = True
        near[self.right[live[self.left]]] = True
        near &= ~self.sink
        return near

    def factorise(self, h, a_dt, fixed, cells):
        """The LU factors of ``I - a_dt dF/dh`` at ``h`` on the ``cells`` (bool mask) only.

        ``fixed`` rows (and the sinks') are identity rows. Returns a :class:`NewtonFactor`.
        """
        a = self.newton_matrix(h, a_dt, fixed=fixed)
        idx = np.flatnonzero(cells).astype(np.int32)
        if idx.size == 0:
            return NewtonFactor(cells, idx, a_dt, None)
        new_index = np.full(cells.size, -1, dtype=np.int32)
        new_index[idx] = np.arange(idx.size, dtype=np.int32)
        data, indices, indptr = _csc_submatrix(a.data, a.indices, a.indptr, idx, new_index)
        # the pattern is symmetric and the matrix near diagonally dominant (_csc_lu)
        return NewtonFactor(cells, idx, a_dt, _csc_lu(data, indices, indptr))

    def solve_stage(
        self, h_start, rhs, a_dt, tol=1e-10, max_iter=80, continuation=3, factor=None,
        smoothing_sweeps=SMOOTHING_SWEEPS,
    ):  # fmt: skip
        """Solve ``h - a_dt F(h) = rhs`` with ``h >= 0`` from ``h_start`` (semismooth Newton).

        The stage is the complementarity problem ``h >= 0``, ``G(h) = h - a_dt F(h) - rhs >= 0``,
        ``h G = 0``: where the right-hand side would drain a cell below empty (the second SDIRK
        stage's ``rhs`` can be negative in a cell the first stage emptied), the cell stays dry
        and the shortfall is not drawn from its neighbours. Newton's method runs on the residual
        ``min(h, G)`` (Qi and Sun 1993), rows where ``h < G`` held at ``h = 0``, with a
        backtracking line search.

        Newton's method on this degenerate equation wets one ring of dry cells per iteration
        (``K = c h^3`` and its derivative vanish in a dry cell: the linearisation carries no
        flux out of a cell that is dry now), so a front that must advance ``n`` cells in the
        stage would take at least ``n`` iterations. The start is therefore first relaxed by
        ``smoothing_sweeps`` nonlinear Gauss-Seidel sweeps (:func:`_gauss_seidel`, each cell
        solving its own equation, in alternating directions), which carry the front across the
        cells it must cross, and leave Newton's method the long-wave part that sweeps resolve
        slowly.

        The LU factors of the Newton matrix are kept while they converge (a simplified, or
        chord, Newton iteration: a solve with old factors costs a few per cent of a new
        factorisation): they are renewed when a step with them reduces the residual by less
        than :data:`CHORD_CONTRACTION`, when the cells that can change are no longer among those
        factorised, and never reused for a different ``a_dt``. ``factor`` (a
        :class:`NewtonFactor`, e.g. from the previous stage) starts the iteration.

        Returns ``(h, info)`` with the iterations, the factorisations, the final residual
        relative to the largest ``|rhs|``, the lava the dry cells could not give
        (``sum max(G, 0)``, m, summed over cells) and the last factors (``"factor"``).

        Where Newton's method does not converge from ``h_start`` (very long steps: the problem
        nears the degenerate steady state), the stage is solved first for ``a_dt / 8`` and the
        result used as the start (continuation in the step, at most ``continuation`` levels).
        The iteration stops early, unconverged, where its residual grows past
        :data:`ASCENT_BOUND` times the smallest so far (it runs away) or SuperLU meets a
        singular matrix. An unconverged stage reports its residual, and the caller rejects the
        step.
        """
        keep = ~self.sink
        rhs = np.where(keep, rhs, 0.0)
        h = np.where(keep, np.maximum(h_start, 0.0), 0.0)
        scale = max(float(np.abs(rhs).max()), 1e-30)
        if smoothing_sweeps:
            _gauss_seidel(
                h, self.b, self.c, rhs, self.q, self.sink, a_dt, self.inv_dx2, *self.shape,
                smoothing_sweeps,
            )  # fmt: skip

        def residual(hh):
            g = hh - a_dt * self.rate(hh) - rhs
            return np.where(keep, np.minimum(hh, g), hh), g

        res, g = residual(h)
        norm = float(np.abs(res).max()) / scale
        it = 0
        factorisations = 0
        best = norm
        fresh_needed = factor is None or factor.a_dt != a_dt
        for it in range(1, max_iter + 1):
            if norm < tol:
                it -= 1
                break
            cells = self.live_cells(h, rhs)
            fresh = fresh_needed or not factor.covers(cells)
            if fresh:
                try:
                    factor = self.factorise(h, a_dt, h < g, cells)
                except RuntimeError:  # SuperLU: an exactly singular matrix
                    factor = None
                    break
                factorisations += 1
            dh = factor.solve(-res)
            step = 1.0
            for _ in range(12 if fresh else 1):
                h_new = np.maximum(h + step * dh, 0.0)
                res_new, g_new = residual(h_new)
                norm_new = float(np.abs(res_new).max()) / scale
                if norm_new < norm or step < 1e-3:
                    break
                step *= 0.5
            fresh_needed = norm_new > CHORD_CONTRACTION * norm
            if not norm_new < norm:  # also NaN
                if not fresh:
                    continue  # old factors failed: renew them at the same iterate
                # with fresh factors a short step that raises the residual is still taken (the
                # residual is not smooth: the min, the mobility's cap), but not one that runs
                # away from the smallest residual so far
                if not norm_new <= ASCENT_BOUND * best:
                    break  # the stage stalls
            best = min(best, norm_new)
            h, res, g, norm = h_new, res_new, g_new, norm_new
        if norm >= tol and continuation > 0:
            h_c, info_c = self.solve_stage(
                h_start, rhs, a_dt / 8.0, tol, max_iter, continuation - 1
            )
            h, info = self.solve_stage(h_c, rhs, a_dt, tol, max_iter, 0)
            info["iterations"] += it + info_c["iterations"]
            info["factorisations"] += factorisations + info_c["factorisations"]
            return h, info
        clipped = float(np.sum(np.maximum(g[keep], 0.0)))
        h[~keep] = 0.0
        info = {
            "iterations": it,
            "factorisations": factorisations,
            "residual": norm,
            "clipped": clipped,
            "factor": factor,
        }
        return h, info


@dataclass
class NewtonFactor:
    """LU factors of a Newton matrix restricted to some cells (see ``LubricationGrid.factorise``).

    Attributes
    ----------
    cells : ndarray of bool
        The cells factorised (flattened window); ``index`` their flat indices.
    a_dt : float
        The stage's ``a dt`` (s) the matrix was built for.
    lu : scipy.sparse.linalg.SuperLU or None
        None where no cell can change.
    """

    cells: np.ndarray
    index: np.ndarray
    a_dt: float
    lu: object

    def covers(self, cells):
        """Whether every cell of the mask ``cells`` is among those factorised."""
        return not np.any(cells & ~self.cells)

    def solve(self, b):
        """The solution of the system with right-hand side ``b`` (flattened).

        Zero outside the factorised cells.
        """
        x = np.zeros_like(b)
        if self.lu is not None:
            x[self.index] = self.lu.solve(b[self.index])
        return x


@nb.njit(**JIT)
def _csc_submatrix(data, indices, indptr, keep, new_index):
    """The CSC arrays of the square submatrix on the (sorted) indices ``keep``.

    ``new_index`` maps an old index to its position in ``keep``, -1 where not kept; the row
    indices stay sorted within each column.
    """
    m = keep.shape[0]
    ptr = np.zeros(m + 1, dtype=np.int32)
    for jj in range(m):
        c = keep[jj]
        count = 0
        for k in range(indptr[c], indptr[c + 1]):
            if new_index[indices[k]] >= 0:
                count += 1
        ptr[jj + 1] = ptr[jj] + count
    rows = np.empty(ptr[m], dtype=np.int32)
    vals = np.empty(ptr[m])
    for jj in range(m):
        c = keep[jj]
        pos = ptr[jj]
        for k in range(indptr[c], indptr[c + 1]):
            r = new_index[indices[k]]
            if r >= 0:
                rows[pos] = r
                vals[pos] = data[k]
                pos += 1
    return vals, rows, ptr


def face_fields(op, values):
    """A per-face array (flattened, :class:`LubricationGrid` order) on the staggered layout.

    Returns ``(on_x_faces, on_y_faces)`` of shapes (n_rows, n_cols + 1) and (n_rows + 1, n_cols),
    zero on the window's edge faces.
    """
    nr, nc = op.shape
    fx = np.zeros((nr, nc + 1))
    fy = np.zeros((nr + 1, nc))
    fx[:, 1:-1] = values[: op.n_x_faces].reshape(nr, nc - 1)
    fy[1:-1, :] = values[op.n_x_faces :].reshape(nr - 1, nc)
    return fx, fy


def transport(
    op, x, y, radius, flux_time_integral, h_start, h_end, max_move=0.5, floor=0.0,
    min_substep=None, subcell=False,
):  # fmt: skip
    """Move points with the lava from ``h_start`` to ``h_end`` through the faces' volumes.

    The step's face volumes ``Phi = int f dt / dx`` (m2, per unit face length) take ``h_start``
    to ``h_end`` (``h_end = h_start - div Phi``). Along the straight path
    ``h(s) = (1 - s) h_start + s h_end``, ``s`` from 0 to 1, the same ``Phi`` is carried by the
    velocity ``v(s) = Phi / h(s)``, which conserves the lava exactly (``dh/ds + div(h v) = 0``):
    the points follow ``dx/ds = v(s, x)`` (midpoint rule, sub-steps of at most ``max_move``
    cells). This is Moser's construction of a mass-preserving map between two densities, and it
    holds for any step length, unlike moving by ``dt`` times a velocity.

    ``v`` is taken per cell, ``(Phi_west + Phi_east) / (2 h)`` and likewise north-south, and
    gathered to a point with the weights of :func:`deposit_kernel` at ``radius`` (m): the
    transpose of the deposit, so the particles' volume-weighted displacement equals the first
    moment of the volume that crossed the faces. (Interpolating face values to the particle
    instead misses the volume a front cell passes on to the next one, and the front lags a little
    every step.)

    A gather at least a cell wide is smooth over the cell: the points within one cell move
    together, and a crowd of them smaller than a cell is never parted, however fast the grid
    drains that cell. With ``subcell`` the point also takes the part of the face-interpolated
    velocity that varies within its own cell where that part spreads the cell's points apart,
    ``(xi - 1/2) max(Phi_east - Phi_west, 0) / h`` (``xi`` its position across the cell, 0 to 1)
    and likewise north-south: zero on average over the cell, it parts the points of a cell the
    step drains. Its compressing half (a filling cell) is left out: there the gather, smoothed
    with slower or dry neighbours, does not vanish where the face-interpolated velocity does,
    and the two together make a stagnation point inside the cell that the points collapse onto
    (a hazard member of Piton de la Fournaise: a 681 m deposit in one 45 m cell after one step,
    on 13 m of lava, and the next step collapsed). It needs ``floor > 0`` (the divergence over
    a drained cell's height is unbounded).

    In a cell the step drains completely ``h(s) = (1 - s) h_start`` and ``int v ds`` diverges
    logarithmically as ``s -> 1``; ``floor`` bounds ``h(s)`` below by that share of
    ``max(h_start, h_end)`` in the velocity (0: no bound). A midpoint whose move exceeds twice
    ``max_move`` cells halves the sub-step, down to :data:`MIN_SUBSTEP` of the step, where the
    move is bounded to that length instead (``min_substep`` overrides it; 0 halves the sub-step
    up to 60 times and moves a point at most :data:`MAX_SUBSTEPS` sub-steps).

    Returns the new positions ``(x, y)`` (m).
    """
    nr, nc = op.shape
    fx, fy = face_fields(op, flux_time_integral / op.grid.dx)
    cell_x, cell_y = _face_means(fx, fy)
    # the spreading half of each cell's divergence (see above)
    div_x = np.maximum(fx[:, 1:] - fx[:, :-1], 0.0)
    div_y = np.maximum(fy[1:, :] - fy[:-1, :], 0.0)
    g = op.grid
    fields = (
        cell_x, cell_y, div_x * subcell, div_y * subcell, h_start.reshape(nr, nc),
        h_end.reshape(nr, nc), g.x0, g.y0, g.dx, max_move, floor,
        MIN_SUBSTEP if min_substep is None else min_substep,
    )  # fmt: skip
    helper = helper_thread() if x.shape[0] >= SPLIT_PATHS else None
    if helper is None:
        return _moser_paths(x, y, radius, *fields)
    # every other point on the helper thread (the kernel releases the GIL): the same paths
    odd = helper.submit(_moser_paths, x[1::2].copy(), y[1::2].copy(), radius[1::2].copy(),
                        *fields)  # fmt: skip
    even = _moser_paths(x[0::2].copy(), y[0::2].copy(), radius[0::2].copy(), *fields)
    out_x, out_y = np.empty_like(x), np.empty_like(y)
    (out_x[0::2], out_y[0::2]), (out_x[1::2], out_y[1::2]) = even, odd.result()
    return out_x, out_y


#: From this many points :func:`transport` follows half of them on the helper thread
#: (:func:`lavahazard._jit.helper_thread`).
SPLIT_PATHS = 1000


def _cell_centred(op, face_values):
    """Per cell, the means of a per-face quantity over its west/east and south/north faces."""
    return _face_means(*face_fields(op, face_values))


def _face_means(fx, fy):
    """Per cell, the means of staggered face fields (:func:`face_fields`) over its faces."""
    return 0.5 * (fx[:, :-1] + fx[:, 1:]), 0.5 * (fy[:-1, :] + fy[1:, :])


@nb.njit(**JIT)
def kernel_means(x, y, radius, values, x0, y0, dx):
    """The mean of a per-cell field ``values`` at points, weighted as by :func:`deposit_kernel`.

    ``sum w v / sum w`` over the cells within ``radius`` (m) of each point (0 where none is).
    """
    n_rows, n_cols = values.shape
    out = np.zeros(x.shape[0])
    for p in range(x.shape[0]):
        i0, i1, j0, j1 = _kernel_span(x[p], y[p], radius[p], x0, y0, dx, n_rows, n_cols)
        sv = 0.0
        sw = 0.0
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                w = _kernel_weight(x[p], y[p], radius[p], x0, y0, dx, i, j)
                sv += w * values[j, i]
                sw += w
        if sw > 0.0:
            out[p] = sv / sw
    return out


#: Mean thickness (m) under a point's kernel below which :func:`flow_at` reports no velocity.
DRY_FILM = 1.0e-6


def flow_at(op, x, y, radius, h, fluxes=None):
    """The lava's depth-mean velocity (m s-1) and thickness (m) at points, at heights ``h``.

    The volume flux per unit width (cell-centred means of the face fluxes, as in
    :func:`transport`) and the height are both gathered to each point with the weights of
    :func:`deposit_kernel` at ``radius`` (m), in one pass: the velocity is their ratio
    (momentum over mass: a front cell just wetted, whose own ``q / h`` is unbounded, weighs by
    its small height), the thickness the kernel mean of ``h`` (normalised over the cells
    within the radius, zero where none is). The face fluxes are ``fluxes`` (m3 s-1, per face,
    :meth:`LubricationGrid.fluxes` order) where given, else the lubrication fluxes at ``h``.
    Returns ``(ux, uy, thickness)``.
    """
    nr, nc = op.shape
    cell_x, cell_y = _cell_centred(op, (op.fluxes(h) if fluxes is None else fluxes) / op.grid.dx)
    g = op.grid
    return _gather_flow(x, y, radius, cell_x, cell_y, h.reshape(nr, nc), g.x0, g.y0, g.dx)


@nb.njit(**JIT)
def _gather_flow(x, y, radius, qx, qy, h, x0, y0, dx):
    """The velocity and thickness of :func:`flow_at`, the kernel sums of each point at once.

    ``sum w q / sum w h`` (0 where ``sum w h <= DRY_FILM sum w``) and ``sum w h / sum w``.
    """
    n_rows, n_cols = h.shape
    n = x.shape[0]
    ux = np.zeros(n)
    uy = np.zeros(n)
    thickness = np.zeros(n)
    for p in range(n):
        i0, i1, j0, j1 = _kernel_span(x[p], y[p], radius[p], x0, y0, dx, n_rows, n_cols)
        sx = 0.0
        sy = 0.0
        sh = 0.0
        sw = 0.0
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                w = _kernel_weight(x[p], y[p], radius[p], x0, y0, dx, i, j)
                if w > 0.0:
                    sx += w * qx[j, i]
                    sy += w * qy[j, i]
                    sh += w * h[j, i]
                    sw += w
        # a point whose kernel holds a film under DRY_FILM has no velocity to speak of: its
        # q / h is round-off over round-off (up to 6e18 m/s was reported at a frozen front)
        if sh > DRY_FILM * sw:
            ux[p] = sx / sh
            uy[p] = sy / sh
        if sw > 0.0:
            thickness[p] = sh / sw
    return ux, uy, thickness


#: The shortest sub-step of :func:`transport`'s path parameter ``s`` (which runs from 0 to 1 over
#: the step). Where even this sub-step would carry a point more than ``2 max_move`` cells, its
#: move is shortened to that: the point lags the map there. Such speeds occur where the step's
#: face volumes pass far more lava through a cell than it holds (a pile draining on a steep bed
#: within one step). Following the Picard corrector's own volumes, which circulate there
#: (:func:`advance_picard`), a point went round or back and forth for up to 10^5 sub-steps,
#: 90 % of the transport's time on the crusted ten-day scene. With this bound no
#: point takes more than about 1 / MIN_SUBSTEP sub-steps (``benchmarks/bench_transport.py``).
MIN_SUBSTEP = 1.0 / 1024.0
#: The most sub-steps of one point in :func:`transport`; a point that reaches it stays where it is.
MAX_SUBSTEPS = 100000


@nb.njit(**JIT)
def _moser_velocity(xp, yp, rad, s, px, py, qx, qy, a, b, x0, y0, dx, floor):
    """Kernel gather of the cell velocities ``(px, py) / max((1 - s) a + s b, floor max(a, b))``.

    Plus, from the point's own cell, ``(xi - 1/2) qx / h`` and ``(eta - 1/2) qy / h`` with
    ``(qx, qy)`` the cell's spreading east-west and north-south differences of the faces' values
    (zero without the sub-cell term, see :func:`transport`).
    """
    n_rows, n_cols = a.shape
    ic = int(math.floor((xp - x0) / dx))
    jc = int(math.floor((yp - y0) / dx))
    sub_x = 0.0
    sub_y = 0.0
    if 0 <= ic < n_cols and 0 <= jc < n_rows:
        hc = max((1.0 - s) * a[jc, ic] + s * b[jc, ic], floor * max(a[jc, ic], b[jc, ic]))
        if hc > 0.0:
            sub_x = ((xp - x0) / dx - ic - 0.5) * qx[jc, ic] / hc
            sub_y = ((yp - y0) / dx - jc - 0.5) * qy[jc, ic] / hc
    i0, i1, j0, j1 = _kernel_span(xp, yp, rad, x0, y0, dx, n_rows, n_cols)
    vx = 0.0
    vy = 0.0
    total = 0.0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            w = _kernel_weight(xp, yp, rad, x0, y0, dx, i, j)
            total += w
            if w > 0.0:
                h = max((1.0 - s) * a[j, i] + s * b[j, i], floor * max(a[j, i], b[j, i]))
                if h > 0.0:
                    vx += w * px[j, i] / h
                    vy += w * py[j, i] / h
    if total <= 0.0:
        return sub_x, sub_y
    return vx / total + sub_x, vy / total + sub_y


@nb.njit(**JIT)
def _moser_paths(x, y, radius, px, py, qx, qy, a, b, x0, y0, dx, max_move, floor, min_ds):
    n = x.shape[0]
    out_x = x.copy()
    out_y = y.copy()
    longest = 2.0 * max_move * dx
    for k in range(n):
        xp = x[k]
        yp = y[k]
        rad = radius[k]
        s = 0.0
        for _ in range(MAX_SUBSTEPS):
            if s >= 1.0:
                break
            vx, vy = _moser_velocity(xp, yp, rad, s, px, py, qx, qy, a, b, x0, y0, dx, floor)
            speed = math.sqrt(vx * vx + vy * vy)
            ds = 1.0 - s
            if speed * ds > max_move * dx:
                ds = max(max_move * dx / speed, min(min_ds, ds))
            for _ in range(60):  # midpoint rule; a midpoint that jumps far halves the sub-step
                mx, my = _moser_velocity(
                    xp + 0.5 * ds * vx, yp + 0.5 * ds * vy, rad, s + 0.5 * ds, px, py, qx, qy, a, b,
                    x0, y0, dx, floor,
                )  # fmt: skip
                move = math.sqrt(mx * mx + my * my) * ds
                if move <= longest:
                    break
                if 0.5 * ds < min_ds:  # the shortest sub-step: its move is bounded
                    mx *= longest / move
                    my *= longest / move
                    break
                ds *= 0.5
            xp += ds * mx
            yp += ds * my
            s += ds
        out_x[k] = xp
        out_y[k] = yp
    return out_x, out_y


@dataclass
class StageResult:
    """What one grid implicit step computed.

    Attributes
    ----------
    h_end : ndarray of float, shape (n_rows, n_cols)
        Heights at the end of the step (m).
    moved : ndarray of float
        ``int f dt`` per face over the step (:meth:`LubricationGrid.fluxes` order), for
        :func:`transport`.
    error : float
        Local error estimate: ``sum |e|`` over ``sum h_2``, the share of the lava's volume the
        step may have misplaced, with ``e = (I - gamma dt J)^-1 dt (1 - gamma) (F_1 - F_2)``.
    iterations : int
        Newton iterations of all stages.
    factorisations : int
        LU factorisations of all stages (the other iterations reuse factors).
    residual : float
        The largest final relative residual of the stages.
    backward_euler : bool
        The step fell back to backward Euler (see :func:`advance`).
    shortfall : float
        The share of the volume the second stage asked of dry cells (see :func:`advance`).
    """

    h_end: np.ndarray
    moved: np.ndarray
    error: float
    iterations: int
    factorisations: int
    residual: float
    backward_euler: bool
    shortfall: float


def advance(op, h_start, dt, tol=1e-8, max_shortfall=POSITIVITY_SHARE):
    """One step of Alexander's L-stable SDIRK2 on ``dh/dt = F(h)`` from ``h_start`` (flattened).

    ``h_1 = h_0 + gamma dt F(h_1)``, ``h_2 = h_0 + dt ((1 - gamma) F(h_1) + gamma F(h_2))``; the
    volume that crossed each face is ``dt ((1 - gamma) f(h_1) + gamma f(h_2))``, so the face
    displacements move the lava as the heights did. The error estimate is the difference from the
    first-order ``h_0 + dt F(h_2)``, ``dt (1 - gamma) (F(h_1) - F(h_2))``.

    The second stage's right-hand side ``h_0 + (1 - gamma) / gamma (h_1 - h_0)`` is negative
    in a cell the first stage drained of more than 41 % of its lava (``h_1 < 0.586 h_0``): the
    second-order step then asks a dry cell for lava, and the stage keeps the cell dry instead.
    If that shortfall exceeds ``max_shortfall`` (:data:`POSITIVITY_SHARE`) of the volume, the step
    is taken by backward Euler instead (first order, positive and conservative at any ``dt``).
    Either way the shortfall's share is added to the error, so that the step controller shortens
    the next try.
    """
    g = SDIRK_GAMMA
    keep = ~op.sink
    h1, i1 = op.solve_stage(h_start, h_start, g * dt, tol=tol)
    f1_rate = (h1 - h_start) / (g * dt)
    rhs = h_start + dt * (1.0 - g) * f1_rate
    # the second stage starts from the first's heights: the linear extrapolation to the step's
    # end (h0 + (h1 - h0) / gamma) overshoots at fronts and in freezing lobes (day 6 of the
    # ten-day scene, 2.4 h: 1945 LU factorisations from it, 1008 from h1)
    guess = h1
    # both stages solve with the matrix form I - gamma dt J: the first's factors start the second
    h2, i2 = op.solve_stage(guess, rhs, g * dt, tol=tol, factor=i1["factor"])
    f2_rate = (h2 - rhs) / (g * dt)
    # Shampine's filter: the raw estimate also holds the stiff, short-wave part of the heights
    # (particle noise in the deposit) that the L-stable stages damp correctly in one step; the
    # solve with I - gamma dt J removes it and leaves the error of the resolved flow. The second
    # stage's last factors serve (J near h2), unless the estimate reaches cells they leave out.
    raw = np.where(keep, dt * (1.0 - g) * (f1_rate - f2_rate), 0.0)
    factor = i2["factor"]
    support = raw != 0.0
    if factor is None or not factor.covers(support):
        cells = op.live_cells(h2, rhs) | support
        factor = op.factorise(h2, g * dt, None, cells)
        i2["factorisations"] += 1
    volume = max(float(np.sum(h_start[keep])) + dt * float(np.sum(op.q[keep])), 1e-30)
    err = _filtered_norm(factor.solve(raw).reshape(op.shape), volume)
    iterations = i1["iterations"] + i2["iterations"]
    factorisations = i1["factorisations"] + i2["factorisations"]
    residual = max(i1["residual"], i2["residual"])
    shortfall = i2["clipped"] / volume
    if shortfall <= max_shortfall:
        moved = dt * ((1.0 - g) * op.fluxes(h1) + g * op.fluxes(h2))
        return StageResult(
            h2.reshape(op.shape), moved, err + shortfall, iterations, factorisations, residual,
            False, shortfall,
        )  # fmt: skip
    hb, ib = op.solve_stage(h1, h_start, dt, tol=tol)
    return StageResult(
        hb.reshape(op.shape), dt * op.fluxes(hb), err + shortfall,
        iterations + ib["iterations"], factorisations + ib["factorisations"],
        max(residual, ib["residual"]), True, shortfall,
    )  # fmt: skip


def fill_dry(values, wet, default, rings):
    """Extend a per-cell field from the wet cells into the dry ones, ring by ring.

    Each of ``rings`` passes gives a dry cell beside wet (or already filled) cells the mean of
    their values (its 3 x 3 neighbourhood); cells still unreached get ``default``. Used for the
    mobility coefficient of cells the lava may enter within a step (the front's own, not the
    eruption's).
    """
    return _fill_dry(
        np.ascontiguousarray(values, dtype=np.float64), np.ascontiguousarray(wet, dtype=np.bool_),
        float(default), int(rings),
    )  # fmt: skip


@nb.njit(**JIT)
def _fill_dry(values, wet, default, rings):
    """:func:`fill_dry` ring by ring from a list of the last ring's cells (each cell seen once)."""
    n_rows, n_cols = values.shape
    v = np.where(wet, values, 0.0)
    known = wet.copy()
    queued = wet.copy()
    last = np.flatnonzero(wet.ravel())
    ring = np.empty(n_rows * n_cols, dtype=np.int64)
    for _ in range(rings):
        m = 0
        for k in last:  # the unknown cells beside the last ring: the next ring
            j, i = k // n_cols, k % n_cols
            for jj in range(max(j - 1, 0), min(j + 2, n_rows)):
                for ii in range(max(i - 1, 0), min(i + 2, n_cols)):
                    if not queued[jj, ii]:
                        queued[jj, ii] = True
                        ring[m] = jj * n_cols + ii
                        m += 1
        if m == 0:
            break
        for r in range(m):
            j, i = ring[r] // n_cols, ring[r] % n_cols
            total = 0.0
            count = 0
            for jj in range(max(j - 1, 0), min(j + 2, n_rows)):
                for ii in range(max(i - 1, 0), min(i + 2, n_cols)):
                    if known[jj, ii]:
                        total += v[jj, ii]
                        count += 1
            v[j, i] = total / count
        for r in range(m):
            known[ring[r] // n_cols, ring[r] % n_cols] = True
        last = ring[:m].copy()
    for j in range(n_rows):
        for i in range(n_cols):
            if not known[j, i]:
                v[j, i] = default
    return v


#: A Picard face whose surface difference is at most this share of its height difference (a
#: level surface over a stepped bed, to round-off) carries no lava (:func:`_picard_system`).
LEVEL_SHARE = 1.0e-9


@nb.njit(**JIT)
def _picard_system(h_start, h_lag, b, c, q, sink, left, right, n_rows, n_cols, dt, inv_dx2):
    """The Picard step's matrix (CSC), right-hand side and face coefficients.

    Each face's flux ``K_f (S_L - S_R)``, ``K_f`` as in :func:`_face_terms` at ``h_lag``, is
    split into a diffusive part ``K_f (h_L - h_R)`` (symmetric weights ``dt K_f / dx^2``) and
    the bed's part ``K_f (b_L - b_R)``, advection from the cell with the higher bed (the
    donor): ``u h_donor`` with the face's velocity ``u = K_f (b_L - b_R) / h_donor`` at
    ``h_lag`` (``max(h_L, h_R)`` where the donor is dry there). Where the bed falls towards
    the cell the surface rises to (lava lying against a rising slope, the donor the thin cell
    up the slope), that velocity is unbounded as the donor thins while ``K_f`` is the thick
    cell's: there the whole flux is taken as diffusion of ``h``, with the weight
    ``K_f (S_L - S_R) / (h_L - h_R)`` (between 0 and ``K_f``: the two differences have the
    same sign and ``|S_L - S_R| < |h_L - h_R|``), and no advection. (Split into a diffusion
    and an advection from a 0.02 m donor, such faces passed 10^5 m3 in one step of the ten-day
    scene through cells holding 0.1 m.) At ``h = h_lag`` the parts sum to the flux exactly. A
    face whose surface difference is at most :data:`LEVEL_SHARE` of its height difference
    carries nothing: a lake at rest stays exactly at rest, where the split
    with the predictor's round-off in ``h_lag`` moved it by 10^-8 at 10^4 explicit limits. The
    matrix
    ``I + dt (L + A)`` has non-positive off-diagonal entries and column sums 1 (each face
    takes from one cell what it gives the other): a nonsingular M-matrix, whose inverse is
    non-negative, so the heights stay non-negative at any step.

    The unknowns are the cells, sinks excepted, that a face with ``K_f > 0`` touches, numbered
    in the cells' order, so that each column's rows come sorted (the neighbours below, left,
    the cell, right, above). Returns ``(cells, data, indices, indptr, rhs, base, kf, speed)``:
    the unknowns' cells, the CSC arrays, the right-hand side ``h_0 + dt q`` of the unknowns and
    of every cell (sinks 0), and per face ``K_f`` and ``u`` signed from left to right.
    """
    n = n_rows * n_cols
    nf = left.shape[0]
    kf = np.empty(nf)
    speed = np.zeros(nf)
    diag = np.ones(n)
    # the off-diagonal entry of each face in the column of its left and its right cell
    to_left = np.zeros(nf)  # row L, column R
    to_right = np.zeros(nf)  # row R, column L
    a_dt = dt * inv_dx2
    for f in range(nf):
        i, j = left[f], right[f]
        hl = h_lag[i] if not sink[i] and h_lag[i] > 0.0 else 0.0
        hr = h_lag[j] if not sink[j] and h_lag[j] > 0.0 else 0.0
        if hl == 0.0 and hr == 0.0:  # two dry cells: K_f = 0 (most of the window's faces)
            kf[f] = 0.0
            continue
        k = _face_k(hl, hr, b[i], b[j], c[i], c[j])
        kf[f] = k
        if k <= 0.0:
            continue
        db = b[i] - b[j]
        dh = hl - hr
        ratio = (dh + db) / dh if db != 0.0 and dh != 0.0 else 1.0
        if abs(ratio) <= LEVEL_SHARE:
            kf[f] = 0.0  # a level surface: the face carries nothing (see above)
            continue
        if 0.0 < ratio < 1.0:
            # the bed falls towards the cell the surface rises to (lava against a rising
            # slope): the flux as diffusion of h alone, K_f (S_L - S_R) / (h_L - h_R) in
            # (0, 1) times K_f (see above); no advection
            k *= ratio
            kf[f] = k
            w = a_dt * k
            diag[i] += w
            diag[j] += w
            to_left[f] -= w
            to_right[f] -= w
            continue
        w = a_dt * k
        diag[i] += w
        diag[j] += w
        to_left[f] -= w
        to_right[f] -= w
        h_d = hl if db >= 0.0 else hr
        if h_d <= 0.0:
            h_d = max(hl, hr)
        u = k * abs(db) / h_d
        speed[f] = u if db >= 0.0 else -u
        if u > 0.0:
            a = a_dt * u
            if db >= 0.0:  # the left cell gives: its column takes a from it, R's row gains it
                diag[i] += a
                to_right[f] -= a
            else:
                diag[j] += a
                to_left[f] -= a
    unknown = np.full(n, -1, dtype=np.int64)
    for f in range(nf):
        if kf[f] > 0.0:
            if not sink[left[f]]:
                unknown[left[f]] = 0
            if not sink[right[f]]:
                unknown[right[f]] = 0
    cells, data, indices, indptr = _csc_matrix(unknown, diag, to_left, to_right, kf, n_cols)
    rhs = np.empty(cells.size)
    base = np.zeros(n)
    for k in range(n):
        if not sink[k]:
            base[k] = h_start[k] + dt * q[k]
    for u_k in range(cells.size):
        rhs[u_k] = base[cells[u_k]]
    return cells, data, indices, indptr, rhs, base, kf, speed


@nb.njit(**JIT)
def _csc_matrix(unknown, diag, to_left, to_right, kf, n_cols):
    """The five-point matrix of the cells with ``unknown >= 0`` (numbered here, in cell order).

    ``diag`` per cell, and per face its entry in its left cell's row (``to_left``) and in its
    right cell's (``to_right``), for the faces with ``kf > 0``. Each column's rows come sorted
    (the neighbours below, left, the cell, right, above). Returns ``(cells, data, indices,
    indptr)``: the unknowns' cells and the CSC arrays.
    """
    n = unknown.shape[0]
    n_rows = n // n_cols
    n_xf = n_rows * (n_cols - 1)
    m_u = 0
    for k in range(n):
        if unknown[k] >= 0:
            unknown[k] = m_u
            m_u += 1
    cells = np.empty(m_u, dtype=np.int64)
    indptr = np.empty(m_u + 1, dtype=np.int32)
    data = np.empty(5 * m_u)
    indices = np.empty(5 * m_u, dtype=np.int32)
    pos = 0
    for k in range(n):
        u_k = unknown[k]
        if u_k < 0:
            continue
        cells[u_k] = k
        indptr[u_k] = pos
        row, col = k // n_cols, k % n_cols
        # the faces of cell k: below (k - n_cols is its left), left (k - 1), right, above
        if row > 0:
            f = n_xf + (row - 1) * n_cols + col
            if unknown[k - n_cols] >= 0 and kf[f] > 0.0:
                data[pos], indices[pos] = to_left[f], unknown[k - n_cols]
                pos += 1
        if col > 0:
            f = row * (n_cols - 1) + col - 1
            if unknown[k - 1] >= 0 and kf[f] > 0.0:
                data[pos], indices[pos] = to_left[f], unknown[k - 1]
                pos += 1
        data[pos], indices[pos] = diag[k], u_k
        pos += 1
        if col < n_cols - 1:
            f = row * (n_cols - 1) + col
            if unknown[k + 1] >= 0 and kf[f] > 0.0:
                data[pos], indices[pos] = to_right[f], unknown[k + 1]
                pos += 1
        if row < n_rows - 1:
            f = n_xf + row * n_cols + col
            if unknown[k + n_cols] >= 0 and kf[f] > 0.0:
                data[pos], indices[pos] = to_right[f], unknown[k + n_cols]
                pos += 1
    indptr[m_u] = pos
    return cells, data[:pos], indices[:pos], indptr


@nb.njit(**JIT)
def _potential_system(kf, sink, left, right, n_rows, n_cols, a_dt):
    """The weighted Laplacian ``sum_f a_dt K_f (phi_k - phi_nb)`` of :func:`loop_free_volumes`.

    The unknowns are the cells, sinks excepted, that a face with ``K_f > 0`` touches; a sink
    neighbour holds ``phi = 0``. The diagonal is raised by :data:`POTENTIAL_SHIFT` of itself:
    the Laplacian of a group of cells that touches no sink is singular (its volumes sum to
    zero, so only the level of its ``phi``, which moves nothing, is left to the shift), and a
    group joined to the rest through faces of mobility below round-off of its own is singular
    in floating point (thin front faces of 10^-90 beside 500 m3 s-1 on the ten-day scene).
    Returns ``(cells, data, indices, indptr)`` as :func:`_csc_matrix`.
    """
    n = n_rows * n_cols
    nf = left.shape[0]
    diag = np.zeros(n)
    off = np.zeros(nf)
    unknown = np.full(n, -1, dtype=np.int64)
    for f in range(nf):
        if kf[f] > 0.0:
            w = a_dt * kf[f]
            diag[left[f]] += w
            diag[right[f]] += w
            off[f] = -w
            if not sink[left[f]]:
                unknown[left[f]] = 0
            if not sink[right[f]]:
                unknown[right[f]] = 0
    for k in range(n):
        diag[k] *= 1.0 + POTENTIAL_SHIFT
    return _csc_matrix(unknown, diag, off, off, kf, n_cols)


#: The relative shift of the diagonal of :func:`loop_free_volumes`' Laplacian
#: (:func:`_potential_system`), whose error one step of iterative refinement takes out.
POTENTIAL_SHIFT = 1.0e-12


def loop_free_volumes(op, kf, change, dt):
    """Face volumes (m3) that take each cell's lava by ``change`` (m), as a gradient flow.

    ``moved_f = dt K_f (phi_L - phi_R)`` with ``sum_f dt K_f (phi_k - phi_nb) / dx^2 =
    change_k`` (the lava a cell gives, start and supply less end) for every cell a face with
    ``K_f > 0`` (m3 s-1, per face) touches: the flux of a potential weighted by the faces'
    mobilities, as the lubrication flux ``-K grad S`` is. Any set of face volumes with the
    same divergence takes the heights from start to end; this one holds no loop, through
    which a linearised step's volumes can circulate (:func:`advance_picard`). One sparse LU.
    """
    return _loop_free_beside(op, kf, dt)(change)()


def _loop_free_solve(op, kf, cells, lu, change, dt):
    """:func:`loop_free_volumes` from the factorised potential system ``lu`` of ``cells``."""
    phi = np.zeros(op.shape[0] * op.shape[1])
    no_advection = np.zeros_like(kf)
    if cells.size:
        phi[cells] = lu.solve(change[cells])
        # one step of iterative refinement takes out the diagonal shift's error (the residual
        # summed as here: in _divergence's order its round-off alone takes the chaotic ten-day
        # scene to another footprint, 53.5 against 63.3 ha)
        moved = _face_volumes(phi, kf, no_advection, op.left, op.right, dt)
        n = phi.shape[0]
        given = np.bincount(op.left, moved, n) - np.bincount(op.right, moved, n)
        phi[cells] += lu.solve(change[cells] - given[cells] * op.inv_dx2)
    return _face_volumes(phi, kf, no_advection, op.left, op.right, dt)


@nb.njit(**JIT)
def _face_volumes(h, kf, speed, left, right, dt):
    """``dt`` times each face's flux at the new heights ``h``: diffusion plus upwind advection."""
    nf = left.shape[0]
    moved = np.empty(nf)
    for f in range(nf):
        hl, hr = h[left[f]], h[right[f]]
        u = speed[f]
        moved[f] = dt * (kf[f] * (hl - hr) + u * (hl if u >= 0.0 else hr))
    return moved


def picard_solve(op, h_start, h_lag, dt):
    """Backward Euler with the face mobilities and bed velocities frozen at ``h_lag``.

    ``h - dt (div(K_f grad h) - div(u h)) = h_0 + dt q`` with ``K_f = K_f(h_lag)`` and the
    bed's advection ``u`` from :func:`_picard_system`: one sparse LU of an M-matrix, so the
    heights stay non-negative and the faces' volumes (``dt`` times the flux at the new
    heights) conserve the lava exactly. Only the cells a face with ``K_f > 0`` touches are
    unknowns; every other cell takes ``h_0 + dt q`` (no face of it carries lava), the sinks
    stay dry (what flows into them leaves).

    Returns ``(h, moved)``: end heights (flattened) and ``moved`` per face
    (:meth:`LubricationGrid.fluxes` units times s, for :func:`transport`).
    """
    h, kf, speed = _picard_heights(op, h_start, h_lag, dt)
    return h, _face_volumes(h, kf, speed, op.left, op.right, dt)


def _picard_heights(op, h_start, h_lag, dt):
    """The end heights of :func:`picard_solve`, with each face's frozen ``K_f`` and ``u``."""
    cells, *csc, rhs, h, kf, speed = _picard_assembly(op, h_start, h_lag, dt)
    return _solve_into(h, cells, csc, rhs, op.shape[1]), kf, speed


def _solve_into(h, cells, csc, rhs, n_cols):
    """Solve an assembled Picard system and write its heights (m) into ``h`` at ``cells``."""
    if cells.size:
        h[cells] = np.maximum(_grid_lu(cells, n_cols, *csc).solve(rhs), 0.0)  # round-off
    return h


def _picard_assembly(op, h_start, h_lag, dt):
    """:func:`_picard_system` of the operator ``op``."""
    return _picard_system(
        h_start, h_lag, op.b, op.c, op.q, op.sink, op.left, op.right, *op.shape, dt, op.inv_dx2
    )


def _grid_lu(cells, n_cols, data, indices, indptr):
    """LU of an M-matrix or SPD system (CSC, symmetric pattern) whose unknowns are ``cells``.

    :func:`lavahazard.grid_lu.factor` (nested dissection on the cells' grid positions, no
    pivoting, compiled); SuperLU (:func:`_csc_lu`) where a pivot comes out non-positive.
    """
    return grid_lu.factor(cells, n_cols, data, indices, indptr) or _csc_lu(data, indices, indptr)


def _csc_lu(data, indices, indptr):
    """SuperLU of the square CSC matrix given by its arrays, whose pattern is symmetric.

    A symmetric minimum degree ordering on the pattern and a diagonal pivot unless it is below a
    tenth of its column's largest entry (SuperLU's symmetric mode; 1.6 ms against COLAMD's
    2.0 ms for the ~550-cell systems of the ten-day scene, docs/performance.md).
    """
    m = indptr.shape[0] - 1
    return spla.splu(
        sp.csc_matrix((data, indices, indptr), shape=(m, m)), permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.1, options={"SymmetricMode": True},
    )  # fmt: skip


def _loop_free_beside(op, kf, dt):
    """:func:`loop_free_volumes` of the mobilities ``kf``, for a change that comes later.

    Returns ``give``: ``give(change)`` hands over each cell's change (m) and returns
    ``collect``, whose call returns the face volumes. Before the change comes the potential
    system is factorised, on the helper thread (:func:`lavahazard._jit.helper_thread`) while
    the caller works on, where there is one, and the volumes are solved there while the caller
    works on until it collects them.
    There the factors are made, used and freed on that thread: SciPy's SuperLU frees its memory
    only on the thread that allocated it (a factorisation freed on another thread keeps its
    ~2 MB; 1.1 GB over two days of the ten-day scene). ``give(None)`` abandons it.
    """
    cells, *csc = _potential_system(
        kf, op.sink, op.left, op.right, *op.shape, dt * op.inv_dx2
    )  # fmt: skip
    helper = helper_thread() if cells.size else None
    n_cols = op.shape[1]
    if helper is None:
        lu = _grid_lu(cells, n_cols, *csc) if cells.size else None

        def give(change):
            moved = None if change is None else _loop_free_solve(op, kf, cells, lu, change, dt)
            return lambda: moved

        return give
    handed = Future()

    def work():
        lu = _grid_lu(cells, n_cols, *csc)
        change = handed.result()
        return None if change is None else _loop_free_solve(op, kf, cells, lu, change, dt)

    done = helper.submit(work)

    def give(change):
        handed.set_result(change)
        return done.result

    return give


def advance_picard(op, h_start, dt):
    """One linearly implicit step on ``dh/dt = F(h)`` from ``h_start`` (flattened): three solves.

    The predictor is backward Euler with the mobilities of the step's start
    (:func:`picard_solve` at ``K_f(h_0)``), the corrector the same with the mobilities of the
    larger of each cell's start and predicted heights (``K_f(max(h_0, h_p))``): the front cells
    the predictor wetted carry lava on, and the cells it drained still pass theirs on. Each is a
    single sparse LU of an M-matrix, positive and conservative. (Frozen at the predictor's end,
    ``K_f(h_p)``, the corrector held the lava of every cell the predictor had drained: Huppert
    constant flux at 4 m, a 19 m column on the vent and the lubrication advisory; at the
    midpoint ``(h_0 + h_p) / 2`` the constant-volume front lagged 3.1-3.3 %. With the larger
    height: fronts +0.07 / -0.14 / -0.20 %, and 630 m3 within 10 m of the constant-flux vent
    against explicit Euler's 630.) A front advances at most one cell per solve
    (a dry cell's mobility is zero until the solve that wets it), so a step that should carry it
    farther shows as a difference between predictor and corrector; that difference, like the
    local error of backward Euler of order ``dt^2``, is the error estimate (filtered and normed
    as in :func:`advance`).

    The faces' volumes returned for the particles (:func:`transport`) are not the corrector's
    own but :func:`loop_free_volumes` of its mobilities and the cells' change: the same heights
    at the end, through a gradient flow as the lubrication flux is. The corrector's flux,
    diffusion at the new heights plus advection at the frozen ones, is not a gradient where the
    two levels differ: around a pile that drains within the step it circulates (2-5 x 10^4 m3
    round a 2 x 2 block of the ten-day scene holding 6 m), and the particles, carried round,
    gathered in crowds of hundreds in one cell (a 276 m deposit where the grid solved 16 m).
    """
    keep = ~op.sink
    hp = _picard_heights(op, h_start, h_start, dt)[0]
    cells, *csc, rhs, hc, kf, _ = _picard_assembly(op, h_start, np.maximum(h_start, hp), dt)
    # the loop-free system needs the corrector's mobilities only: both are factorised at once
    give = _loop_free_beside(op, kf, dt)
    try:
        _solve_into(hc, cells, csc, rhs, op.shape[1])
    except BaseException:
        with contextlib.suppress(Exception):  # the helper's own failure must not hide this one
            give(None)
        raise
    supplied = np.where(keep, h_start + dt * op.q, 0.0)
    collect = give(supplied - hc)
    # the error estimate while the helper solves for the volumes
    diff = np.where(keep, hc - hp, 0.0).reshape(op.shape)
    volume = max(float(np.sum(h_start[keep])) + dt * float(np.sum(op.q[keep])), 1e-30)
    err = _filtered_norm(diff, volume)
    moved = collect()
    return StageResult(hc.reshape(op.shape), moved, err, 2, 3, 0.0, False, 0.0)


def _filtered_norm(change, volume):
    """``sum |change|`` over ``volume`` after :data:`ERROR_SMOOTHING_PASSES` box filters."""
    change = np.ascontiguousarray(change, dtype=np.float64)
    return _filtered_sum(change, ERROR_SMOOTHING_PASSES) / volume


@nb.njit(**JIT)
def _filtered_sum(change, passes):
    """``sum |change|`` after ``passes`` 3 x 3 box means (zeros beyond the window's edge).

    Each mean is a sum along the rows and then along the columns, over the nonzero cells'
    bounding box grown by ``passes`` cells: nothing beyond it is reached.
    """
    n_rows, n_cols = change.shape
    j0, j1, i0, i1 = n_rows, -1, n_cols, -1
    for j in range(n_rows):
        for i in range(n_cols):
            if change[j, i] != 0.0:
                j0, j1 = min(j0, j), max(j1, j)
                i0, i1 = min(i0, i), max(i1, i)
    if j1 < 0:
        return 0.0
    j0, j1 = max(j0 - passes, 0), min(j1 + passes + 1, n_rows)
    i0, i1 = max(i0 - passes, 0), min(i1 + passes + 1, n_cols)
    a = change[j0:j1, i0:i1].copy()
    m_rows, m_cols = a.shape
    row_sum = np.empty_like(a)
    for _ in range(passes):
        for j in range(m_rows):
            for i in range(m_cols):
                t = a[j, i]
                if i > 0:
                    t += a[j, i - 1]
                if i < m_cols - 1:
                    t += a[j, i + 1]
                row_sum[j, i] = t
        for j in range(m_rows):
            for i in range(m_cols):
                t = row_sum[j, i]
                if j > 0:
                    t += row_sum[j - 1, i]
                if j < m_rows - 1:
                    t += row_sum[j + 1, i]
                a[j, i] = t / 9.0
    total = 0.0
    for j in range(m_rows):
        for i in range(m_cols):
            total += abs(a[j, i])
    return total
