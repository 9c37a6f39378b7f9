"""SPH interpolation of the thickness at raster nodes: ``h(x) = sum_j V_j W_poly6(|x - x_j|, l_j)``.

Each particle spreads its volume with its own kernel, which integrates to 1, so the
interpolated field keeps ``integral h dA = sum_j V_j`` (up to the raster's quadrature).
"""

import numba as nb
import numpy as np

from .._jit import JIT_PARALLEL
from .kernels import poly6
from .neighbours import cell_is_far, cell_max_radius, cells_within


def thickness_at_nodes(
    x, y, volume, smoothing, cell_start, x_min, y_min, cell_size, n_cx, n_cy,
    x0, y0, dx, row_lo, row_hi, col_lo, col_hi, out,
):  # fmt: skip
    """Interpolate the thickness (m) at nodes ``out[row_lo:row_hi, col_lo:col_hi]``.

    Nodes outside that window are left untouched (the caller zeroes them); the window
    must cover every node within ``max(l)`` of a particle. The cell list must have
    Particles are in cell order.
    """
    return weighted_at_nodes(
        x, y, volume, smoothing, _ONE, cell_start, x_min, y_min, cell_size, n_cx, n_cy,
        x0, y0, dx, row_lo, row_hi, col_lo, col_hi, out,
    )  # fmt: skip


_ONE = np.ones(1)


@nb.njit(**JIT_PARALLEL)
def weighted_at_nodes(
    x, y, volume, smoothing, values, cell_start, x_min, y_min, cell_size, n_cx, n_cy,
    x0, y0, dx, row_lo, row_hi, col_lo, col_hi, out,
):  # fmt: skip
    """``sum_j V_j q_j W(|x - x_j|, l_j)`` at nodes of the window (m times the unit of ``q``).

    ``values`` holds ``q_j`` per particle, or one value for all (``[1.0]`` gives the thickness).
    Divided by the thickness it gives the volume-weighted SPH mean of ``q`` (e.g. the column
    temperature) at the nodes.
    """
    per = 1 if values.shape[0] > 1 else 0
    l_max = smoothing.max() if smoothing.shape[0] else 0.0
    cell_l = cell_max_radius(smoothing, cell_start)
    n_win = (row_hi - row_lo) * (col_hi - col_lo)
    n_c = col_hi - col_lo
    for k in nb.prange(n_win):
        r = row_lo + k // n_c
        c = col_lo + k % n_c
        px = x0 + c * dx
        py = y0 + r * dx
        # every particle whose own support reaches the node: within max l
        gx_lo, gx_hi, gy_lo, gy_hi = cells_within(
            px, py, l_max, x_min, y_min, cell_size, n_cx, n_cy
        )
        s = 0.0
        for gy in range(gy_lo, gy_hi):
            row = gy * n_cx
            for gx in range(gx_lo, gx_hi):
                # a cell none of whose particles reaches the node adds nothing
                if cell_is_far(px, py, gx, gy, x_min, y_min, cell_size, cell_l[row + gx]):
                    continue
                for j in range(cell_start[row + gx], cell_start[row + gx + 1]):
                    ddx = px - x[j]
                    ddy = py - y[j]
                    s += volume[j] * values[j * per] * poly6(ddx * ddx + ddy * ddy, smoothing[j])
        out[r, c] = s
    return out
