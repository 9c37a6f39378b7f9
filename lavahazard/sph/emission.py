"""Vents in compiled code: effusion-curve integrals and best-candidate particle placement.

An effusion curve is ``Q`` (m3 s-1) at ``times`` (s), piecewise linear, zero before its first
and after its last point; a repeated time is a step in ``Q``, and a last time of ``inf`` is a
constant rate. :class:`lavahazard.vents.Vent` and the compiled explicit loop
(:mod:`lavahazard.sph.explicit`) both integrate it here, so the volume a run erupts is the
same whichever integrator runs it.

New particles go to the best of a few random candidate points in the vent (Mitchell's
best-candidate sampling): the candidate farthest from every existing particle near the
vent and from the particles already placed this step.
"""

import math

import numba as nb
import numpy as np

from .._jit import JIT


@nb.njit(**JIT)
def curve_volume(times, rates, t0, t1):
    """Exact integral (m3) of a piecewise-linear effusion curve from ``t0`` to ``t1`` (s).

    The trapezoid rule on each segment clipped to the interval is exact for it.
    """
    total = 0.0
    for k in range(times.shape[0] - 1):
        ta = times[k]
        tb = times[k + 1]
        a = min(max(ta, t0), t1)
        b = min(max(tb, t0), t1)
        if not (b > a and tb > ta):  # a repeated time (a step in Q) has no length
            continue
        span = tb - ta  # fractions of the segment, not slopes: no overflow for tiny segments
        qa = rates[k] + (rates[k + 1] - rates[k]) * ((a - ta) / span)
        qb = rates[k] + (rates[k + 1] - rates[k]) * ((b - ta) / span)
        total += 0.5 * (qa + qb) * (b - a)
    return total


@nb.njit(**JIT)
def volume_between(times, rates, t0, t1):
    """Erupted volume (m3) between ``t0`` and ``t1`` (s).

    A constant rate ``rates[0]`` from ``times[0]`` on when ``times[-1]`` is inf.
    """
    if math.isinf(times[-1]):
        return rates[0] * (max(t1, times[0]) - max(t0, times[0]))
    return curve_volume(times, rates, t0, t1)


@nb.njit(**JIT)
def time_to_volume(times, rates, t0, volume):
    """Shortest time (s) after ``t0`` (s) in which the curve erupts ``volume`` (m3); inf if never.

    The inverse of :func:`volume_between` in its second time: on the segment where the running
    volume reaches ``volume`` the rate is linear, ``q(s) = q_a + m s``, and the remainder
    ``r = q_a s + m s^2 / 2`` is solved as ``s = 2 r / (q_a + sqrt(q_a^2 + 2 m r))`` (no
    cancellation when ``m`` is small or negative). A curve that starts at zero rate so gives
    the time of its first ``volume``, not the infinite ``volume / Q(t0)``.
    """
    if volume <= 0.0:
        return 0.0
    if math.isinf(times[-1]):
        if rates[0] <= 0.0:
            return np.inf
        return max(times[0] - t0, 0.0) + volume / rates[0]
    acc = 0.0
    for k in range(times.shape[0] - 1):
        ta = times[k]
        tb = times[k + 1]
        if tb <= t0 or not tb > ta:  # before t0, or a step in Q (no length)
            continue
        a = max(ta, t0)
        span = tb - ta
        qa = rates[k] + (rates[k + 1] - rates[k]) * ((a - ta) / span)
        qb = rates[k + 1]
        seg = 0.5 * (qa + qb) * (tb - a)
        if acc + seg >= volume:
            r = volume - acc
            m = (qb - qa) / (tb - a)
            disc = max(qa * qa + 2.0 * m * r, 0.0)
            root = qa + math.sqrt(disc)
            s = 2.0 * r / root if root > 0.0 else tb - a
            return (a - t0) + min(s, tb - a)
        acc += seg
    return np.inf


@nb.njit(**JIT)
def rate_at(times, rates, t):
    """Effusion rate (m3 s-1) at time ``t`` (s)."""
    if t < times[0] or t > times[-1]:
        return 0.0
    if math.isinf(times[-1]):
        return rates[0]
    return np.interp(t, times, rates)


@nb.njit(**JIT)
def erupts_after(times, rates, t):
    """True if the curve still gives some volume after time ``t`` (s)."""
    if math.isinf(times[-1]):
        return rates[0] > 0.0
    return t < times[-1] and volume_between(times, rates, t, times[-1]) > 0.0


@nb.njit(**JIT)
def best_candidate(cand_x, cand_y, px, py, n_points):
    """Index of the candidate farthest from the first ``n_points`` points ``px, py``.

    The first candidate when there are no points.
    """
    if n_points == 0:
        return 0
    best = 0
    best_d2 = -1.0
    for c in range(cand_x.shape[0]):
        d2_min = np.inf
        for p in range(n_points):
            dx = cand_x[c] - px[p]
            dy = cand_y[c] - py[p]
            d2 = dx * dx + dy * dy
            if d2 < d2_min:
                d2_min = d2
        if d2_min > best_d2:
            best_d2 = d2_min
            best = c
    return best


@nb.njit(**JIT)
def emit_particles(
    t0, t1, x, y, vent_times, vent_rates, vent_offsets, vent_geometry, backlog, requested,
    cand_x, cand_y, cand_next, particle_volume, pad,
):  # fmt: skip
    """Positions (m) of the particles the vents owe between ``t0`` and ``t1`` (s).

    Each vent ``k`` (its effusion curve ``vent_offsets[k]:vent_offsets[k + 1]`` of the
    concatenated ``vent_times``, ``vent_rates``; its bounding box a row of ``vent_geometry``)
    adds the volume erupted to its ``backlog`` (and ``requested``) and emits the whole particles
    of ``particle_volume`` due; each goes to the best of the candidates of the next slot of its
    queue (``cand_x``, ``cand_y`` from ``cand_next``; the caller keeps enough there), away from
    the particles ``x, y`` within ``pad`` of the vent and from those placed before it.
    """
    new_x = []
    new_y = []
    for k in range(vent_offsets.shape[0] - 1):
        a, b = vent_offsets[k], vent_offsets[k + 1]
        dv = volume_between(vent_times[a:b], vent_rates[a:b], t0, t1)
        requested[k] += dv
        backlog[k] += dv
        n = int(math.floor(backlog[k] / particle_volume * (1.0 + 1e-12)))
        if n == 0:
            continue
        backlog[k] = max(backlog[k] - n * particle_volume, 0.0)
        x_lo, x_hi = vent_geometry[k, 0], vent_geometry[k, 1]
        y_lo, y_hi = vent_geometry[k, 2], vent_geometry[k, 3]
        near = (x > x_lo - pad) & (x < x_hi + pad) & (y > y_lo - pad) & (y < y_hi + pad)
        m = int(near.sum())
        px = np.empty(m + n)
        py = np.empty(m + n)
        px[:m] = x[near]
        py[:m] = y[near]
        for _ in range(n):
            p = cand_next[k]
            cand_next[k] += 1
            best = best_candidate(cand_x[k, p], cand_y[k, p], px, py, m)
            px[m] = cand_x[k, p, best]
            py[m] = cand_y[k, p, best]
            m += 1
            new_x.append(cand_x[k, p, best])
            new_y.append(cand_y[k, p, best])
    out_x = np.empty(len(new_x))
    out_y = np.empty(len(new_y))
    for i in range(len(new_x)):
        out_x[i] = new_x[i]
        out_y[i] = new_y[i]
    return out_x, out_y
