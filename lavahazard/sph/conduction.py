"""Heat exchange between neighbouring particles (effect ``heat_diffusion``).

``dT_i/dt = kappa nabla^2 T``, with the Brookshaw (1985) SPH Laplacian
``nabla^2 T_i = 2 sum_j A_j (T_j - T_i) F_ij``, ``F_ij = -W'(r_ij) / r_ij >= 0`` (spiky kernel),
``A_j = V_j / h_j``, ``kappa = k / (rho c_p)``. The pairwise form exchanges heat between
particles; explicit sub-steps keep ``kappa dt 2 sum A F <= 0.25``.

References
----------
Brookshaw, L. (1985). A method of calculating radiative heat diffusion in particle
simulations. Proc. Astron. Soc. Aust. 6, 207-210. https://doi.org/10.1017/S1323358000018117
"""

import math

import numba as nb
import numpy as np

from .._jit import JIT, JIT_PARALLEL
from .kernels import spiky_dw
from .neighbours import cells_within


@nb.njit(**JIT_PARALLEL)
def _laplacian(
    x,
    y,
    volume,
    thickness,
    smoothing,
    temperature,
    cell_start,
    x_min,
    y_min,
    cell_size,
    n_cx,
    n_cy,
    out,
    out_rate,
):
    l_max = smoothing.max() if smoothing.shape[0] else 0.0
    for i in nb.prange(x.shape[0]):
        xi = x[i]
        yi = y[i]
        li = smoothing[i]
        # pairs use the mean support radius, at most (l_i + max l) / 2
        gx_lo, gx_hi, gy_lo, gy_hi = cells_within(
            xi, yi, 0.5 * (li + l_max), x_min, y_min, cell_size, n_cx, n_cy
        )
        s = 0.0
        w = 0.0
        for cgy in range(gy_lo, gy_hi):
            row = cgy * n_cx  # a row's cells are contiguous: one range
            for j in range(cell_start[row + gx_lo], cell_start[row + gx_hi]):
                if j == i:
                    continue
                rx = x[j] - xi
                ry = y[j] - yi
                r2 = rx * rx + ry * ry
                lij = 0.5 * (li + smoothing[j])
                if r2 >= lij * lij or r2 == 0.0:
                    continue
                r = math.sqrt(r2)
                f = -spiky_dw(r, lij) / r * volume[j] / thickness[j]
                s += f * (temperature[j] - temperature[i])
                w += f
        out[i] = 2.0 * s
        out_rate[i] = 2.0 * w
    return out


@nb.njit(**JIT)
def conduct_steps(
    x, y, volume, thickness, smoothing, temperature,
    cell_start, x_min, y_min, cell_size, n_cx, n_cy, dt, diffusivity,
):  # fmt: skip
    """Exchange heat between neighbours over ``dt`` (s); returns the new temperatures (K).

    Explicit sub-steps, as many as keep ``kappa h 2 sum_j A_j F_ij <= 0.25``.
    """
    n = x.shape[0]
    lap = np.empty(n)
    rate = np.empty(n)
    t = temperature.copy()
    args = (cell_start, x_min, y_min, cell_size, n_cx, n_cy)
    _laplacian(x, y, volume, thickness, smoothing, t, *args, lap, rate)
    r_max = rate.max() if n else 0.0
    n_sub = max(int(math.ceil(diffusivity * dt * r_max / 0.25)), 1)
    h = dt / n_sub
    for k in range(n_sub):
        if k:
            _laplacian(x, y, volume, thickness, smoothing, t, *args, lap, rate)
        for i in range(n):
            t[i] += h * diffusivity * lap[i]
    return t


def conduct(x, y, volume, thickness, smoothing, temperature, cells, dt, diffusivity):
    """Exchange heat between neighbours over ``dt`` (s); returns the new temperatures (K).

    Parameters
    ----------
    x, y, volume, thickness, smoothing, temperature : ndarray of float, shape (n,)
        Particles in cell order.
    cells : lavahazard.sph.neighbours.CellList
    dt : float
        Step (s).
    diffusivity : float
        ``kappa = k / (rho c_p)`` (m2 s-1).
    """
    c = cells
    return conduct_steps(
        x, y, volume, thickness, smoothing, temperature,
        c.cell_start, c.x_min, c.y_min, c.cell_size, c.n_cx, c.n_cy, float(dt), float(diffusivity),
    )  # fmt: skip
