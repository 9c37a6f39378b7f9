"""The grid height solve of the implicit integrator (lavahazard.lubrication_grid)."""

import numpy as np
import pytest

import lavahazard.lubrication_grid as lg
from lavahazard.lubrication_grid import (
    CellGrid,
    LubricationGrid,
    advance,
    deposit,
    deposit_kernel,
    fill_dry,
    transport,
)


def _op(h_shape, bed=None, coef=1.0, supply=None, sink=None, dx=1.0):
    nr, nc = h_shape
    g = CellGrid(0.0, 0.0, dx, nr, nc)
    bed = np.zeros(h_shape) if bed is None else bed
    supply = np.zeros(h_shape) if supply is None else supply
    return LubricationGrid(g, bed, np.broadcast_to(coef, h_shape).astype(float), supply, sink)


def test_deposit_keeps_the_sum_and_the_centroid():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(2.0, 8.0, 50), rng.uniform(2.0, 8.0, 50)
    w = rng.uniform(0.5, 2.0, 50)
    out = deposit(x, y, w, 0.0, 0.0, 1.0, 10, 10, np.zeros((10, 10)))
    xc, yc = np.meshgrid(np.arange(10) + 0.5, np.arange(10) + 0.5)
    assert out.sum() == pytest.approx(w.sum(), rel=1e-14)
    # bilinear weights reproduce the first moment exactly away from the edges
    assert (out * xc).sum() == pytest.approx((w * x).sum(), rel=1e-13)
    assert (out * yc).sum() == pytest.approx((w * y).sum(), rel=1e-13)
    # beyond the window the weight folds onto the edge cells: nothing lost
    edge = deposit(np.array([-3.0, 12.0]), np.array([5.0, 20.0]), np.array([1.0, 2.0]),
                   0.0, 0.0, 1.0, 10, 10, np.zeros((10, 10)))  # fmt: skip
    assert edge.sum() == pytest.approx(3.0, rel=1e-14)
    assert edge[:, 0].sum() == pytest.approx(1.0) and edge[-1, -1] == pytest.approx(2.0)


def test_kernel_deposit_keeps_the_sum_and_the_centroid():
    """Each particle's weight spread over its smoothing length sums to the weight (also at the
    window's edge, where the kernel is renormalised over the cells inside), and a particle in
    the open keeps its centroid (the kernel is symmetric about it, sampled at symmetric cells
    when it sits on a cell centre)."""
    rng = np.random.default_rng(4)
    x, y = rng.uniform(-2.0, 12.0, 200), rng.uniform(-2.0, 12.0, 200)
    w = rng.uniform(0.5, 2.0, 200)
    rad = rng.uniform(1.0, 3.0, 200)
    out = deposit_kernel(x, y, rad, w, 0.0, 0.0, 1.0, 10, 10, np.zeros((10, 10)))
    assert out.sum() == pytest.approx(w.sum(), rel=1e-13)
    one = deposit_kernel(np.array([4.5]), np.array([5.5]), np.array([2.2]), np.array([3.0]),
                         0.0, 0.0, 1.0, 10, 10, np.zeros((10, 10)))  # fmt: skip
    xc, yc = np.meshgrid(np.arange(10) + 0.5, np.arange(10) + 0.5)
    assert (one * xc).sum() / 3.0 == pytest.approx(4.5, abs=1e-12)
    assert (one * yc).sum() / 3.0 == pytest.approx(5.5, abs=1e-12)
    assert np.count_nonzero(one) == 13  # centres within 2.2 cells: 1 + 4 + 4 + 4


def test_two_point_flux_by_hand():
    """Two cells, h = (1, 0) on a flat bed, c = 1, dx = 1: K_f = (1 + 0) / 2, flux 0.5."""
    op = _op((1, 2))
    assert np.allclose(op.rate(np.array([1.0, 0.0])), [-0.5, 0.5])
    # a bed step of 2 m under equal 1 m columns: flux (b_L - b_R) K_f = 2 * 1 = 2, downhill
    op = _op((1, 2), bed=np.array([[2.0, 0.0]]))
    assert np.allclose(op.rate(np.array([1.0, 1.0])), [-2.0, 2.0])


def test_jacobian_matches_finite_differences_and_rate_conserves():
    rng = np.random.default_rng(2)
    bed = rng.normal(0.0, 0.5, (6, 7))
    op = _op((6, 7), bed=bed, coef=0.3, supply=np.zeros((6, 7)))
    h = rng.uniform(0.0, 2.0, 42)
    assert op.rate(h).sum() == pytest.approx(0.0, abs=1e-12)  # fluxes only move lava
    j = op.jacobian(h).toarray()
    eps = 1e-6
    fd = np.column_stack([(op.rate(h + eps * e) - op.rate(h - eps * e)) / (2 * eps)
                          for e in np.eye(42)])  # fmt: skip
    assert np.allclose(j, fd, rtol=1e-6, atol=1e-8)
    # the Newton matrix (assembled apart, in Numba) is I - a J, held rows the identity
    a = 0.7
    hold = np.zeros(42, dtype=bool)
    hold[[3, 20]] = True
    expect = np.eye(42) - a * j
    expect[hold] = np.eye(42)[hold]
    assert np.allclose(op.newton_matrix(h, a, fixed=hold).toarray(), expect, rtol=1e-12, atol=1e-14)


def test_cell_residual_is_the_stage_residual():
    """The Gauss-Seidel sweeps' per-cell equation is the stage's ``G = h - a F(h) - rhs``."""
    rng = np.random.default_rng(5)
    shape = (5, 6)
    supply = np.zeros(shape)
    supply[2, 3] = 0.2
    op = _op(shape, bed=rng.normal(0.0, 0.5, shape), coef=rng.uniform(0.1, 1.0, shape),
             supply=supply)  # fmt: skip
    h = rng.uniform(0.0, 2.0, 30)
    h[[0, 7, 11]] = 0.0
    rhs = rng.uniform(-0.2, 1.0, 30)
    a = 0.3
    g = h - a * op.rate(h) - rhs
    args = (h, op.b, op.c, rhs, op.q, a, a * op.inv_dx2, *shape)
    cell = np.array([lg._cell_residual(h[k], k, *args) for k in range(30)])
    assert np.allclose(cell, g, rtol=1e-12, atol=1e-13)


def test_gauss_seidel_sweeps_converge_to_the_newton_solution():
    """Sweeps alone, many of them, reach the stage's solution found by Newton's method without
    them (a dam break spreading over dry cells on a slope); with the default sweeps first,
    Newton's method reaches it in fewer iterations."""
    shape = (6, 9)
    bed = np.tile(-0.3 * np.arange(9.0), (6, 1))
    op = _op(shape, bed=bed, coef=0.5)
    h0 = np.zeros(shape)
    h0[2:4, 1:3] = 2.0
    h0 = h0.ravel()
    a = 4.0
    ref, info = op.solve_stage(h0, h0, a, tol=1e-13, smoothing_sweeps=0)
    assert info["residual"] < 1e-13 and (ref > 0).sum() > 8  # the front crossed cells
    h = h0.copy()
    lg._gauss_seidel(h, op.b, op.c, h0, op.q, op.sink, a, op.inv_dx2, *shape, 4000)
    assert np.allclose(h, ref, rtol=1e-6, atol=1e-9)
    smoothed, info_s = op.solve_stage(h0, h0, a, tol=1e-13)
    assert np.allclose(smoothed, ref, rtol=1e-9, atol=1e-12)
    assert info_s["iterations"] < info["iterations"]


def test_stage_solves_the_complementarity_problem():
    """A stage with a negative right-hand side in a cell: the cell stays dry (h = 0, G >= 0) and
    every wet cell satisfies h - a F(h) = rhs."""
    op = _op((1, 5), coef=0.5)
    rhs = np.array([1.0, 0.8, -0.3, 0.0, 0.0])
    a = 0.4
    h, info = op.solve_stage(np.maximum(rhs, 0.0), rhs, a, tol=1e-12)
    g = h - a * op.rate(h) - rhs
    assert info["residual"] < 1e-12
    assert np.all(h >= 0.0) and np.all(g >= -1e-12)
    assert np.allclose(np.minimum(h, g), 0.0, atol=1e-12)
    wet = h > 0.0
    assert np.allclose(g[wet], 0.0, atol=1e-12)


def _dam_break(dt, t_end=2.0):
    """A column spreading in 1-D on a 40-cell row; SDIRK2 steps of ``dt`` to ``t_end``."""
    op = _op((1, 40), coef=1.0, dx=0.25)
    x = (np.arange(40) + 0.5) * 0.25
    h = np.where(np.abs(x - 5.0) < 1.5, 1.0 - ((x - 5.0) / 1.5) ** 2, 0.0) + 0.05
    t = 0.0
    while t < t_end - 1e-12:
        h = advance(op, h, dt, tol=1e-13).h_end.ravel()
        t += dt
    return h


def test_sdirk2_is_second_order():
    """Halving the step cuts the error against a fine-step reference by about four."""
    ref = _dam_break(1.0 / 512)
    e = [np.abs(_dam_break(d) - ref).sum() for d in (0.25, 0.125, 0.0625)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all(orders > 1.7), orders


def test_long_steps_approach_the_lake_at_rest():
    """L-stability: single steps of 10^3 and 10^4 s (10^3-10^4 explicit limits dx^2 / D) in a
    closed bowl move the lava towards the steady state, the flat lake holding the same volume
    (computed here by bisection on its level), closer the longer the step; the volume is kept
    and no height is negative. (The thin edges relax as h^-3, so even 10^4 s leaves them short
    of the lake. At 10^6 s Newton's method no longer converges from the initial heights; the
    solver rejects such a step and retries a shorter one.)"""
    nr = nc = 12
    xc, yc = np.meshgrid(np.arange(nc) + 0.5, np.arange(nr) + 0.5)
    bed = 0.05 * ((xc - 6.0) ** 2 + (yc - 6.0) ** 2)  # a bowl
    op = _op((nr, nc), bed=bed, coef=1.0)
    h0 = np.where((xc - 4.0) ** 2 + (yc - 5.0) ** 2 < 4.0, 1.0, 0.0).ravel()
    lo, hi = 0.0, 5.0
    for _ in range(100):
        level = 0.5 * (lo + hi)
        lo, hi = (level, hi) if np.maximum(level - bed, 0.0).sum() < h0.sum() else (lo, level)
    lake = np.maximum(level - bed, 0.0).ravel()
    distance = []
    for dt in (1.0e3, 1.0e4):
        res = advance(op, h0, dt, tol=1e-10)
        h = res.h_end.ravel()
        assert res.residual < 1e-9
        assert np.all(h >= 0.0)
        assert h.sum() == pytest.approx(h0.sum(), rel=1e-9)
        distance.append(np.abs(h - lake).sum() / h0.sum())
        # the error estimate says the step was long (the controller keeps steps short)
        assert res.error > 0.05
    assert distance[1] < 0.5 * distance[0] and distance[1] < 0.08, distance  # measured 0.13, 0.054


def test_sinks_take_the_outflow():
    op = _op((1, 4), bed=np.array([[3.0, 2.0, 1.0, 0.0]]), sink=np.array([[False] * 3 + [True]]))
    h0 = np.array([1.0, 1.0, 1.0, 0.0])
    res = advance(op, h0, 50.0, tol=1e-12)
    h = res.h_end.ravel()
    assert h[3] == 0.0 and h.sum() < 0.5 * h0.sum()
    # what left the wet cells crossed the last face into the sink
    assert res.moved[2] == pytest.approx(h0.sum() - h.sum(), rel=1e-6)


def test_transport_moves_the_first_moment_with_the_lava():
    """Particles carried from h_start to h_end move their volume's centroid and spread as the
    heights did (the map is the transpose of the deposit: first-moment consistent)."""
    rng = np.random.default_rng(3)
    n = 4000
    dx = 1.0
    px = rng.normal(20.0, 3.0, n)
    py = rng.normal(20.0, 3.0, n)
    vol = np.full(n, 1.0 / n) * 30.0
    bed = np.add.outer(np.zeros(40), 0.2 * np.arange(40) * dx)  # sloping down towards -x
    bed = bed[:, ::-1].copy()
    op = _op((40, 40), bed=bed, coef=1.0, dx=dx)
    rad = np.full(n, 2.5 * dx)
    h0 = deposit_kernel(px, py, rad, vol / dx**2, 0.0, 0.0, dx, 40, 40, np.zeros((40, 40))).ravel()
    res = advance(op, h0, 150.0, tol=1e-12)
    nx, ny = transport(op, px, py, rad, res.moved, h0, res.h_end.ravel())
    xc, yc = np.meshgrid(np.arange(40) + 0.5, np.arange(40) + 0.5)
    h1 = res.h_end
    cx_grid = (h1 * xc).sum() / h1.sum()
    cx_part = (vol * nx).sum() / vol.sum()
    shift = cx_grid - (vol * px).sum() / vol.sum()
    assert shift > 1.0  # the lava moved downslope by more than a cell
    assert cx_part == pytest.approx(cx_grid, abs=0.03 * shift)
    # the deposit adds its kernel's own variance to the heights' spread
    one = deposit_kernel(np.array([20.5]), np.array([20.5]), rad[:1], np.array([1.0]),
                         0.0, 0.0, dx, 40, 40, np.zeros((40, 40)))  # fmt: skip
    var_kernel = (one * (xc - 20.5) ** 2).sum()
    var_grid = (h1 * (xc - cx_grid) ** 2).sum() / h1.sum()
    var_part = (vol * (nx - cx_part) ** 2).sum() / vol.sum()
    assert var_part + var_kernel == pytest.approx(var_grid, rel=0.02)
    assert np.allclose((vol * ny).sum() / vol.sum(), (h1 * yc).sum() / h1.sum(), atol=0.05)


@pytest.mark.parametrize("radius", [1.0, 2.5])
def test_subcell_velocity_brings_the_particles_closer_to_the_grids_heights(radius):
    """A Picard step of a Gaussian pile on a slope: with the sub-cell part of the velocity the
    particles' own deposit at their new positions lies closer to the heights the grid solved
    (L1 share 0.097 against 0.104 at a one-cell kernel, 0.109 against 0.112 at 2.5 cells),
    and their centroid still follows the grid's."""
    rng = np.random.default_rng(3)
    n, dx = 4000, 1.0
    px, py = rng.normal(20.0, 3.0, n), rng.normal(20.0, 3.0, n)
    vol = np.full(n, 30.0 / n)
    bed = np.add.outer(np.zeros(40), 0.2 * np.arange(40) * dx)[:, ::-1].copy()
    op = _op((40, 40), bed=bed, coef=1.0, dx=dx)
    rad = np.full(n, radius * dx)
    args = (0.0, 0.0, dx, 40, 40)
    h0 = deposit_kernel(px, py, rad, vol / dx**2, *args, np.zeros((40, 40))).ravel()
    res = lg.advance_picard(op, h0, 150.0)
    h1 = res.h_end
    xc = np.meshgrid(np.arange(40) + 0.5, np.arange(40) + 0.5)[0]
    cx_grid = (h1 * xc).sum() / h1.sum()
    mismatch = {}
    for subcell in (False, True):
        nx, ny = transport(op, px, py, rad, res.moved, h0, h1.ravel(), floor=0.1, subcell=subcell)
        hp = deposit_kernel(nx, ny, rad, vol / dx**2, *args, np.zeros((40, 40)))
        mismatch[subcell] = np.abs(hp - h1).sum() / h1.sum()
        assert (vol * nx).sum() / vol.sum() == pytest.approx(cx_grid, abs=0.015)
    assert mismatch[True] < mismatch[False]


def test_subcell_velocity_leaves_filling_cells_alone():
    """A row of cells whose two end cells feed its middle: the same flux through every inner
    face towards x = 4.5 m, so the cells between pass their lava on and the middle one fills.
    No cell the points cross spreads apart, so the sub-cell part is zero and the points move
    exactly as without it; with the flux reversed (the middle drains) they move differently."""
    n_cols = 9
    op = _op((1, n_cols))
    x_faces = np.arange(1, n_cols)  # the inner faces' x (m)
    inward = np.where(x_faces < 4.5, 0.3, -0.3)
    h0 = np.full(n_cols, 1.0)
    div = np.zeros(n_cols)
    np.add.at(div, op.left, inward)
    np.add.at(div, op.right, -inward)
    h1 = h0 - div
    x = np.linspace(1.2, 7.8, 40)  # off the end cells, the sources
    y = np.full(40, 0.5)
    rad = np.full(40, 1.0)
    args = (op, x, y, rad, inward, h0, h1)
    plain = transport(*args, floor=0.1)
    np.testing.assert_array_equal(transport(*args, floor=0.1, subcell=True)[0], plain[0])
    outward = -inward
    h2 = h0 + div
    assert h2.min() > 0.0
    spread = transport(op, x, y, rad, outward, h0, h2, floor=0.1, subcell=True)[0]
    assert not np.allclose(spread, transport(op, x, y, rad, outward, h0, h2, floor=0.1)[0])


def test_fill_dry_extends_by_rings():
    v = np.zeros((5, 5))
    wet = np.zeros((5, 5), dtype=bool)
    v[2, 2], wet[2, 2] = 4.0, True
    out = fill_dry(v, wet, -1.0, 1)
    assert out[2, 2] == 4.0 and out[1, 1] == 4.0 and out[3, 2] == 4.0
    assert out[0, 0] == -1.0  # beyond one ring: the default
    assert np.all(fill_dry(v, wet, -1.0, 2) == 4.0)


def test_velocity_is_the_lubrication_velocity_on_a_uniform_sheet():
    """A 1 m sheet on a 0.1 slope, c = 2: q = c h^3 s per unit width, u = q / h = 0.2 m/s
    downslope (hand calculation), at points away from the window's closed edges."""
    shape = (7, 12)
    bed = np.tile(-0.1 * np.arange(12.0) * 2.0, (7, 1))  # cells 2 m wide: slope 0.1 along +x
    op = _op(shape, bed=bed, coef=2.0, dx=2.0)
    h = np.ones(84)
    ux, uy, th = lg.flow_at(
        op, np.array([11.0, 13.0]), np.array([7.0, 6.5]), np.array([3.0, 3.0]), h
    )
    assert np.allclose(ux, 0.2, rtol=1e-12)
    assert np.allclose(uy, 0.0, atol=1e-14)
    assert np.allclose(th, 1.0, rtol=1e-14)


def test_slope_current_matches_the_thin_layer_reference():
    """The grid's heights alone (no particles), a box released on a 10-degree slope, 2 m cells:
    front and centroid at 3600 s against the 1-D thin-layer solution on 0.25 m cells
    (:func:`lavahazard.analytical.thin_layer_1d`, both measured as the accuracy sweep does).

    The face mobility is the mean of the two cells' where lava flows from thin to thick, as in
    the bulk of a slope current (thickening towards its front): capped at the upwind cell's
    alone, the grid's current lagged, front -3.33 % and centroid -4.04 % against -1.67 % and
    -2.68 % (cap 2: -1.81 % and -2.02 %)."""
    import math

    from lavahazard.accuracy_sweep.cases import DENSITY, GRAVITY, VISCOSITY, InclinedPlane

    case = InclinedPlane()
    ref = case.reference_errors()
    dx = 2.0
    nc = int((case.upslope_x + 1.6 * case.front(case.duration) + 20.0) / dx)
    cx = (np.arange(nc) + 0.5) * dx
    bed = -math.tan(math.radians(case.slope_deg)) * cx[None, :]
    op = _op((1, nc), bed=bed, coef=DENSITY * GRAVITY / (3.0 * VISCOSITY), dx=dx)
    h = np.where((cx > case.upslope_x) & (cx < case.upslope_x + case.length), case.thickness, 0.0)
    t, dt = 0.0, 1.0
    while t < case.duration:
        d = min(dt, case.duration - t)
        res = advance(op, h, d)
        if res.error > 0.1:
            dt = 0.5 * d
            continue
        h, t, dt = res.h_end.ravel(), t + d, 1.5 * d
    got = case._score(cx - case.upslope_x, h)
    assert h.sum() * dx == pytest.approx(case.length * case.thickness, rel=1e-12)
    assert got["slope_front_err"] == pytest.approx(ref["slope_front_err"], abs=0.005)
    assert got["slope_centroid_err"] == pytest.approx(ref["slope_centroid_err"], abs=0.01)


def test_stage_converges_where_the_sweeps_diverge():
    """Steep, rough slopes and long stages, where the Gauss-Seidel sweeps alone can diverge
    (each cell draws lava its upslope neighbour, held, does not have: a chain of dry cells
    fills itself, the residual up to 100 times the start's): each stage still converges to the
    complementarity solution, the volume kept. (Where the sweeps ran away on a real scene, and
    Newton's iterates after them, see test_grid_implicit_on_the_ten_day_cone_at_5m.)"""
    rng = np.random.default_rng(0)
    diverged = 0
    for _ in range(40):
        nr, nc = int(rng.integers(1, 6)), int(rng.integers(8, 30))
        x = (np.arange(nc) + 0.5) * 5.0
        bed = -rng.uniform(0.1, 0.8) * x[None, :] + rng.normal(0, rng.uniform(0, 1), (nr, nc))
        h0 = np.where(rng.random((nr, nc)) < 0.3, rng.uniform(0, 0.5, (nr, nc)), 0.0).ravel()
        op = _op((nr, nc), bed=bed, coef=rng.uniform(1, 10), dx=5.0)
        a = 10 ** rng.uniform(0, 3)

        def norm(hh, op=op, a=a, h0=h0):
            g = hh - a * op.rate(hh) - h0
            return np.abs(np.minimum(hh, g)).max() / h0.max()

        swept = h0.copy()
        lg._gauss_seidel(swept, op.b, op.c, h0, op.q, op.sink, a, op.inv_dx2, nr, nc, 4)
        diverged += norm(swept) > norm(h0)
        h, info = op.solve_stage(h0, h0, a, tol=1e-10)
        assert np.all(np.isfinite(h)) and np.all(h >= 0.0)
        assert info["residual"] < 1e-10 and norm(h) < 1e-9
        # no sinks, closed window: the stage only moves lava (dry cells ask nothing here)
        assert h.sum() == pytest.approx(h0.sum() + info["clipped"], rel=1e-9)
    assert diverged >= 3  # the cases do exercise the guard


def test_flow_thickness_is_the_kernel_mean_of_the_heights():
    """``flow_at`` gathers the thickness with the deposit's own normalised weights: at each
    point the sum over cells of (the unit deposit of that point) x (the heights)."""

    def thickness_at(op, x, y, rad, h):
        return lg.flow_at(op, x, y, rad, h)[2]

    rng = np.random.default_rng(6)
    op = _op((9, 11))
    h = rng.uniform(0.0, 3.0, 99)
    x, y = rng.uniform(0.5, 10.5, 20), rng.uniform(0.5, 8.5, 20)
    rad = rng.uniform(1.0, 3.0, 20)
    got = thickness_at(op, x, y, rad, h)
    for k in range(20):
        w = deposit_kernel(x[k : k + 1], y[k : k + 1], rad[k : k + 1], np.ones(1),
                           0.0, 0.0, 1.0, 9, 11, np.zeros((9, 11)))  # fmt: skip
        assert got[k] == pytest.approx(float((w.ravel() * h).sum()), rel=1e-12)
    assert np.allclose(thickness_at(op, x, y, rad, np.full(99, 2.0)), 2.0, rtol=1e-14)


# --------------------------------------------------------------------------------------------
# The Picard step (implicit_step = "picard")
# --------------------------------------------------------------------------------------------


def test_picard_solve_by_hand():
    """Two cells on flat ground, heights (a, 0): the face mobility is the mean ``c a^3 / 2``
    (below twice the upwind cell's), and backward Euler with it frozen is the 2 x 2 system
    ``[[1 + w, -w], [-w, 1 + w]] h = (a, 0)``, ``w = dt K_f / dx^2``: ``h = a (1 + w, w) /
    (1 + 2 w)``; the face's volume is what the second cell gained."""
    a, c, dt, dx = 2.0, 0.3, 0.7, 1.5
    op = _op((1, 2), coef=c, dx=dx)
    h, moved = lg.picard_solve(op, np.array([a, 0.0]), np.array([a, 0.0]), dt)
    w = dt * (c * a**3 / 2.0) / dx**2
    np.testing.assert_allclose(h, a * np.array([1.0 + w, w]) / (1.0 + 2.0 * w), rtol=1e-13)
    assert moved[0] / dx**2 == pytest.approx(h[1], rel=1e-13)


def test_picard_solve_is_backward_euler_of_the_frozen_flux_split():
    """On a 2-D window with a bed, a vent, a sink and dry cells: the new heights are the start
    plus the supply minus the divergence of the returned face volumes (conservation), and
    each face volume is ``dt (K_f (h_L - h_R) + u h_donor)`` at the new heights with ``K_f``
    from the operator's own face mobility at ``h_lag`` (:meth:`LubricationGrid._face_mobility`)
    and ``u = K_f |b_L - b_R| / h_lag(donor)``, or, where the bed falls towards the cell the
    lagged surface rises to, ``dt K_f (S_L - S_R) / (h_L - h_R) (h_L - h_R)`` at the lagged
    differences and the new heights, and nothing where the lagged surface is level,
    transcribed here face by face."""
    rng = np.random.default_rng(11)
    nr, nc = 7, 9
    bed = rng.uniform(0.0, 2.0, (nr, nc))
    supply = np.zeros((nr, nc))
    supply[3, 4] = 0.05
    sink = np.zeros((nr, nc), dtype=bool)
    sink[0, 0] = True
    op = _op((nr, nc), bed=bed, coef=rng.uniform(0.1, 1.0, (nr, nc)), supply=supply, sink=sink)
    h0 = np.where(rng.random(nr * nc) < 0.6, rng.uniform(0.0, 1.5, nr * nc), 0.0)
    h0[0] = 0.0
    lag = np.maximum(h0, rng.uniform(0.0, 0.3, nr * nc) * (h0 > 0.0))
    dt = 0.4
    h, moved = lg.picard_solve(op, h0, lag, dt)
    kf = op._face_mobility(np.where(op.sink, 0.0, lag))[0]
    expected = np.empty_like(moved)
    against = 0
    for f, (i, j) in enumerate(zip(op.left, op.right)):
        db = op.b[i] - op.b[j]
        dh = lag[i] - lag[j]
        ratio = (dh + db) / dh if db != 0.0 and dh != 0.0 else 1.0
        if abs(ratio) <= 1e-9:
            expected[f] = 0.0
            continue
        if 0.0 < ratio < 1.0:
            against += 1
            expected[f] = dt * kf[f] * ratio * (h[i] - h[j])
            continue
        donor = i if db >= 0.0 else j
        h_d = lag[donor] if lag[donor] > 0.0 else max(lag[i], lag[j])
        u = kf[f] * abs(db) / h_d if kf[f] > 0.0 else 0.0
        expected[f] = dt * (kf[f] * (h[i] - h[j]) + u * h[donor] * (1.0 if donor == i else -1.0))
    assert against > 5  # the window holds faces of both kinds
    np.testing.assert_allclose(moved, expected, rtol=1e-12, atol=1e-15)
    div = np.zeros(nr * nc)
    np.add.at(div, op.left, moved)
    np.add.at(div, op.right, -moved)
    keep = ~op.sink
    np.testing.assert_allclose(
        h[keep], (h0 + dt * op.q - div * op.inv_dx2)[keep], rtol=1e-10, atol=1e-12
    )
    assert h.min() >= 0.0 and h[0] == 0.0


def test_picard_lava_against_a_rising_slope_by_hand():
    """Two cells, the bed rising by ``db`` to the right, a thick column ``a`` on the left and a
    film ``e`` on the right under the lower surface: the face's flux ``K_f (S_L - S_R)`` is a
    diffusion of ``h`` with the weight ``K_f (S_L - S_R) / (h_L - h_R)``, and backward Euler with
    it frozen is ``h = ((1 + w) a + w e, w a + (1 + w) e) / (1 + 2 w)``. Split into a diffusion and
    an advection from the film, the face's velocity was ``K_f db / e``: the film passed on
    ``a / e`` times what it held."""
    a, e, db, c, dt = 2.0, 1.0e-3, 1.5, 0.3, 0.7
    op = _op((1, 2), bed=np.array([[0.0, db]]), coef=c)
    h0 = np.array([a, e])
    h, moved = lg.picard_solve(op, h0, h0, dt)
    kf = op._face_mobility(h0)[0][0]
    w = dt * kf * ((a - db - e) / (a - e))
    np.testing.assert_allclose(h, np.array([(1 + w) * a + w * e, w * a + (1 + w) * e]) / (1 + 2 * w),
                               rtol=1e-13)  # fmt: skip
    assert moved[0] == pytest.approx(h[1] - e, rel=1e-12)


def test_loop_free_volumes_take_the_same_change_through_a_gradient_flow():
    """On a window with random mobilities (some faces closed), a sink and a change made by
    random, circulating face volumes: the returned volumes have the same divergence, are a
    gradient (``moved / (dt K_f)`` sums to zero round every 2 x 2 block of open faces) and
    carry nothing through a closed face. On flat ground the Picard corrector's own volumes
    are such a flow already, and they come back unchanged."""
    rng = np.random.default_rng(5)
    nr, nc, dt = 6, 8, 3.0
    sink = np.zeros((nr, nc), dtype=bool)
    sink[0, -1] = True
    op = _op((nr, nc), sink=sink)
    nf = op.left.size
    kf = rng.uniform(0.1, 2.0, nf) * (rng.random(nf) < 0.9)
    circulating = rng.normal(0.0, 1.0, nf) * (kf > 0.0)
    div = np.zeros(nr * nc)
    np.add.at(div, op.left, circulating)
    np.add.at(div, op.right, -circulating)
    change = np.where(op.sink, 0.0, div * op.inv_dx2)
    moved = lg.loop_free_volumes(op, kf, change, dt)
    got = np.zeros(nr * nc)
    np.add.at(got, op.left, moved)
    np.add.at(got, op.right, -moved)
    keep = ~op.sink
    np.testing.assert_allclose((got * op.inv_dx2)[keep], change[keep], atol=1e-10)
    assert np.all(moved[kf == 0.0] == 0.0)
    phi_diff = np.where(kf > 0.0, moved / (dt * np.where(kf > 0.0, kf, 1.0)), np.nan)
    fx, fy = lg.face_fields(op, phi_diff)
    loops = fx[:-1, 1:-1] + fy[1:-1, 1:] - fx[1:, 1:-1] - fy[1:-1, :-1]
    open_loops = loops[np.isfinite(loops)]
    assert open_loops.size > 10
    np.testing.assert_allclose(open_loops, 0.0, atol=1e-10)
    # flat ground: the corrector's volumes are the gradient flow of its mobilities
    h0 = np.where(rng.random(nr * nc) < 0.5, rng.uniform(0.2, 1.0, nr * nc), 0.0) * keep.ravel()
    hp = lg.picard_solve(op, h0, h0, dt)[0]
    hc, own = lg.picard_solve(op, h0, np.maximum(h0, hp), dt)
    kfc = lg._picard_heights(op, h0, np.maximum(h0, hp), dt)[1]
    np.testing.assert_allclose(lg.advance_picard(op, h0, dt).moved, own, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(lg.loop_free_volumes(op, kfc, np.where(keep.ravel(), h0 - hc, 0.0), dt),
                               own, rtol=1e-9, atol=1e-12)  # fmt: skip


def test_picard_keeps_a_lake_at_rest_and_the_lava_positive():
    """A lake whose surface is flat over a rough bed stays exactly as it is at any step (the
    bed's advection and the diffusion cancel at the frozen level); on a steep slope with a sink
    a step of 10^4 explicit limits keeps every height non-negative (an M-matrix) and the
    volume exact: what the cells lost crossed into the sink; the front advances one cell per
    solve, two in the step (predictor and corrector)."""
    rng = np.random.default_rng(3)
    bed = rng.uniform(0.0, 0.5, (6, 7))
    h0 = (1.0 - bed).ravel()
    op = _op((6, 7), bed=bed, coef=2.0)
    for dt in (1.0, 1.0e4):
        res = lg.advance_picard(op, h0, dt)
        np.testing.assert_allclose(res.h_end.ravel(), h0, rtol=0.0, atol=1e-12)
    xc = np.arange(8) + 0.5
    bed = np.broadcast_to(-2.0 * xc, (3, 8)).copy()
    sink = np.zeros((3, 8), dtype=bool)
    sink[:, -1] = True
    op = _op((3, 8), bed=bed, coef=1.0, sink=sink)
    h0 = np.where(np.broadcast_to(xc, (3, 8)) < 3.0, 0.5, 0.0).ravel()
    h = lg.advance_picard(op, h0, 1.0e3).h_end
    assert np.all(h >= 0.0) and h.sum() == pytest.approx(h0.sum(), rel=1e-12)
    assert np.all(h[:, :5] > 0.0) and np.all(h[:, 5:] == 0.0)
    h0 = np.where(np.broadcast_to(xc, (3, 8)) > 4.0, 0.5, 0.0).ravel() * ~sink.ravel()
    res = lg.advance_picard(op, h0, 1.0e3)
    h = res.h_end.ravel()
    assert np.all(h >= 0.0)
    into_sink = (
        sum(res.moved[f] for f in range(op.left.size) if sink.ravel()[op.right[f]]) / op.grid.dx**2
    )
    assert h.sum() + into_sink == pytest.approx(h0.sum(), rel=1e-12)
    # the corrector, frozen at the midpoint of the predictor's drain, lets the lava go (frozen
    # at the predictor's drained end it kept 99 % of it, with an error estimate of 0.46)
    assert into_sink > 0.9 * h0.sum()  # measured 97.8 %


def test_picard_step_is_first_order_and_its_estimate_follows():
    """The dam break of the SDIRK2 tests (2 s) by Picard steps: the error against a fine-step
    SDIRK2 reference halves with the step (first order), and the estimate falls with it."""
    ref = _dam_break(1.0 / 512)
    op = _op((1, 40), coef=1.0, dx=0.25)
    x = (np.arange(40) + 0.5) * 0.25
    start = np.where(np.abs(x - 5.0) < 1.5, 1.0 - ((x - 5.0) / 1.5) ** 2, 0.0) + 0.05
    errors, estimates = [], []
    for n in (16, 32, 64):
        h = start
        err = 0.0
        for _ in range(n):
            res = lg.advance_picard(op, h, 2.0 / n)
            h = res.h_end.ravel()
            err = max(err, res.error)
        errors.append(np.abs(h - ref).sum())
        estimates.append(err)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.8) & (orders < 1.5)), orders
    assert estimates[0] > estimates[1] > estimates[2]
