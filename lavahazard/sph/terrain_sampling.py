"""Sampling the terrain raster at particle positions: bilinear elevation and gradient.

These loops are a few flops per particle: they run serially, since a parallel launch
costs more than they do below about 10^5 particles.
"""

import numba as nb
import numpy as np

from .._jit import JIT


@nb.njit(inline="always", cache=True)
def _bilinear(field, fx, fy):
    n_rows, n_cols = field.shape
    fx = min(max(fx, 0.0), n_cols - 1.0)
    fy = min(max(fy, 0.0), n_rows - 1.0)
    c = min(int(fx), n_cols - 2)
    r = min(int(fy), n_rows - 2)
    tx = fx - c
    ty = fy - r
    return (
        (1.0 - tx) * (1.0 - ty) * field[r, c]
        + tx * (1.0 - ty) * field[r, c + 1]
        + (1.0 - tx) * ty * field[r + 1, c]
        + tx * ty * field[r + 1, c + 1]
    )


@nb.njit(**JIT)
def sample_terrain(x, y, elevation, grad_x, grad_y, x0, y0, dx, out_z, out_gx, out_gy):
    """Bilinear elevation (m) and terrain gradient (1) at particle positions.

    Parameters
    ----------
    x, y : ndarray of float, shape (n,)
        Particle positions (m).
    elevation, grad_x, grad_y : ndarray of float, shape (n_rows, n_cols)
        Elevation (m) and its gradient (1) at nodes, row 0 at ``y0``.
    x0, y0, dx : float
        Node (0, 0) and spacing (m).
    out_z, out_gx, out_gy : ndarray of float, shape (n,)
        Written in place and returned.
    """
    inv = 1.0 / dx
    for i in range(x.shape[0]):
        fx = (x[i] - x0) * inv
        fy = (y[i] - y0) * inv
        out_z[i] = _bilinear(elevation, fx, fy)
        out_gx[i] = _bilinear(grad_x, fx, fy)
        out_gy[i] = _bilinear(grad_y, fx, fy)
    return out_z, out_gx, out_gy


@nb.njit(**JIT)
def sample_elevation(x, y, elevation, x0, y0, dx, out):
    """Bilinear elevation (m) at points ``(x, y)`` (m), written into ``out`` and returned.

    The elevation :func:`sample_terrain` gives, bit for bit, without the gradient: the grid
    step's bed under a window of 34 200 cells in 0.18 against 0.99 ms (one measurement).
    """
    inv = 1.0 / dx
    for i in range(x.shape[0]):
        out[i] = _bilinear(elevation, (x[i] - x0) * inv, (y[i] - y0) * inv)
    return out


@nb.njit(**JIT)
def outside_mask(x, y, closed, x0, y0, dx, out):
    """True for particles outside the raster or nearest to a closed (nodata) node."""
    n_rows, n_cols = closed.shape
    inv = 1.0 / dx
    x_max = (n_cols - 1) * dx
    y_max = (n_rows - 1) * dx
    for i in range(x.shape[0]):
        px = x[i] - x0
        py = y[i] - y0
        if not (px >= 0.0 and px <= x_max and py >= 0.0 and py <= y_max):
            out[i] = True
            continue
        c = int(px * inv + 0.5)
        r = int(py * inv + 0.5)
        out[i] = closed[r, c]
    return out


def terrain_gradient(elevation, dx, scheme="central"):
    """Gradient of the elevation at nodes (``dz/dx``, ``dz/dy``), by a chosen scheme.

    Parameters
    ----------
    elevation : ndarray of float, shape (n_rows, n_cols)
        Elevation (m), row 0 at the south.
    dx : float
        Node spacing (m).
    scheme : {"forward", "central", "sobel"}
        ``forward``: the seed paper's one-sided difference ``H(x + dx) - H(x)``;
        ``central``: second-order centred differences (one-sided at the edges);
        ``sobel``: the 3 x 3 Sobel filter (centred differences smoothed across),
        normalised by ``8 dx``.

    Returns
    -------
    grad_x, grad_y : ndarray of float, shape (n_rows, n_cols)
    """
    z = np.asarray(elevation, dtype=np.float64)
    if scheme == "central":
        gy, gx = np.gradient(z, dx)
    elif scheme == "forward":
        gx = np.empty_like(z)
        gy = np.empty_like(z)
        gx[:, :-1] = (z[:, 1:] - z[:, :-1]) / dx
        gx[:, -1] = gx[:, -2]
        gy[:-1, :] = (z[1:, :] - z[:-1, :]) / dx
        gy[-1, :] = gy[-2, :]
    elif scheme == "sobel":
        from scipy import ndimage

        gx = ndimage.sobel(z, axis=1, mode="nearest") / (8.0 * dx)
        gy = ndimage.sobel(z, axis=0, mode="nearest") / (8.0 * dx)
        # on the outermost rows and columns the reflected neighbour halves the normal
        # difference: use the one-sided differences there
        ey, ex = np.gradient(z, dx)
        gx[:, [0, -1]] = ex[:, [0, -1]]
        gy[[0, -1], :] = ey[[0, -1], :]
    else:
        raise ValueError(
            f"unknown terrain gradient scheme {scheme!r}: use forward, central or sobel"
        )
    return np.ascontiguousarray(gx), np.ascontiguousarray(gy)


#: Terrain gradient schemes as the integer modes of :func:`gradient_window`.
GRADIENT_SCHEMES = {"forward": 0, "central": 1, "sobel": 2}


@nb.njit(inline="always", cache=True)
def _difference(z, r, c, dr, dc, n, pos, scheme, dx):
    """The scheme's difference of ``z`` at node ``(r, c)`` along ``(dr, dc)``; ``pos`` its index."""
    if scheme == 0:  # forward; the last node repeats the one before it
        if pos == n - 1:
            return (z[r, c] - z[r - dr, c - dc]) / dx
        return (z[r + dr, c + dc] - z[r, c]) / dx
    if pos == 0:  # one-sided at the raster's edges (numpy.gradient, edge_order=1)
        return (z[r + dr, c + dc] - z[r, c]) / dx
    if pos == n - 1:
        return (z[r, c] - z[r - dr, c - dc]) / dx
    return (z[r + dr, c + dc] - z[r - dr, c - dc]) / (2.0 * dx)


@nb.njit(**JIT)
def gradient_window(elevation, dx, scheme, r0, r1, c0, c1, grad_x, grad_y):
    """Recompute the terrain gradient (1) at the nodes ``[r0, r1) x [c0, c1)`` in place.

    The same values as :func:`terrain_gradient` over the whole raster: after lava freezes
    into a window of nodes, the solver updates the gradient there and one ring around it.
    ``scheme`` is a mode of :data:`GRADIENT_SCHEMES`; the Sobel filter (``ndimage.sobel``,
    ``mode="nearest"``, over ``8 dx``) keeps the one-sided differences normal to the edges.
    """
    n_rows, n_cols = elevation.shape
    for r in range(max(r0, 0), min(r1, n_rows)):
        for c in range(max(c0, 0), min(c1, n_cols)):
            if scheme == 2:
                if c == 0 or c == n_cols - 1:
                    gx = _difference(elevation, r, c, 0, 1, n_cols, c, 1, dx)
                else:
                    gx = 0.0
                    for dr, w in ((-1, 1.0), (0, 2.0), (1, 1.0)):
                        rr = min(max(r + dr, 0), n_rows - 1)
                        gx += w * (elevation[rr, c + 1] - elevation[rr, c - 1])
                    gx /= 8.0 * dx
                if r == 0 or r == n_rows - 1:
                    gy = _difference(elevation, r, c, 1, 0, n_rows, r, 1, dx)
                else:
                    gy = 0.0
                    for dc, w in ((-1, 1.0), (0, 2.0), (1, 1.0)):
                        cc = min(max(c + dc, 0), n_cols - 1)
                        gy += w * (elevation[r + 1, cc] - elevation[r - 1, cc])
                    gy /= 8.0 * dx
            else:
                gx = _difference(elevation, r, c, 0, 1, n_cols, c, scheme, dx)
                gy = _difference(elevation, r, c, 1, 0, n_rows, r, scheme, dx)
            grad_x[r, c] = gx
            grad_y[r, c] = gy
