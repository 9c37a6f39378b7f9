"""Solidified particles become terrain (effect ``solidification``).

A frozen particle's volume is spread over the open raster nodes under its Poly6 kernel and
added to the elevation. The weights are normalised per particle over the open nodes, so that
the land gains exactly ``V_j`` (``sum deposit dx^2 = V_j``) and closed (nodata, sea) nodes,
whose maps hold nothing, gain nothing; a particle whose kernel reaches no open node gives its
volume to the nearest node.
"""

import numba as nb
import numpy as np

from .._jit import JIT
from .kernels import poly6
from .terrain_sampling import gradient_window


@nb.njit(**JIT)
def deposit_particles(x, y, volume, smoothing, closed, x0, y0, dx, out):
    """Add the particles' volumes to ``out`` and return the touched window.

    ``out`` is the deposit thickness at nodes (m).

    Parameters
    ----------
    x, y, volume, smoothing : ndarray of float, shape (k,)
        The frozen particles: positions (m), volumes (m3), support radii (m).
    closed : ndarray of bool, shape (n_rows, n_cols)
        The closed (nodata, sea) nodes, which take no deposit.
    x0, y0, dx : float
        Raster origin and spacing (m).
    out : ndarray of float, shape (n_rows, n_cols)
        Deposit thickness (m), incremented in place.

    Returns
    -------
    ndarray of int, shape (4,)
        ``r_lo, r_hi, c_lo, c_hi`` of the nodes that changed.
    """
    n_rows, n_cols = out.shape
    win = np.array([n_rows, 0, n_cols, 0])
    area = dx * dx
    for j in range(x.shape[0]):
        l = smoothing[j]
        c_lo = max(int(np.floor((x[j] - l - x0) / dx)), 0)
        c_hi = min(int(np.ceil((x[j] + l - x0) / dx)) + 1, n_cols)
        r_lo = max(int(np.floor((y[j] - l - y0) / dx)), 0)
        r_hi = min(int(np.ceil((y[j] + l - y0) / dx)) + 1, n_rows)
        total = 0.0
        for r in range(r_lo, r_hi):
            for c in range(c_lo, c_hi):
                if closed[r, c]:
                    continue
                ddx = x0 + c * dx - x[j]
                ddy = y0 + r * dx - y[j]
                total += poly6(ddx * ddx + ddy * ddy, l)
        if total > 0.0:
            scale = volume[j] / (total * area)
            for r in range(r_lo, r_hi):
                for c in range(c_lo, c_hi):
                    if closed[r, c]:
                        continue
                    ddx = x0 + c * dx - x[j]
                    ddy = y0 + r * dx - y[j]
                    out[r, c] += scale * poly6(ddx * ddx + ddy * ddy, l)
        else:
            c_lo = min(max(int(round((x[j] - x0) / dx)), 0), n_cols - 1)
            r_lo = min(max(int(round((y[j] - y0) / dx)), 0), n_rows - 1)
            out[r_lo, c_lo] += volume[j] / area
            c_hi = c_lo + 1
            r_hi = r_lo + 1
        win[0] = min(win[0], r_lo)
        win[1] = max(win[1], r_hi)
        win[2] = min(win[2], c_lo)
        win[3] = max(win[3], c_hi)
    return win


@nb.njit(**JIT)
def freeze_into_terrain(
    x, y, volume, smoothing, elevation, grad_x, grad_y, closed, deposit, tx0, ty0, tdx, scheme
):
    """Freeze particles into the terrain: the deposit, the elevation and its gradient around them.

    :func:`deposit_particles` adds their volumes to ``deposit`` (m); the elevation (m) gains the
    same thickness at those nodes, and the terrain gradient is recomputed there and one ring
    around (:func:`lavahazard.sph.terrain_sampling.gradient_window`, scheme mode ``scheme``).
    """
    n_rows, n_cols = deposit.shape
    # the nodes the deposit can touch (deposit_particles' windows), copied before it adds
    r_lo, r_hi, c_lo, c_hi = n_rows, 0, n_cols, 0
    for j in range(x.shape[0]):
        l = smoothing[j]
        c_lo = min(c_lo, max(int(np.floor((x[j] - l - tx0) / tdx)), 0))
        c_hi = max(c_hi, min(int(np.ceil((x[j] + l - tx0) / tdx)) + 1, n_cols))
        r_lo = min(r_lo, max(int(np.floor((y[j] - l - ty0) / tdx)), 0))
        r_hi = max(r_hi, min(int(np.ceil((y[j] + l - ty0) / tdx)) + 1, n_rows))
    # a particle whose kernel reaches no node gives its volume to the nearest one
    r_lo, c_lo = max(min(r_lo, n_rows - 1), 0), max(min(c_lo, n_cols - 1), 0)
    r_hi, c_hi = min(max(r_hi, r_lo + 1), n_rows), min(max(c_hi, c_lo + 1), n_cols)
    for j in range(x.shape[0]):
        cc = min(max(int(round((x[j] - tx0) / tdx)), 0), n_cols - 1)
        rr = min(max(int(round((y[j] - ty0) / tdx)), 0), n_rows - 1)
        r_lo, r_hi = min(r_lo, rr), max(r_hi, rr + 1)
        c_lo, c_hi = min(c_lo, cc), max(c_hi, cc + 1)
    before = deposit[r_lo:r_hi, c_lo:c_hi].copy()
    win = deposit_particles(x, y, volume, smoothing, closed, tx0, ty0, tdx, deposit)
    for r in range(win[0], win[1]):
        for c in range(win[2], win[3]):
            elevation[r, c] += deposit[r, c] - before[r - r_lo, c - c_lo]
    # the gradient changes at the deposit's nodes and one ring around them
    gradient_window(
        elevation, tdx, scheme, win[0] - 1, win[1] + 1, win[2] - 1, win[3] + 1, grad_x, grad_y
    )
