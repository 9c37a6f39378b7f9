"""Where the lava a Newton grid step erupted lies at its end, and the new particles put there.

A grid step (:mod:`lavahazard.grid_step`) feeds the vents' supply into its solve and ends with
the heights ``h_end`` of all the lava, old and new. The particles already present move along
the step's mass-preserving map (:func:`lavahazard.lubrication_grid.transport`); the particles
the vents emitted during the step must then stand for the rest. The Newton step places them
here; the Picard step moves them from their vent points (:meth:`GridStep.new_particles
<lavahazard.grid_step.GridStep.new_particles>` says why).

:func:`erupted_heights` follows the erupted lava through the step on the grid: a tracer of
thickness ``rho`` carried by the step's face volumes along the same path ``h(s) = (1 - s)
h_start + s h_end`` that moves the particles, fed by the supply uniformly in ``s``,

    d rho / ds + div(Phi c) = q dt,    c = rho / h(s),

with first-order upwind faces and sub-steps in ``s`` of at most half a cell's outflow. Its
continuity is the heights' own (``dh/ds + div Phi = q dt``), so ``0 <= rho <= h`` up to the
sub-steps' first-order error.
:func:`place_new_particles` puts the new particles on the cells by the smaller of that
thickness and the part of ``h_end`` the old particles do not already cover at their new
positions (so that the particles' lava, old and new, draws ``h_end``), in a systematic sample
(each cell gets its share to within one particle), each at the best of
:data:`CANDIDATES` points of its cell away from the particles near it, as the explicit
emitter places its particles (:func:`lavahazard.sph.emission.emit_particles`).

Moving each new particle from its vent point by a random share of the step's displacement
there puts too many of them near the vent: a flow diverging from a vent has a small mean
velocity over the vent's own cells. Constant flux, 10 m3/s, 1 800 s, 4 m particles, seed 5: 1 107 of
the last step's 2 813 m3 stayed within 10 m of the vent where the solve held 653 m3
(``benchmarks/implicit_vent.py``, ``docs/validation.md``).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from ._jit import JIT

__all__ = ["erupted_heights", "place_new_particles", "CANDIDATES"]

#: Candidate points per new particle; the one farthest from the particles near it is taken.
CANDIDATES = 8
#: The most particles of one cell that a new particle's candidates are kept away from (the
#: latest placed first): a cell one particle spacing wide holds a few.
NEAR_PER_CELL = 32
#: The most sub-steps of :func:`erupted_heights` in the path parameter ``s``; the shortest is
#: 1 / MAX_TRACER_SUBSTEPS (a cell the step drains to nothing stops the sub-steps shrinking).
MAX_TRACER_SUBSTEPS = 4096


def erupted_heights(op, moved, h_start, h_end, dt):
    """Thickness (m) of the lava the vents erupted during a grid step, per cell at its end.

    Parameters
    ----------
    op : lavahazard.lubrication_grid.LubricationGrid
        The step's operator: its window, supply ``q`` (m s-1 per cell) and sinks.
    moved : ndarray of float
        The volume that crossed each face over the step (m3; ``StageResult.moved``).
    h_start, h_end : ndarray of float
        Heights at the step's start and end (m), flattened.
    dt : float
        The step (s).

    Returns
    -------
    ndarray of float, shape (n_rows, n_cols)
        The erupted lava's thickness (m); it sums to the supply's volume, less what the
        upwind faces carried off the window's edge.
    """
    from .lubrication_grid import face_fields

    nr, nc = op.shape
    fx, fy = face_fields(op, moved / op.grid.dx)
    src = (op.q * dt).reshape(nr, nc)
    return _tracer(
        fx, fy, h_start.reshape(nr, nc), h_end.reshape(nr, nc), src, op.grid.dx,
        MAX_TRACER_SUBSTEPS,
    )  # fmt: skip


@nb.njit(**JIT)
def _tracer(fx, fy, a, b, src, dx, max_sub):
    nr, nc = a.shape
    rho = np.zeros((nr, nc))
    flow = np.zeros((nr, nc))
    # the box of cells the tracer can have reached: the supplied cells, one more ring a sub-step
    j0, j1, i0, i1 = nr, -1, nc, -1
    for j in range(nr):
        for i in range(nc):
            if src[j, i] > 0.0:
                j0, j1, i0, i1 = min(j0, j), max(j1, j), min(i0, i), max(i1, i)
    if j1 < 0:
        return rho
    s = 0.0
    shortest = 1.0 / max_sub
    for _ in range(max_sub):
        if s >= 1.0:
            break
        j0, j1 = max(j0 - 1, 0), min(j1 + 1, nr - 1)
        i0, i1 = max(i0 - 1, 0), min(i1 + 1, nc - 1)
        ds = 1.0 - s
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                out = (
                    max(fx[j, i + 1], 0.0) + max(-fx[j, i], 0.0)
                    + max(fy[j + 1, i], 0.0) + max(-fy[j, i], 0.0)
                ) / dx  # fmt: skip
                if (rho[j, i] > 0.0 or src[j, i] > 0.0) and out > 0.0:
                    h = (1.0 - s) * a[j, i] + s * b[j, i]
                    ds = min(ds, max(0.5 * h / out, shortest))
        # each cell's share of tracer in its lava at s, the upwind value of its faces
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                h = (1.0 - s) * a[j, i] + s * b[j, i]
                if rho[j, i] <= 0.0:
                    flow[j, i] = 0.0
                elif h > rho[j, i]:
                    flow[j, i] = rho[j, i] / h
                else:
                    flow[j, i] = 1.0
        new = rho.copy()
        for j in range(j0, j1 + 1):  # the west-east faces: cells (j, i - 1) and (j, i)
            for i in range(i0, i1 + 2):
                _upwind(new, flow, fx[j, i], j, i - 1, j, i, ds, dx)
        for j in range(j0, j1 + 2):  # the south-north faces: cells (j - 1, i) and (j, i)
            for i in range(i0, i1 + 1):
                _upwind(new, flow, fy[j, i], j - 1, i, j, i, ds, dx)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                rho[j, i] = new[j, i] + ds * src[j, i]
        s += ds
    if s < 1.0:
        # the sub-steps ran out: the supply still due goes in where it enters
        for j in range(nr):
            for i in range(nc):
                rho[j, i] += (1.0 - s) * src[j, i]
    return rho


@nb.njit(inline="always", **JIT)
def _upwind(new, flow, f, j_lo, i_lo, j_hi, i_hi, ds, dx):
    """Move the tracer a face passes in a sub-step ``ds`` from its upwind cell to the other.

    ``f`` is the face's volume per unit length (m2), positive from cell ``(j_lo, i_lo)`` to
    ``(j_hi, i_hi)``; a cell outside the window gives nothing and takes what leaves.
    """
    nr, nc = new.shape
    if f > 0.0:
        ju, iu, jd, id_ = j_lo, i_lo, j_hi, i_hi
    elif f < 0.0:
        ju, iu, jd, id_ = j_hi, i_hi, j_lo, i_lo
    else:
        return
    if not (0 <= ju < nr and 0 <= iu < nc):
        return
    m = min(ds * abs(f) * flow[ju, iu] / dx, new[ju, iu])
    new[ju, iu] -= m
    if 0 <= jd < nr and 0 <= id_ < nc:
        new[jd, id_] += m


def place_new_particles(op, erupted, h_end, x, y, radius, volume, n, rng):
    """Positions (m) of ``n`` new particles for the lava a grid step erupted.

    Parameters
    ----------
    op : lavahazard.lubrication_grid.LubricationGrid
        The step's operator (its window and sinks).
    erupted : ndarray of float, shape (n_rows, n_cols)
        The erupted lava's thickness at the step's end (m), :func:`erupted_heights`.
    h_end : ndarray of float
        All the lava's heights at the step's end (m), flattened.
    x, y, radius, volume : ndarray of float
        The old particles at their new positions (m), their deposit radius (m) and volume (m3).
    n : int
        New particles, each of the same volume.
    rng : numpy.random.Generator
        The emitter's generator.

    Returns
    -------
    new_x, new_y : ndarray of float
        Positions (m). Cells on the window's sinks take the erupted lava the step carried
        there, and the particles put on them leave the run as outflow.
    """
    from .lubrication_grid import deposit_kernels

    g = op.grid
    nr, nc = op.shape
    cell = g.dx
    covered = deposit_kernels(
        x, y, radius, (volume / cell**2)[None, :], g.x0, g.y0, cell, nr, nc,
        np.zeros((1, nr, nc)),
    )[0]  # fmt: skip
    sink = op.sink.reshape(nr, nc)
    open_part = np.maximum(h_end.reshape(nr, nc) - covered, 0.0)
    weight = np.where(sink, erupted, np.minimum(erupted, open_part))
    if not weight.sum() > 0.0:
        weight = erupted  # the old particles cover all of h_end: where the tracer put it
    cum = np.cumsum(weight.ravel())
    picks = (np.arange(n) + rng.random()) / n * cum[-1]
    k = np.minimum(np.searchsorted(cum, picks, side="right"), cum.size - 1)
    rows, cols = np.divmod(k, nc)
    cand = rng.random((n, CANDIDATES, 2))
    return _best_candidates(
        rows, cols, sink.ravel()[k], cand, x, y, g.x0, g.y0, cell, nr, nc, np.empty(n),
        np.empty(n),
    )  # fmt: skip


@nb.njit(**JIT)
def _best_candidates(rows, cols, on_sink, cand, x, y, x0, y0, dx, nr, nc, out_x, out_y):
    """Each new particle at the candidate of its cell farthest from the particles near it.

    "Near" is within the 3 x 3 cells around it: the old particles ``x, y`` and the new ones
    placed before it, at most :data:`NEAR_PER_CELL` of each cell. Distances are capped at two
    cells. A particle on a sink cell (``on_sink``) takes its first candidate: it leaves the run.
    """
    head = np.full(nr * nc, -1)
    n_old = x.shape[0]
    n = rows.shape[0]
    nxt = np.full(n_old + n, -1)
    px = np.empty(n_old + n)
    py = np.empty(n_old + n)
    for p in range(n_old):
        i = int(math.floor((x[p] - x0) / dx))
        j = int(math.floor((y[p] - y0) / dx))
        px[p] = x[p]
        py[p] = y[p]
        if 0 <= i < nc and 0 <= j < nr:
            nxt[p] = head[j * nc + i]
            head[j * nc + i] = p
    cap = 2.0 * dx
    for m in range(n):
        j, i = rows[m], cols[m]
        best = -1.0
        bx = x0 + (i + cand[m, 0, 0]) * dx
        by = y0 + (j + cand[m, 0, 1]) * dx
        if on_sink[m]:
            out_x[m] = bx
            out_y[m] = by
            continue
        for c in range(cand.shape[1]):
            cx = x0 + (i + cand[m, c, 0]) * dx
            cy = y0 + (j + cand[m, c, 1]) * dx
            d = cap
            for jj in range(max(j - 1, 0), min(j + 2, nr)):
                for ii in range(max(i - 1, 0), min(i + 2, nc)):
                    q = head[jj * nc + ii]
                    seen = 0
                    while q >= 0 and seen < NEAR_PER_CELL:
                        d = min(d, math.hypot(px[q] - cx, py[q] - cy))
                        q = nxt[q]
                        seen += 1
            if d > best:
                best, bx, by = d, cx, cy
        p = n_old + m
        px[p] = bx
        py[p] = by
        nxt[p] = head[j * nc + i]
        head[j * nc + i] = p
        out_x[m] = bx
        out_y[m] = by
    return out_x, out_y
