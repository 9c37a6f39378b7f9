"""The particle implicit solve's gradient operator is the explicit surface gradient."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_motion import grad_ref

from lavahazard.sph.implicit import _lagrangian_rows
from lavahazard.sph.neighbours import build_cell_list


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 60), st.booleans())
def test_gradient_rows_reproduce_the_surface_gradient(seed, n, adjoint):
    # G h + g0 at the current heights is grad S of sph/motion.py (well-balanced, corrected),
    # for both pair weightings
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(0.0, 15.0, (2, n))
    volume = rng.uniform(0.5, 10.0, n)
    h = rng.uniform(0.2, 8.0, n)
    ell = rng.uniform(1.0, 4.0, n)
    tz, tgx, tgy = rng.uniform(-5.0, 5.0, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    cl = build_cell_list(x, y, 1.1 * float(ell.max()))
    o = cl.order
    args = (cl.cell_start, cl.x_min, cl.y_min, cl.cell_size, cl.n_cx, cl.n_cy)
    gr, gc, gv, *_, g0 = _lagrangian_rows(
        x[o], y[o], volume[o], h[o], ell[o], tz[o], tgx[o], tgy[o], *args,
        True, True, adjoint,
    )  # fmt: skip
    g = np.zeros(2 * n)
    np.add.at(g, gr, gv * h[o][gc])
    g += g0
    gx, gy = np.empty(n), np.empty(n)
    gx[o], gy[o] = g[0::2], g[1::2]
    rx, ry = grad_ref(
        x, y, volume, h, ell, tz, tgx, tgy, well_balanced=True, correct=True,
        adjoint=adjoint,
    )  # fmt: skip
    scale = 1.0 + np.abs(rx).max() + np.abs(ry).max()
    np.testing.assert_allclose(gx, rx, rtol=1e-9, atol=1e-9 * scale)
    np.testing.assert_allclose(gy, ry, rtol=1e-9, atol=1e-9 * scale)
