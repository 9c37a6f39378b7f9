"""Where a Newton grid step's erupted lava ends, and the new particles put there
(``lavahazard.erupted_lava``), against hand-built steps whose answer is known."""

import numpy as np
import pytest

from lavahazard.erupted_lava import erupted_heights, place_new_particles
from lavahazard.lubrication_grid import CellGrid, LubricationGrid

DX = 2.0  # m
DT = 100.0  # s


def _row_step(h_start, face_volume, supply_cell, supply_thickness):
    """A 3 x 8 window whose middle row carries lava east through its west-east faces.

    ``face_volume[c]`` (m3) crosses the face between columns ``c`` and ``c + 1`` of the middle
    row; the supply (m of thickness over the step) enters cell ``supply_cell`` of that row.
    Returns the operator, the faces' volumes and the end heights that they and the supply make.
    """
    nr, nc = 3, 8
    grid = CellGrid(0.0, 0.0, DX, nr, nc)
    q = np.zeros((nr, nc))
    q[1, supply_cell] = supply_thickness / DT
    op = LubricationGrid(grid, np.zeros((nr, nc)), np.ones((nr, nc)), q)
    moved = np.zeros(nr * (nc - 1) + (nr - 1) * nc)
    fx = np.zeros((nr, nc - 1))
    fx[1, : len(face_volume)] = face_volume
    moved[: nr * (nc - 1)] = fx.ravel()
    # h_end = h_start + q dt - div(Phi) / dx, Phi = moved / dx per unit face length
    div = np.zeros((nr, nc))
    div[:, :-1] += fx / DX**2
    div[:, 1:] -= fx / DX**2
    h_end = h_start + q * DT - div
    assert np.all(h_end >= 0.0)
    return op, moved, h_end


def test_lava_erupted_onto_dry_ground_is_all_the_lava_at_the_end():
    """With nothing there at the step's start, every cubic metre at its end was erupted in it:
    the tracer is the end heights (and sums to the supply), up to the first-order error of its
    sub-steps in ``s`` (measured: 0.12 % at most, in the supplied cell)."""
    h0 = np.zeros((3, 8))
    op, moved, h1 = _row_step(h0, [0.0, 32.0, 20.0, 8.0], supply_cell=1, supply_thickness=10.0)
    rho = erupted_heights(op, moved, h0.ravel(), h1.ravel(), DT)
    assert rho.sum() == pytest.approx(10.0, rel=1e-12)
    np.testing.assert_allclose(rho, h1, rtol=3e-3, atol=1e-12)


def test_erupted_lava_stays_within_the_lava_and_behind_what_was_there():
    """Lava erupted behind a standing flow pushes it on but is never more than the lava in a
    cell, and it reaches downstream no farther than the upwind faces carry it."""
    h0 = np.zeros((3, 8))
    h0[1, 1:7] = 2.0
    op, moved, h1 = _row_step(
        h0, [0.0, 16.0, 16.0, 16.0, 16.0, 16.0], supply_cell=1, supply_thickness=4.0
    )
    rho = erupted_heights(op, moved, h0.ravel(), h1.ravel(), DT)
    assert rho.sum() == pytest.approx(4.0, rel=1e-12)
    assert np.all(rho >= 0.0)
    assert np.all(rho <= h1 + 1e-12)
    # 16 m3 a face is one cell's 4 m2 x 4 m: the erupted lava fills the supplied cell's
    # neighbours first, decreasing downstream, and none is west of the vent
    row = rho[1]
    assert row[0] == 0.0
    assert np.all(np.diff(row[1:7]) <= 1e-12)


def test_each_cell_gets_its_share_of_the_new_particles_to_within_one():
    """Systematic sampling: a cell of weight ``w`` gets ``n w / sum(w)`` particles, give or
    take one, each inside its cell."""
    nr, nc = 4, 5
    grid = CellGrid(10.0, 20.0, DX, nr, nc)
    op = LubricationGrid(grid, np.zeros((nr, nc)), np.ones((nr, nc)), np.zeros((nr, nc)))
    rng = np.random.default_rng(3)
    erupted = rng.random((nr, nc)) ** 3
    h_end = erupted + 5.0  # no old particles: the tracer alone weighs the cells
    n = 37
    empty = np.zeros(0)
    x, y = place_new_particles(op, erupted, h_end.ravel(), empty, empty, empty, empty, n, rng)
    cols = np.floor((x - grid.x0) / DX).astype(int)
    rows = np.floor((y - grid.y0) / DX).astype(int)
    assert np.all((cols >= 0) & (cols < nc) & (rows >= 0) & (rows < nr))
    counts = np.zeros((nr, nc))
    np.add.at(counts, (rows, cols), 1)
    assert counts.sum() == n
    assert np.all(np.abs(counts - n * erupted / erupted.sum()) < 1.0 + 1e-9)


def test_new_particles_go_where_the_old_ones_leave_room():
    """Two cells each hold half the erupted lava, but old particles already cover one: the new
    particles go to the other."""
    nr, nc = 1, 6
    grid = CellGrid(0.0, 0.0, DX, nr, nc)
    op = LubricationGrid(grid, np.zeros((nr, nc)), np.ones((nr, nc)), np.zeros((nr, nc)))
    erupted = np.zeros((nr, nc))
    erupted[0, 1] = erupted[0, 4] = 1.0
    h_end = erupted.copy()
    # old particles at the centre of cell 4, 1 m thick over it, each spread over one cell
    old_x = np.full(4, 9.0)
    old_y = np.full(4, 1.0)
    volume = np.full(4, DX**2 / 4)
    radius = np.full(4, 0.5 * DX)
    x, _ = place_new_particles(
        op, erupted, h_end.ravel(), old_x, old_y, radius, volume, 8, np.random.default_rng(0)
    )
    assert np.all((x >= 1 * DX) & (x < 2 * DX))
