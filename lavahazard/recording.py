"""What a run keeps on the raster.

Thickness at nodes, its running maximum, arrival times, snapshots.

The particles are drawn at the nodes with their own Poly6 kernels, by default on the nodes their
columns cover only (:func:`raster_kernels`, ``[output] reconstruction``; the kernels are in
:mod:`lavahazard.sph.interpolation`), never on closed (sea) nodes, each particle adding its kernel
to the nodes of its support, whenever the driver records: by default
(``[output] record_interval = 0``) whenever a particle may have moved ``record_travel``
raster spacings (half of one) since the last record, every step with ``record_travel = 0``,
else at most ``record_interval`` seconds apart (an implicit step that would pass the next
record time is taken after a record at its start, not shortened to land on it); and always
at each snapshot time and at the end. The arrival time of a node is the first recorded time
its thickness reaches the threshold, so it is late by at most the gap between that record and
the one before: :attr:`GridRecorder.arrival_resolution` is the largest such gap of any node,
the accuracy of the arrival-time map (a front moving at ``u`` crosses half a raster cell in it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ._jit import threads_for
from .scenario import SCHEMA
from .sph.interpolation import (
    PARABOLA,
    POLY6,
    column_cover,
    column_support,
    covered_normalisation,
    raster_normalisation,
    scattered_at_nodes,
    scattered_at_nodes_parallel,
)

__all__ = [
    "COLUMN_COVER",
    "COMPACT_KAPPA",
    "RECONSTRUCTIONS",
    "GridRecorder",
    "RasterKernels",
    "advance_between_records",
    "raster_kernels",
    "snapshot_indices",
]

#: How the particles are drawn on the raster (``[output] reconstruction``): ``"columns"`` (the
#: default) puts each particle's SPH kernel only on the nodes the particles' columns cover,
#: ``"kernel"`` the whole kernel (:func:`raster_kernels`).
RECONSTRUCTIONS = SCHEMA["output"]["reconstruction"].choices
#: Radius of the area a column covers in the ``"columns"`` reconstruction, in column sides
#: ``sqrt(V/h)``: chosen by ``benchmarks/footprint_edge.py`` (``docs/validation.md``).
COLUMN_COVER = 0.9
#: Support of the ``"compact"`` reconstruction in column sides (a measured alternative).
COMPACT_KAPPA = 1.0

#: Steps the solver takes in one call between records, at most: the progress bar and a
#: Ctrl-C are served between calls (a few tenths of a second of compiled steps).
CHUNK_STEPS = 2000


@dataclass
class RasterKernels:
    """How one record draws the particles on the raster: ``sum_j weight_j W(|x - x_j|, support_j)``.

    ``weight`` (m3) and ``support`` (m) are arrays of shape ``(n_particles,)``, ``shape`` the
    kernel mode of :mod:`lavahazard.sph.interpolation`; with ``cover`` (bool, a window of the
    raster's lattice whose node ``(0, 0)`` is the lattice node ``origin = (r, c)``, which may lie
    beyond the raster) the nodes it leaves False are set to zero.
    """

    weight: np.ndarray
    support: np.ndarray
    shape: int = POLY6
    cover: np.ndarray | None = None
    origin: tuple[int, int] = (0, 0)


def raster_kernels(solver, terrain, reconstruction="columns", kappa=None, shape=PARABOLA):
    """The :class:`RasterKernels` that draw ``solver``'s lava on the raster of ``terrain``.

    ``terrain`` is a :class:`~lavahazard.terrain.TerrainArrays` of spacing ``dx``; ``h_j`` below
    is the particle's SPH thickness and ``sqrt(V_j/h_j)`` the side of the square its column
    covers, the local particle spacing.

    - ``"kernel"``: each particle's volume under its own SPH kernel (Poly6, support ``l_j``),
      as the solver sees it; its edge lies up to ``l_j`` (two column sides, more at a thin
      front) beyond the outermost particles.
    - ``"columns"``: the same kernels (support at least ``dx``), on the covered nodes only:
      those within ``max(kappa sqrt(V_j/h_j), dx)`` of some particle ``j`` (default ``kappa``
      :data:`COLUMN_COVER`), and those whose four neighbours are; each particle's volume is
      divided by its kernel's sum over the covered nodes of the lattice
      (:func:`~lavahazard.sph.interpolation.covered_normalisation`). Inside the flow every node
      is covered and the map is the kernel's; at the edge the tails beyond the columns go back
      to the particles that cast them. Closed nodes (``terrain.closed``: the sea) are never
      covered, so a column at the coast puts its whole volume on land; a particle whose
      support holds no covered node (it has moved over the sea since its step began, and
      leaves as outflow at the next) gets the weight 0.
    - ``"compact"`` (measured in ``benchmarks/footprint_edge.py``, not a scenario choice): the
      kernel ``shape`` with the support ``max(kappa sqrt(V_j/h_j), dx)`` (default ``kappa``
      :data:`COMPACT_KAPPA`), normalised on the lattice
      (:func:`~lavahazard.sph.interpolation.raster_normalisation`).

    The last two put exactly ``V_j`` on the lattice; what lies beyond the raster's edge is lost
    from the map, as with ``"kernel"``, whose tails over closed nodes are lost too
    (:meth:`GridRecorder.interpolate` writes no lava there).
    """
    if reconstruction == "kernel":
        return RasterKernels(solver.volume, solver.smoothing)
    ta, n = terrain, solver.n
    if reconstruction == "compact":
        kappa = COMPACT_KAPPA if kappa is None else kappa
        support = column_support(solver.volume, solver.thickness, kappa, ta.dx, np.empty(n))
        norm = raster_normalisation(
            solver.x, solver.y, support, ta.x0, ta.y0, ta.dx, np.empty(n), shape
        )
        return RasterKernels(solver.volume / norm, support, shape)
    if reconstruction != "columns":
        raise ValueError(
            f"reconstruction {reconstruction!r}: must be one of {(*RECONSTRUCTIONS, 'compact')}"
        )
    kappa = COLUMN_COVER if kappa is None else kappa
    radius = column_support(solver.volume, solver.thickness, kappa, ta.dx, np.empty(n))
    support = np.maximum(solver.smoothing, ta.dx)
    if n == 0:
        return RasterKernels(solver.volume, support, POLY6, np.zeros((0, 0), dtype=np.bool_))
    # the lattice window of every support, one node more each side; it may pass the edges
    reach = float(support.max())
    c_lo = int(np.floor((solver.x.min() - reach - ta.x0) / ta.dx)) - 1
    c_hi = int(np.ceil((solver.x.max() + reach - ta.x0) / ta.dx)) + 2
    r_lo = int(np.floor((solver.y.min() - reach - ta.y0) / ta.dx)) - 1
    r_hi = int(np.ceil((solver.y.max() + reach - ta.y0) / ta.dx)) + 2
    cover = np.zeros((r_hi - r_lo, c_hi - c_lo), dtype=np.bool_)
    column_cover(solver.x, solver.y, radius, ta.x0, ta.y0, ta.dx, r_lo, c_lo, cover)
    # a node whose four neighbours are covered lies inside the flow, in a gap of the particles'
    # disorder (two nodes in the twelve Huppert snapshots at 4 m particles): covered too
    inner = cover[1:-1, 1:-1]
    inner |= cover[:-2, 1:-1] & cover[2:, 1:-1] & cover[1:-1, :-2] & cover[1:-1, 2:]
    # the sea holds no lava: its nodes are not covered, their share goes to the land's
    n_rows, n_cols = ta.closed.shape
    rr, cc = slice(max(r_lo, 0), min(r_hi, n_rows)), slice(max(c_lo, 0), min(c_hi, n_cols))
    cover[rr.start - r_lo : rr.stop - r_lo, cc.start - c_lo : cc.stop - c_lo] &= ~ta.closed[rr, cc]
    norm = covered_normalisation(
        solver.x, solver.y, support, cover, ta.x0, ta.y0, ta.dx, r_lo, c_lo, np.empty(n)
    )
    # a particle whose support holds no covered node has moved over the sea since the step
    # began, and leaves as outflow at the next one: it is off the maps already
    weight = np.divide(solver.volume, norm, out=np.zeros(n), where=norm > 0.0)
    return RasterKernels(weight, support, POLY6, cover, (r_lo, c_lo))


def advance_between_records(solver, t_end, travel, *, tol=0.0, min_cap=0.0, record_by=None):
    """Advance ``solver`` towards ``t_end`` (s) until a record is due; return whether it is.

    A record is due once a particle may have moved ``travel`` (m) since the last one
    (``solver.travelled``, which the caller resets when it records); with ``travel = 0``
    after every step; with ``travel = inf`` never (a caller that records on time); and, with
    ``record_by`` (s), at a state no later than that time. ``tol``, ``min_cap`` and
    ``record_by`` are :meth:`lavahazard.solver.SPHSolver.advance`'s.
    """
    if travel > 0.0:
        on_time = solver.advance(
            t_end, tol=tol, min_cap=min_cap, max_steps=CHUNK_STEPS, max_travel=travel,
            record_by=record_by,
        )  # fmt: skip
        return on_time or solver.travelled >= travel
    solver.advance(t_end, tol=tol, min_cap=min_cap, max_steps=1, record_by=record_by)
    return True


def snapshot_indices(snapshot_times, t):
    """Indices of the ``snapshot_times`` (s, an array) that are ``t`` (s), to ``1e-9 max(1, t)``.

    A plain comparison rather than :func:`numpy.isclose`, a tenth of a millisecond a call, at
    every record.
    """
    return np.flatnonzero(np.abs(snapshot_times - t) <= 1e-9 * max(1.0, t))


_ONE = np.ones(1)
_EVERY_NODE = np.zeros((0, 0), dtype=np.bool_)  # a cover that covers every node


class GridRecorder:
    """Accumulates the raster outputs of one run.

    Parameters
    ----------
    terrain : lavahazard.terrain.TerrainArrays
        The raster (origin, spacing, shape).
    threshold : float
        Thickness (m) at which a node counts as reached.
    snapshot_times : sequence of float
        Times (s) at which to keep the whole thickness field.
    temperature : bool
        Also keep the lava temperature at the nodes (volume-weighted mean of the particles'
        temperatures under the same kernels) and its running maximum.
    reconstruction : {"columns", "kernel"}
        How the particles are drawn on the raster (:func:`raster_kernels`).
    """

    def __init__(self, terrain, threshold=0.1, snapshot_times=(), temperature=False,
                 reconstruction="columns"):  # fmt: skip
        if reconstruction not in RECONSTRUCTIONS:
            raise ValueError(f"reconstruction {reconstruction!r}: must be one of {RECONSTRUCTIONS}")
        self.reconstruction = reconstruction
        self.terrain = terrain
        shape = terrain.elevation.shape
        self.threshold = float(threshold)
        self.thickness = np.zeros(shape)
        self.max_thickness = np.zeros(shape)
        self.arrival_time = np.full(shape, np.nan)
        self.snapshot_times = np.asarray(sorted(snapshot_times), dtype=float)
        self.snapshots = np.zeros((len(self.snapshot_times),) + shape)
        self.n_records = 0
        #: the largest gap (s) between a node's arrival record and the record before it
        self.arrival_resolution = 0.0
        self._last_time = 0.0
        self._last_window = (0, 0, 0, 0)
        self.temperature = np.full(shape, np.nan) if temperature else None
        self.max_temperature = np.full(shape, np.nan) if temperature else None
        self._heat = np.zeros(shape) if temperature else None

    def map_variables(self) -> dict:
        """The rasters recorded so far, by output name (``dataset`` variables on ``(y, x)``).

        ``lava_thickness``, ``max_lava_thickness`` and ``arrival_time``, and with a temperature
        ``lava_temperature`` and ``max_surface_temperature``; the caller adds the terrain, the
        vents and the deposit.
        """
        out = {
            "lava_thickness": self.thickness,
            "max_lava_thickness": self.max_thickness,
            "arrival_time": self.arrival_time,
        }
        if self.temperature is not None:
            out["lava_temperature"] = self.temperature
            out["max_surface_temperature"] = self.max_temperature
        return out

    def kernels(self, solver):
        """The :class:`RasterKernels` of the particles on this raster (:func:`raster_kernels`)."""
        return raster_kernels(solver, self.terrain, self.reconstruction)

    def window(self, solver, support=None):
        """Node window ``(r_lo, r_hi, c_lo, c_hi)`` holding every node a particle reaches.

        A particle reaches the nodes within its kernel's ``support`` (m, per particle; default
        :meth:`kernels`').
        """
        ta = self.terrain
        n_rows, n_cols = ta.elevation.shape
        if solver.n == 0:
            return 0, 0, 0, 0
        if support is None:
            support = self.kernels(solver).support
        reach = float(support.max())
        c_lo = min(max(int(np.floor((solver.x.min() - reach - ta.x0) / ta.dx)), 0), n_cols)
        c_hi = max(min(int(np.ceil((solver.x.max() + reach - ta.x0) / ta.dx)) + 1, n_cols), c_lo)
        r_lo = min(max(int(np.floor((solver.y.min() - reach - ta.y0) / ta.dx)), 0), n_rows)
        r_hi = max(min(int(np.ceil((solver.y.max() + reach - ta.y0) / ta.dx)) + 1, n_rows), r_lo)
        return r_lo, r_hi, c_lo, c_hi

    def interpolate(self, solver, out=None, window=None, kernels=None, values=None):
        """Thickness (m) at the nodes from the solver's particles.

        Each particle adds its kernel to the nodes of its support
        (:func:`~lavahazard.sph.interpolation.scattered_at_nodes`), on every thread with more
        than one; closed (nodata, sea) nodes hold none. Only ``window`` (default:
        :meth:`window`) is written; the caller keeps the rest at zero.
        ``kernels`` is :meth:`kernels`' result (computed if not given); with ``values``, one per
        particle, the thickness-weighted sum of them instead (m times their unit).
        """
        ta = self.terrain
        if out is None:
            out = np.zeros(ta.elevation.shape)
        if solver.n == 0:
            return out
        k = self.kernels(solver) if kernels is None else kernels
        r_lo, r_hi, c_lo, c_hi = self.window(solver, k.support) if window is None else window
        if r_hi > r_lo and c_hi > c_lo:
            out[r_lo:r_hi, c_lo:c_hi] = 0.0
            scatter = (
                scattered_at_nodes if numba.get_num_threads() == 1 else scattered_at_nodes_parallel
            )
            scatter(
                solver.x, solver.y, k.weight, k.support, _ONE if values is None else values,
                _EVERY_NODE if k.cover is None else k.cover, *k.origin, ta.closed,
                ta.x0, ta.y0, ta.dx, r_lo, r_hi, c_lo, c_hi, out, k.shape,
            )  # fmt: skip
        return out

    def record(self, t, solver):
        """Sample the particles at time ``t`` (s) and update the running outputs.

        Work is confined to the window of nodes the particles reach (and the previous
        window, cleared), so a small flow on a large DEM costs little.
        """
        with threads_for(solver.n):
            self._record(t, solver)

    def _record(self, t, solver):
        kernels = self.kernels(solver) if solver.n else None
        win = self.window(solver, None if kernels is None else kernels.support)
        pr_lo, pr_hi, pc_lo, pc_hi = self._last_window
        self.thickness[pr_lo:pr_hi, pc_lo:pc_hi] = 0.0
        self.interpolate(solver, self.thickness, win, kernels)
        self._last_window = win
        r_lo, r_hi, c_lo, c_hi = win
        h = self.thickness[r_lo:r_hi, c_lo:c_hi]
        if self.temperature is not None:
            self._record_temperature(solver, (pr_lo, pr_hi, pc_lo, pc_hi), win, kernels)
        mx = self.max_thickness[r_lo:r_hi, c_lo:c_hi]
        np.maximum(mx, h, out=mx)
        arr = self.arrival_time[r_lo:r_hi, c_lo:c_hi]
        new = (h >= self.threshold) & np.isnan(arr)
        if new.any():
            arr[new] = t
            self.arrival_resolution = max(self.arrival_resolution, t - self._last_time)
        self._last_time = t
        for i in snapshot_indices(self.snapshot_times, t):
            self.snapshots[i] = self.thickness
        self.n_records += 1

    def _record_temperature(self, solver, old, win, kernels):
        self.temperature[old[0] : old[1], old[2] : old[3]] = np.nan
        r_lo, r_hi, c_lo, c_hi = win
        if r_hi <= r_lo or c_hi <= c_lo:
            return
        self.interpolate(solver, self._heat, win, kernels, solver.temperature)
        h = self.thickness[r_lo:r_hi, c_lo:c_hi]
        lava = h > 1e-3 * self.threshold
        t = np.full(h.shape, np.nan)
        t[lava] = self._heat[r_lo:r_hi, c_lo:c_hi][lava] / h[lava]
        self.temperature[r_lo:r_hi, c_lo:c_hi] = t
        mx = self.max_temperature[r_lo:r_hi, c_lo:c_hi]
        np.fmax(mx, t, out=mx)
