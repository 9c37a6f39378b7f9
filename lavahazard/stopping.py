"""Why the lava stopped where it did: a cause at every node it reached, and one for its front.

At the end of a run each node the lava reached (its largest thickness, or its deposit, at
least ``[output] thickness_threshold``) gets the cause that holds most of the lava there
(the variable ``stop_cause``, a CF flag map):

- ``flowing``: lava still moving (faster than :data:`REST_SPEED`): it has not stopped;
- ``solidified``: lava that cooled below its solidus and froze into the terrain (effects
  ``cooling`` and ``solidification``);
- ``yield_strength``: lava held by its yield strength (``bingham``): frozen into the terrain
  while still above the solidus, or at rest with zero mobility;
- ``ponded``: lava at rest without a yield strength: nothing but a flat free surface holds a
  Newtonian lava, so the topography confines it (a lake, a depression);
- ``drained``: lava passed and moved on (below a thousandth of the threshold left);
- ``left_the_grid``: drained or flowing nodes within two raster spacings of the raster's edge
  or of a closed exit (the sea, nodata), when lava flowed out.

Each cause's share of a node is the thickness of the particles of that class there, drawn as
the thickness maps are (``[output] reconstruction``), against the frozen deposit split by what
froze it.

The front is the reached nodes within two raster spacings of the largest distance from the
sources (the vents, or an initial body's centre without vents). Its cause is the most common
node cause there, and the run's attributes say it in words (``front_stop_reason``): the
volume-limited and cooling-limited flows of the literature (Guest et al. 1987; Pinkerton &
Wilson 1994) are told apart by when the front stopped. A front whose last node was reached
after the supply ended stopped because the supply ended (held since then by its mechanism); a
front that stopped while the vents still erupted stopped for its own cause: cooling, its yield
strength, or the topography. A front whose last node was reached within the arrival-time
map's resolution of the end is still advancing, whatever holds its leading lava, as long as
some lava is active.
``front_stop_time_s`` is the front's last arrival time, ``front_runout_m`` its distance from
the sources and ``supply_end_s`` when the last vent stopped (absent while a vent still erupts
at the end).

References
----------
Guest, J. E., Kilburn, C. R. J., Pinkerton, H., & Duncan, A. M. (1987). The evolution of lava
flow-fields: observations of the 1981 and 1983 eruptions of Mount Etna, Sicily. Bull.
Volcanol. 49, 527-540. https://doi.org/10.1007/BF01080447
Pinkerton, H., & Wilson, L. (1994). Factors controlling the lengths of channel-fed lava flows.
Bull. Volcanol. 56, 108-120. https://doi.org/10.1007/BF00304106
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "REST_SPEED",
    "STOP_CAUSES",
    "front_stop",
    "stop_cause_map",
    "supply_end",
]

#: The node causes, by code (``stop_cause``'s ``flag_values`` are their indices).
STOP_CAUSES = (
    "no_lava", "flowing", "solidified", "yield_strength", "ponded", "drained", "left_the_grid",
)  # fmt: skip
NO_LAVA, FLOWING, SOLIDIFIED, YIELD_STRENGTH, PONDED, DRAINED, LEFT_THE_GRID = range(7)

#: Lava slower than this (m s-1) is at rest: 3.6 m an hour, a third of a 10 m raster cell.
REST_SPEED = 1.0e-3

#: The front's nodes: within this many raster spacings of the largest runout.
FRONT_BAND = 2.0

_FRONT_WORDS = {
    FLOWING: "still advancing at the end of the run",
    SOLIDIFIED: "cooling: the front solidified",
    YIELD_STRENGTH: "yield strength: the front is held by it",
    PONDED: "topography: the front is at rest in a flat-surfaced pond",
    DRAINED: "spread thin: the front fell below the thickness threshold",
    LEFT_THE_GRID: "left the grid",
}


def supply_end(vents) -> float:
    """When the last vent stops erupting (s); ``inf`` if one never stops, 0 without vents."""
    end = 0.0
    for v in vents:
        times, rates = np.asarray(v.times, dtype=float), np.asarray(v.rates, dtype=float)
        if math.isinf(times[-1]):
            if rates[0] > 0.0:
                return math.inf
            continue
        positive = np.flatnonzero(rates > 0.0)
        if positive.size == 0:
            continue
        i = int(positive[-1])
        end = max(end, float(times[min(i + 1, times.size - 1)]))
    return end


def stop_cause_map(solver, max_thickness, threshold, draw):
    """The cause (a :data:`STOP_CAUSES` code) of the lava at every node, at the solver's time.

    Parameters
    ----------
    solver : lavahazard.solver.SPHSolver
        The run, prepared at its last time (particle speeds from its last step).
    max_thickness : ndarray of float, shape (n_rows, n_cols)
        The run's largest lava thickness at each node (m).
    threshold : float
        Thickness (m) at which a node counts as reached.
    draw : callable
        ``draw(weights)``: the thickness (m) at the nodes of the particles, each weighted by
        ``weights`` (1 or 0 here), drawn as the thickness maps are
        (:meth:`lavahazard.recording.GridRecorder.interpolate` with ``values``), so that a
        class holds lava at a node exactly where the run's thickness map shows its lava.

    Returns
    -------
    ndarray of int8, shape (n_rows, n_cols)
    """
    ta = solver.terrain
    shape = ta.elevation.shape
    speed = np.hypot(solver.ux, solver.uy) if solver.n else np.zeros(0)
    moving = speed >= REST_SPEED
    held_at_rest = ~moving & bool(solver.effects.bingham and solver.lava.yield_strength > 0.0)
    ponded_at_rest = ~moving & ~held_at_rest
    deposit = solver.deposit if solver.deposit is not None else np.zeros(shape)
    held = solver.held_deposit if solver.held_deposit is not None else np.zeros(shape)

    def drawn(mask):
        return draw(mask.astype(np.float64)) if mask.any() else np.zeros(shape)

    shares = np.stack(
        [
            drawn(moving),
            np.maximum(deposit - held, 0.0),
            held + drawn(held_at_rest),
            drawn(ponded_at_rest),
        ]
    )
    reached = (max_thickness >= threshold) | (deposit >= threshold)
    cause = np.full(shape, NO_LAVA, dtype=np.int8)
    best = np.argmax(shares, axis=0).astype(np.int8) + FLOWING
    present = shares.max(axis=0) >= 1e-3 * threshold
    cause[reached & present] = best[reached & present]
    drained = reached & ~present
    cause[drained] = DRAINED
    if solver.outflow_volume > 0.0:
        passing = (cause == DRAINED) | (cause == FLOWING)
        cause[passing & _near_exit(ta.closed, FRONT_BAND)] = LEFT_THE_GRID
    return cause


def _near_exit(closed, band):
    """Nodes within ``band`` spacings of the raster's edge or of a closed node."""
    exit_ = np.zeros(closed.shape, dtype=bool)
    k = int(math.ceil(band))
    exit_[:k, :] = exit_[-k:, :] = True
    exit_[:, :k] = exit_[:, -k:] = True
    if closed.any():
        grown = closed.copy()
        for _ in range(k):
            g = grown.copy()
            g[1:, :] |= grown[:-1, :]
            g[:-1, :] |= grown[1:, :]
            g[:, 1:] |= grown[:, :-1]
            g[:, :-1] |= grown[:, 1:]
            grown = g
        exit_ |= grown
    return exit_


def front_stop(cause, arrival_time, x, y, sources, supply_end_s, t_end, dx, resolution, active):
    """The front's cause and the attributes that say it (see the module's docstring).

    Parameters
    ----------
    cause : ndarray of int8, shape (n_rows, n_cols)
        :func:`stop_cause_map`.
    arrival_time : ndarray of float, shape (n_rows, n_cols)
        First time (s) each node was reached, NaN where never.
    x, y : ndarray of float, shape (n_cols,), (n_rows,)
        Node coordinates (m).
    sources : ndarray of float, shape (k, 2)
        Where the lava came from (m): the vents, or an initial body's centre.
    supply_end_s : float
        :func:`supply_end` (s).
    t_end : float
        The run's last time (s).
    dx : float
        Raster spacing (m).
    resolution : float
        The arrival-time map's resolution (s): a front whose last node was reached within it
        of ``t_end`` is still advancing, whatever holds its leading lava, while lava is left.
    active : bool
        Whether lava is still active at ``t_end`` (a run that ended early has none).

    Returns
    -------
    dict
        ``front_stop_reason`` (str), ``front_stop_cause`` (a :data:`STOP_CAUSES` name),
        ``front_stop_time_s``, ``front_runout_m`` and, once the supply ended,
        ``supply_end_s``; ``{"front_stop_reason": "no lava reached the threshold"}`` when no
        node was reached.
    """
    attrs = {}
    if supply_end_s <= t_end:
        attrs["supply_end_s"] = float(supply_end_s)
    reached = cause != NO_LAVA
    if not reached.any() or len(sources) == 0:
        attrs["front_stop_reason"] = "no lava reached the threshold"
        return attrs
    xx, yy = np.meshgrid(x, y)
    dist = np.full(cause.shape, np.inf)
    for sx, sy in sources:
        dist = np.minimum(dist, np.hypot(xx - sx, yy - sy))
    runout = float(dist[reached].max())
    front = reached & (dist >= runout - FRONT_BAND * dx)
    codes, counts = np.unique(cause[front], return_counts=True)
    front_cause = int(codes[np.argmax(counts)])
    if np.any(cause[front] == LEFT_THE_GRID):
        front_cause = LEFT_THE_GRID
    # a node reached by its deposit alone has no arrival time: the footprint's last one then
    arrivals = arrival_time[front & np.isfinite(arrival_time)]
    if arrivals.size == 0:
        arrivals = arrival_time[reached & np.isfinite(arrival_time)]
    t_front = float(arrivals.max()) if arrivals.size else float(t_end)
    if active and t_front >= t_end - resolution and front_cause != LEFT_THE_GRID:
        front_cause = FLOWING
    words = _FRONT_WORDS[front_cause]
    if front_cause not in (FLOWING, LEFT_THE_GRID) and supply_end_s <= t_front:
        words = f"supply ended at t = {supply_end_s:.6g} s, before the front stopped ({words})"
    attrs.update(
        front_stop_reason=words,
        front_stop_cause=STOP_CAUSES[front_cause],
        front_stop_time_s=t_front,
        front_runout_m=runout,
    )
    return attrs
