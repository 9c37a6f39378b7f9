"""The lubrication equation on a background grid: the height solve of the grid implicit step.

The thin-layer (Stokes-limit) equation the particles obey is a nonlinear diffusion,

``dh/dt = div(K(h) grad S) + q``,  ``K = rho g h^3 / (3 mu)``,  ``S = b + h``,

with ``q`` the vents' supply (m s-1). On a grid of square cells it is discretised with two-point
fluxes: across the face between cells ``L`` and ``R`` the volume flux per unit width is
``K_f (S_L - S_R) / dx`` with ``K_f`` the mean of the two cells' mobilities, capped at the
upwind cell's (:meth:`LubricationGrid._face_mobility`), so a dry cell beside a wet one is wetted,
a dry bank is never drained, and a front advances by as many cells in a step as the physics asks.
Each implicit stage is solved by Newton's method on the full
nonlinearity (the mobility at the new time level), so the step is bounded by accuracy only.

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

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._jit import JIT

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
    ``dx``; a point beyond the window goes to its nearest cell.
    """
    for p in range(x.shape[0]):
        rad = radius[p]
        total = _kernel_total(x[p], y[p], rad, x0, y0, dx, n_rows, n_cols)
        if total <= 0.0:
            i = min(max(int(math.floor((x[p] - x0) / dx)), 0), n_cols - 1)
            j = min(max(int(math.floor((y[p] - y0) / dx)), 0), n_rows - 1)
            out[j, i] += weight[p]
            continue
        i0, i1, j0, j1 = _kernel_span(x[p], y[p], rad, x0, y0, dx, n_rows, n_cols)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                w = _kernel_weight(x[p], y[p], rad, x0, y0, dx, i, j)
                if w > 0.0:
                    out[j, i] += weight[p] * w / total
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
        k_up = kl if up_left else kr
        if mean <= k_up:
            kf[f], dkf_l[f], dkf_r[f] = mean, 0.5 * dkl, 0.5 * dkr
        elif up_left:
            kf[f], dkf_l[f], dkf_r[f] = kl, dkl, 0.0
        else:
            kf[f], dkf_l[f], dkf_r[f] = kr, 0.0, dkr
        ds[f] = d
    return kf, dkf_l, dkf_r, ds


@nb.njit(**JIT)
def _divergence(flux, left, right, q, inv_dx2):
    """``q`` minus the net outflow of each cell, ``(sum out - sum in) / dx^2``."""
    out = q.copy()
    for f in range(left.shape[0]):
        out[left[f]] -= flux[f] * inv_dx2
        out[right[f]] += flux[f] * inv_dx2
    return out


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
        idx = np.arange(nr * nc).reshape(nr, nc)
        # faces as (left/lower cell, right/upper cell) index pairs
        self.left = np.concatenate([idx[:, :-1].ravel(), idx[:-1, :].ravel()])
        self.right = np.concatenate([idx[:, 1:].ravel(), idx[1:, :].ravel()])
        self.n_x_faces = nr * (nc - 1)
        self.c = coefficient.ravel()
        self.sink = np.zeros(nr * nc, dtype=bool) if sink is None else sink.ravel()
        self.b = bed.ravel()
        self.q = supply.ravel()
        self.inv_dx2 = 1.0 / grid.dx**2
        # the Newton matrix's sparsity (four entries per face and the diagonal), in CSC order,
        # computed once: each solve then only sums its values into place
        n = nr * nc
        diag = np.arange(n)
        self._rows = np.concatenate([self.left, self.left, self.right, self.right, diag])
        self._cols = np.concatenate([self.left, self.right, self.left, self.right, diag])
        keys, self._slot = np.unique(self._cols * n + self._rows, return_inverse=True)
        self._indices = (keys % n).astype(np.int32)
        self._indptr = np.searchsorted(keys // n, np.arange(n + 1)).astype(np.int32)

    def _face_mobility(self, h):
        """Per face: ``K_f``, its derivatives in ``h_L`` and ``h_R``, and ``S_L - S_R``.

        ``K_f = min((K_L + K_R) / 2, K_up)`` with ``K = c h^3`` each cell's own mobility and
        ``K_up`` that of the cell with the higher surface (the one the lava leaves): the mean
        where lava flows from thick to thin (a front cell wets the dry one beside it), never
        more than the upwind cell has, so a dry cell never loses lava (the mean alone would let
        a dry cell on a bank above the lava drain lava it does not have) and the flux still
        vanishes with the surface gradient (a lake at rest stays at rest). ``K_f`` is continuous
        in ``h``: the upwind side switches where ``S_L = S_R`` and the flux is zero.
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
        return sp.csr_matrix(
            (self._jacobian_entries(h), (self._rows[:m], self._cols[:m])), shape=(n, n)
        )

    def newton_matrix(self, h, a_dt, fixed=None):
        """``I - a_dt dF/dh`` at ``h`` (CSC), the sinks' (and ``fixed``'s) rows the identity."""
        hold = self.sink if fixed is None else (self.sink | fixed)
        n = h.size
        vals = np.concatenate([-a_dt * self._jacobian_entries(h), np.ones(n)])
        m = 4 * self.left.size
        vals[:m][hold[self._rows[:m]]] = 0.0
        data = np.bincount(self._slot, weights=vals, minlength=self._indices.size)
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(n, n))

    def _newton_step(self, h, a_dt, fixed, res, rhs):
        """Solve the Newton system for the step ``dh``, on the cells that can change only.

        A cell that is dry, has no wet neighbour and no positive right-hand side or supply has
        an identity row and a zero residual ``min(0, -rhs)`` (nothing can reach it within the
        stage), and so does a sink: they are left out of the factorisation, which on a window
        around a thin lobe is most of the cells.
        """
        live = (h > 0.0) | (rhs > 0.0) | (self.q > 0.0)
        near = live.copy()
        near[self.left[live[self.right]]] = True
        near[self.right[live[self.left]]] = True
        near &= ~self.sink
        a = self.newton_matrix(h, a_dt, fixed=fixed)
        if near.all():
            return spla.spsolve(a, -res)
        dh = np.zeros_like(res)
        idx = np.flatnonzero(near)
        if idx.size:
            dh[idx] = spla.spsolve(a[idx][:, idx].tocsc(), -res[idx])
        return dh

    def solve_stage(self, h_start, rhs, a_dt, tol=1e-10, max_iter=60, continuation=3):
        """Solve ``h - a_dt F(h) = rhs`` with ``h >= 0`` from ``h_start`` (semismooth Newton).

        The stage is the complementarity problem ``h >= 0``, ``G(h) = h - a_dt F(h) - rhs >= 0``,
        ``h G = 0``: where the right-hand side would drain a cell below empty (the second SDIRK
        stage's ``rhs`` can be negative in a cell the first stage emptied), the cell stays dry
        and the shortfall is not drawn from its neighbours. Newton's method runs on the residual
        ``min(h, G)`` (Qi and Sun 1993), rows where ``h < G`` held at ``h = 0``, with a
        backtracking line search. Returns ``(h, info)`` with the iterations and the final
        residual relative to the largest ``|rhs|`` and the lava the dry cells could not give
        (``sum max(G, 0)``, m, summed over cells).

        Where Newton's method does not converge from ``h_start`` (very long steps: the problem
        nears the degenerate steady state), the stage is solved first for ``a_dt / 8`` and the
        result used as the start (continuation in the step, at most ``continuation`` levels).
        """
        keep = ~self.sink
        rhs = np.where(keep, rhs, 0.0)
        h = np.where(keep, np.maximum(h_start, 0.0), 0.0)
        scale = max(float(np.abs(rhs).max()), 1e-30)

        def residual(hh):
            g = hh - a_dt * self.rate(hh) - rhs
            return np.where(keep, np.minimum(hh, g), hh), g

        res, g = residual(h)
        norm = float(np.abs(res).max()) / scale
        it = 0
        for it in range(1, max_iter + 1):
            if norm < tol:
                it -= 1
                break
            dh = self._newton_step(h, a_dt, h < g, res, rhs)
            step = 1.0
            for _ in range(12):
                h_new = np.maximum(h + step * dh, 0.0)
                res_new, g_new = residual(h_new)
                norm_new = float(np.abs(res_new).max()) / scale
                if norm_new < norm or step < 1e-3:
                    break
                step *= 0.5
            h, res, g, norm = h_new, res_new, g_new, norm_new
        if norm >= tol and continuation > 0:
            h_c, info_c = self.solve_stage(
                h_start, rhs, a_dt / 8.0, tol, max_iter, continuation - 1
            )
            h, info = self.solve_stage(h_c, rhs, a_dt, tol, max_iter, 0)
            info["iterations"] += it + info_c["iterations"]
            return h, info
        clipped = float(np.sum(np.maximum(g[keep], 0.0)))
        h[~keep] = 0.0
        return h, {"iterations": it, "residual": norm, "clipped": clipped}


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


def transport(op, x, y, radius, flux_time_integral, h_start, h_end, max_move=0.5):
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

    Returns the new positions ``(x, y)`` (m).
    """
    nr, nc = op.shape
    fx, fy = face_fields(op, flux_time_integral / op.grid.dx)
    cell_x = 0.5 * (fx[:, :-1] + fx[:, 1:])
    cell_y = 0.5 * (fy[:-1, :] + fy[1:, :])
    g = op.grid
    return _moser_paths(
        x, y, radius, cell_x, cell_y, h_start.reshape(nr, nc), h_end.reshape(nr, nc),
        g.x0, g.y0, g.dx, max_move,
    )  # fmt: skip


@nb.njit(**JIT)
def _moser_velocity(xp, yp, rad, s, px, py, a, b, x0, y0, dx):
    """Kernel gather of the cell velocities ``(px, py) / ((1 - s) a + s b)``."""
    n_rows, n_cols = a.shape
    total = _kernel_total(xp, yp, rad, x0, y0, dx, n_rows, n_cols)
    if total <= 0.0:
        return 0.0, 0.0
    i0, i1, j0, j1 = _kernel_span(xp, yp, rad, x0, y0, dx, n_rows, n_cols)
    vx = 0.0
    vy = 0.0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            w = _kernel_weight(xp, yp, rad, x0, y0, dx, i, j)
            h = (1.0 - s) * a[j, i] + s * b[j, i]
            if w > 0.0 and h > 0.0:
                vx += w * px[j, i] / h
                vy += w * py[j, i] / h
    return vx / total, vy / total


@nb.njit(**JIT)
def _moser_paths(x, y, radius, px, py, a, b, x0, y0, dx, max_move):
    n = x.shape[0]
    out_x = x.copy()
    out_y = y.copy()
    for k in range(n):
        xp = x[k]
        yp = y[k]
        rad = radius[k]
        s = 0.0
        for _ in range(100000):
            if s >= 1.0:
                break
            vx, vy = _moser_velocity(xp, yp, rad, s, px, py, a, b, x0, y0, dx)
            speed = math.sqrt(vx * vx + vy * vy)
            ds = 1.0 - s
            if speed * ds > max_move * dx:
                ds = max_move * dx / speed
            vx, vy = _moser_velocity(
                xp + 0.5 * ds * vx, yp + 0.5 * ds * vy, rad, s + 0.5 * ds, px, py, a, b, x0, y0, dx
            )  # midpoint rule
            xp += ds * vx
            yp += ds * vy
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
    guess = np.maximum(h1 + (1.0 - g) / g * (h1 - h_start), 0.0)
    h2, i2 = op.solve_stage(guess, rhs, g * dt, tol=tol)
    f2_rate = (h2 - rhs) / (g * dt)
    # Shampine's filter: the raw estimate also holds the stiff, short-wave part of the heights
    # (particle noise in the deposit) that the L-stable stages damp correctly in one step; the
    # solve with I - gamma dt J removes it and leaves the error of the resolved flow.
    raw = np.where(keep, dt * (1.0 - g) * (f1_rate - f2_rate), 0.0)
    filtered = spla.spsolve(op.newton_matrix(h2, g * dt), raw).reshape(op.shape)
    for _ in range(ERROR_SMOOTHING_PASSES):
        filtered = _box_sum(filtered) / 9.0
    volume = max(float(np.sum(h_start[keep])) + dt * float(np.sum(op.q[keep])), 1e-30)
    err = float(np.sum(np.abs(filtered))) / volume
    iterations = i1["iterations"] + i2["iterations"]
    residual = max(i1["residual"], i2["residual"])
    shortfall = i2["clipped"] / volume
    if shortfall <= max_shortfall:
        moved = dt * ((1.0 - g) * op.fluxes(h1) + g * op.fluxes(h2))
        return StageResult(
            h2.reshape(op.shape), moved, err + shortfall, iterations, residual, False, shortfall
        )
    hb, ib = op.solve_stage(h1, h_start, dt, tol=tol)
    return StageResult(
        hb.reshape(op.shape), dt * op.fluxes(hb), err + shortfall,
        iterations + ib["iterations"], max(residual, ib["residual"]), True, shortfall,
    )  # fmt: skip


def fill_dry(values, wet, default, rings):
    """Extend a per-cell field from the wet cells into the dry ones, ring by ring.

    Each of ``rings`` passes gives a dry cell beside wet (or already filled) cells the mean of
    their values; cells still unreached get ``default``. Used for the mobility coefficient of
    cells the lava may enter within a step (the front's own, not the eruption's).
    """
    v = np.where(wet, values, 0.0)
    known = wet.copy()
    for _ in range(rings):
        if known.all():
            break
        total = _box_sum(v * known)
        count = _box_sum(known.astype(float))
        new = ~known & (count > 0.5)  # counts are whole numbers: exact sums, no round-off
        v = np.where(new, total / np.where(new, count, 1.0), v)
        known |= new
    return np.where(known, v, default)


def _box_sum(a):
    """Sum over each cell's 3 x 3 neighbourhood (the window's edge padded with zeros)."""
    p = np.pad(a, 1)
    nr, nc = a.shape
    return sum(p[j : j + nr, i : i + nc] for j in range(3) for i in range(3))
