"""The implicit (Stokes-limit) step: the seed paper's "better approach".

Lava is in the Stokes limit and its thin-layer equation is a nonlinear diffusion,
``dh/dt = div(D grad S)``, ``D = M h``; an explicit step is bounded by ``l^2 / D``. Here the
particle velocities are those of the surface at the new time level (backward Euler),
``u = -M grad S(h*)``, with ``M`` the current mobility and ``h*`` the heights the Poly6
summation gives once the particles have moved with ``u``, linearised: ``h* = h + dt C u``,
``C`` the exact rate of change of the summation for moving particles. ``grad S`` is the
corrected, well-balanced SPH gradient ``G`` of :mod:`lavahazard.sph.motion`. Eliminating
``u`` gives a sparse non-symmetric system over the neighbour graph,
``(I + dt C M G) h* = h - dt C M g0``, solved by GMRES with an incomplete-LU preconditioner.
Mass stays in the particles and is conserved exactly; because ``C`` is the summation's own
rate of change, a front that moves out thins in the solve as it does in the explicit scheme.

(An earlier Eulerian height solve on fixed particles, ``A (h* - h) = dt div(D grad S*)`` with
the Brookshaw operator, was symmetric but diffused the heights over the current footprint
and stalled the front by 26 % on the constant-volume case; it was dropped.)

References
----------
Ihmsen, M., et al. (2014). Implicit incompressible SPH. IEEE TVCG 20, 426-435.
https://doi.org/10.1109/TVCG.2013.105
Bonet, J., & Lok, T.-S. L. (1999). Comput. Methods Appl. Mech. Eng. 180, 97-115.
https://doi.org/10.1016/S0045-7825(99)00051-1
"""

import math

import numba as nb
import numpy as np

from .._jit import JIT
from .kernels import poly6_dw
from .motion import correction_inverse, pair_weight
from .neighbours import cells_within


@nb.njit(**JIT)
def _lagrangian_rows(
    x, y, volume, thickness, smoothing, terrain_z, terrain_gx, terrain_gy,
    cell_start, x_min, y_min, cell_size, n_cx, n_cy, well_balanced, correct, adjoint,
):  # fmt: skip
    """COO triplets of the gradient operator ``G`` and the continuity operator ``C``.

    ``G`` is 2n x n with a constant part ``g0``; ``C`` is n x 2n,
    ``dh_i/dt = sum_j V_j (u_i - u_j) . grad W_ij``.

    ``grad S_i = (G h)_i + g0_i`` is the corrected, well-balanced SPH gradient of
    :mod:`lavahazard.sph.motion`, either pair weighting (``adjoint``), its weights frozen at the
    current heights;
    ``C`` is the exact rate of change of the Poly6 summation ``h_i = sum_j V_j W(r_ij, l_i)``
    when the particles move with velocities ``u`` (``l`` held fixed).
    """
    n = x.shape[0]
    l_max = smoothing.max() if n else 0.0
    g_rows = []
    g_cols = []
    g_vals = []
    c_rows = []
    c_cols = []
    c_vals = []
    g0 = np.zeros(2 * n)
    for i in range(n):
        xi = x[i]
        yi = y[i]
        li = smoothing[i]
        hgx = terrain_gx[i]
        hgy = terrain_gy[i]
        # the gradient's pairs use l_j (adjoint) or the mean support radius (spiky), the
        # continuity's l_i: the first reaches further
        reach = l_max if adjoint else 0.5 * (li + l_max)
        gx_lo, gx_hi, gy_lo, gy_hi = cells_within(
            xi, yi, reach, x_min, y_min, cell_size, n_cx, n_cy
        )
        mxx = 0.0
        mxy = 0.0
        myx = 0.0
        myy = 0.0
        # first pass: correction matrix
        for cgy in range(gy_lo, gy_hi):
            row = cgy * n_cx  # a row's cells are contiguous: one range
            for j in range(cell_start[row + gx_lo], cell_start[row + gx_hi]):
                if j == i:
                    continue
                rx = x[j] - xi
                ry = y[j] - yi
                r2 = rx * rx + ry * ry
                lij = smoothing[j] if adjoint else 0.5 * (li + smoothing[j])
                if r2 >= lij * lij or r2 == 0.0:
                    continue
                r = math.sqrt(r2)
                f, a = pair_weight(r, lij, volume[j], thickness[i], thickness[j], adjoint)
                mxx += a * f * rx * rx
                mxy += a * f * rx * ry
                myx += a * f * ry * rx
                myy += a * f * ry * ry
        lxx, lxy, lyx, lyy = 1.0, 0.0, 0.0, 1.0
        if correct:
            lxx, lxy, lyx, lyy = correction_inverse(mxx, mxy, myx, myy)
        dgx = 0.0
        dgy = 0.0
        sx = 0.0
        sy = 0.0
        for cgy in range(gy_lo, gy_hi):
            row = cgy * n_cx  # a row's cells are contiguous: one range
            for j in range(cell_start[row + gx_lo], cell_start[row + gx_hi]):
                if j == i:
                    continue
                rx = x[j] - xi
                ry = y[j] - yi
                r2 = rx * rx + ry * ry
                r = math.sqrt(r2) if r2 > 0.0 else 0.0
                # continuity (Poly6, l_i): grad_i W = W'(r) (x_i - x_j)/r
                if r2 > 0.0 and r2 < li * li:
                    dw = poly6_dw(r, li)
                    wx = -dw * rx / r
                    wy = -dw * ry / r
                    c_rows.append(i)
                    c_cols.append(2 * i)
                    c_vals.append(volume[j] * wx)
                    c_rows.append(i)
                    c_cols.append(2 * i + 1)
                    c_vals.append(volume[j] * wy)
                    c_rows.append(i)
                    c_cols.append(2 * j)
                    c_vals.append(-volume[j] * wx)
                    c_rows.append(i)
                    c_cols.append(2 * j + 1)
                    c_vals.append(-volume[j] * wy)
                lij = smoothing[j] if adjoint else 0.5 * (li + smoothing[j])
                if r2 >= lij * lij or r2 == 0.0:
                    continue
                f, a = pair_weight(r, lij, volume[j], thickness[i], thickness[j], adjoint)
                wx = lxx * f * rx + lxy * f * ry
                wy = lyx * f * rx + lyy * f * ry
                g_rows.append(2 * i)
                g_cols.append(j)
                g_vals.append(a * wx)
                g_rows.append(2 * i + 1)
                g_cols.append(j)
                g_vals.append(a * wy)
                sx += a * wx
                sy += a * wy
                if well_balanced:
                    d = terrain_z[j] - terrain_z[i] - (hgx * rx + hgy * ry)
                else:
                    d = 0.0
                dgx += a * wx * d
                dgy += a * wy * d
        g_rows.append(2 * i)
        g_cols.append(i)
        g_vals.append(-sx)
        g_rows.append(2 * i + 1)
        g_cols.append(i)
        g_vals.append(-sy)
        g0[2 * i] = hgx + (dgx if well_balanced else 0.0)
        g0[2 * i + 1] = hgy + (dgy if well_balanced else 0.0)
    return (
        np.array(g_rows), np.array(g_cols), np.array(g_vals),
        np.array(c_rows), np.array(c_cols), np.array(c_vals), g0,
    )  # fmt: skip


def solve_lagrangian(
    x,
    y,
    volume,
    thickness,
    smoothing,
    terrain_z,
    terrain_gx,
    terrain_gy,
    mobility_at_particle,
    cells,
    dt,
    *,
    well_balanced=True,
    correct=True,
    adjoint=True,
    tol=1e-8,
):
    """Backward-Euler velocities of the particles, ``u = -M grad S(h*)``, ``h* = h + dt C u``.

    The heights at the new time level are those the Poly6 summation gives once the
    particles have moved with ``u`` (linearised: ``C`` is its exact rate of change), so a
    front that moves out thins as it does in the explicit scheme; the surface gradient is
    the corrected SPH gradient ``G`` of the explicit scheme. Eliminating ``u``:
    ``(I + dt C M G) h* = h - dt C M g0``, a sparse non-symmetric system solved by GMRES
    with an incomplete-LU preconditioner (``scipy.sparse``).

    Returns
    -------
    ux, uy : ndarray of float, shape (n,)
        Velocities (m s-1).
    h_new : ndarray of float, shape (n,)
        ``h*`` (m).
    info : dict
        ``iterations`` and ``residual`` of the solve, and ``grad``: ``grad S(h*)`` (1), the
        pair ``(gx, gy)``.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n = x.shape[0]
    args = (cells.cell_start, cells.x_min, cells.y_min, cells.cell_size, cells.n_cx, cells.n_cy)
    gr, gc, gv, cr, cc, cv, g0 = _lagrangian_rows(
        x,
        y,
        volume,
        thickness,
        smoothing,
        terrain_z,
        terrain_gx,
        terrain_gy,
        *args,
        well_balanced,
        correct,
        adjoint,
    )
    G = sp.csr_matrix((gv, (gr, gc)), shape=(2 * n, n))
    C = sp.csr_matrix((cv, (cr, cc)), shape=(n, 2 * n))
    m2 = np.repeat(mobility_at_particle, 2)
    CM = C @ sp.diags(m2)
    A = (sp.identity(n, format="csr") + dt * (CM @ G)).tocsc()
    b = thickness - dt * (CM @ g0)
    counter = {"it": 0}

    def count(_):
        counter["it"] += 1

    try:
        ilu = spla.spilu(A, drop_tol=1e-5, fill_factor=20)
        M = spla.LinearOperator((n, n), ilu.solve)
    except RuntimeError:
        M = None
    h_new, code = spla.gmres(
        A,
        b,
        x0=thickness.copy(),
        rtol=tol,
        atol=0.0,
        M=M,
        restart=50,
        maxiter=200,
        callback=count,
        callback_type="pr_norm",
    )
    if code != 0:
        h_new = spla.spsolve(A, b)
    res = float(np.linalg.norm(A @ h_new - b) / max(np.linalg.norm(b), 1e-300))
    grad = G @ h_new + g0
    gx, gy = grad[0::2], grad[1::2]
    ux = -mobility_at_particle * gx
    uy = -mobility_at_particle * gy
    return ux, uy, h_new, {"iterations": counter["it"], "residual": res, "grad": (gx, gy)}
