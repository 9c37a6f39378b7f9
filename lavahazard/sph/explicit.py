"""The explicit integrators (Euler, Heun) as one compiled time loop.

:func:`advance` runs whole steps of the SPH solver until a time, without returning to
Python between them: each step removes the particles that left the raster or reached a
closed node, rebuilds the cell list, sums the heights, takes the free-surface gradient and
the rheology's mobility, chooses ``dt = min(C_adv l/(3|u|), C_diff l^2/D)``, applies the
scene's effects (heat loss, heat exchange, freezing into the terrain), moves the particles
(Euler, or Heun's predictor-corrector) and emits the particles the vents owe. Python is
entered once for many steps, so a small scene pays for its kernels' work only: a step of about
80 particles costs 43 us, seven times less than the same kernels called from Python one by one
(``benchmarks/bench_ten_days.py``, docs/performance.md).

Effects are chosen in Python and frozen into the compiled code: an effect's inputs are
``None`` when the scene does not ask for it, and Numba removes the branches that test
them before it compiles, so the kernels of an effect that is off are neither compiled nor
run (``tests/test_effects.py``).

The loop stops early (with a status, the state consistent at a step boundary) when a
vent's queue of candidate points (:class:`lavahazard.vents.VentEmitter`) cannot cover the
next step, when nothing is left to move, or on a solver failure, which Python reports
(:class:`lavahazard.errors.SolverError`).
"""

import math

import numba as nb
import numpy as np

from .._jit import JIT
from ..physics.thermal import cool
from ..physics.viscosity import viscosity_at_temperature, yield_strength_at_temperature
from .conduction import conduct_steps
from .density import column_thickness
from .deposition import deposit_particles, freeze_into_terrain
from .emission import emit_particles, erupts_after, time_to_volume, volume_between
from .motion import (
    inertial_velocity,
    reduced_reynolds,
    smooth_velocity,
    step_limits,
    surface_gradient,
)
from .neighbours import cell_list_arrays
from .terrain_sampling import outside_mask, sample_terrain

# Status of :func:`advance` (``status`` of its result).
REACHED = 0  #: ``t_end`` reached
STEP_LIMIT = 1  #: ``max_steps`` steps taken
STOPPED = 2  #: no lava left to move (none, or all at rest) and no vent erupting
NEED_CANDIDATES = 3  #: a vent's candidate queue cannot cover the next step (``info[0:2]``)
TRAVELLED = 4  #: the lava may have moved ``max_travel`` since the travel counter was reset
NON_FINITE = -1  #: a velocity or push is not finite (``info``: n, particle, x, y, thickness)
DT_COLLAPSE = -2  #: the step fell below its floor (``info`` says where)
RUNAWAY = -3  #: a speed beyond any physical bound (``info``: speed, bound, x, y, thickness)

#: A particle faster than this many times the inviscid bound of the scene (the dam-break speed
#: ``2 sqrt(g h)`` of the thickest column plus the free fall ``sqrt(2 g relief)`` through the
#: raster's relief) is a solver failure, not a flow. Four orders of magnitude: the lubrication
#: law's own excesses stay below it (a 1 Pa s dam break reaches 3e3 times the bound at its wall,
#: which the lubrication advisory reports), a numerical blow-up passes it within a few steps.
RUNAWAY_FACTOR = 1.0e4

# Indices of the integer counters ``ic`` and the float counters ``fc`` of :func:`advance`.
IC_STEPS, IC_PARTICLE_STEPS, IC_ADVECTIVE, IC_DIFFUSIVE, IC_CAPPED, IC_FROZEN = range(6)
(
    FC_DT_MIN, FC_DT_MAX, FC_DT_LAST, FC_EMITTED, FC_OUTFLOW, FC_SOLIDIFIED,
    FC_RE_MAX, FC_RE_T, FC_RE_X, FC_RE_Y, FC_RE_H, FC_RE_SPEED, FC_RE_SHARE_TIME, FC_TRAVEL,
) = range(14)  # fmt: skip
N_INT_COUNTERS = 6
N_FLOAT_COUNTERS = 14

# Entries of the numerics array ``nm`` of :func:`advance`.
(
    NM_C_ADV, NM_C_DIFF, NM_WAVE_FACTOR, NM_MAX_DT, NM_DT_FLOOR, NM_MIN_SEPARATION,
    NM_REFERENCE_AREA, NM_VISCOSITY_SMOOTHING, NM_ETA, NM_L_MIN, NM_L_MAX, NM_CELL_MARGIN,
    NM_CELL_FRACTION, NM_REYNOLDS, NM_VARIABLE_SMOOTHING, NM_RELIEF,
) = range(16)  # fmt: skip
N_NUMERICS = 16

# Entries of the cooling array: rho, c_p, T_ambient, emissivity, h_c, k_g/d_g, T_solidus.
CO_DENSITY, CO_HEAT_CAPACITY, CO_AMBIENT, CO_EMISSIVITY, CO_CONVECTIVE, CO_GROUND, CO_SOLIDUS = (
    range(7)
)


@nb.njit(**JIT)
def _rheology(temperature, mu0, tau0, viscosity_law, yield_law):
    """Viscosity and yield strength: one value each, or per particle from its temperature."""
    if viscosity_law is None:
        return mu0, tau0
    n = temperature.shape[0]
    mu = viscosity_at_temperature(
        temperature, int(viscosity_law[0]), viscosity_law[1], viscosity_law[2], viscosity_law[3],
        viscosity_law[4], viscosity_law[5], viscosity_law[6], np.empty(n),
    )  # fmt: skip
    if yield_law is None:
        return mu, tau0
    tau = yield_strength_at_temperature(
        temperature, yield_law[0], yield_law[1], yield_law[2], yield_law[3], np.empty(n)
    )
    return mu, tau


@nb.njit(**JIT)
def _surface(
    x, y, volume, thickness, smoothing, temperature, cells,
    elevation, grad_x, grad_y, tx0, ty0, tdx,
    well_balanced, correct, adjoint, rheology, density, gravity, mu0, tau0,
    viscosity_law, yield_law, nm,
):  # fmt: skip
    """Free-surface gradient, mobility and separation push at the particles (cells current)."""
    n = x.shape[0]
    order, cell_start, x_min, y_min, cell_size, n_cx, n_cy = cells
    tz, tgx, tgy = sample_terrain(
        x, y, elevation, grad_x, grad_y, tx0, ty0, tdx, np.empty(n), np.empty(n), np.empty(n)
    )
    gx, gy, mob = np.empty(n), np.empty(n), np.empty(n)
    px, py = np.empty(n), np.empty(n)
    mu, tau = _rheology(temperature, mu0, tau0, viscosity_law, yield_law)
    surface_gradient(
        x, y, volume, thickness, smoothing, tz, tgx, tgy,
        cell_start, x_min, y_min, cell_size, n_cx, n_cy,
        well_balanced, correct, adjoint, gx, gy,
        rheology, density, gravity, mu, tau, mob,
        nm[NM_MIN_SEPARATION], nm[NM_REFERENCE_AREA], px, py,
    )  # fmt: skip
    return gx, gy, mob, px, py


@nb.njit(**JIT)
def _lubrication(
    x, y, volume, thickness, smoothing, temperature, cells,
    elevation, grad_x, grad_y, tx0, ty0, tdx,
    well_balanced, correct, adjoint, rheology, density, gravity, mu0, tau0,
    viscosity_law, yield_law, nm,
):  # fmt: skip
    """Lubrication velocity ``-M grad S`` (optionally smoothed), gradient, mobility and push."""
    gx, gy, mob, px, py = _surface(
        x, y, volume, thickness, smoothing, temperature, cells,
        elevation, grad_x, grad_y, tx0, ty0, tdx, well_balanced, correct, adjoint,
        rheology, density, gravity, mu0, tau0, viscosity_law, yield_law, nm,
    )  # fmt: skip
    vx = -mob * gx
    vy = -mob * gy
    if nm[NM_VISCOSITY_SMOOTHING] > 0.0:
        n = x.shape[0]
        _, cell_start, x_min, y_min, cell_size, n_cx, n_cy = cells
        vx, vy = smooth_velocity(
            x, y, volume, thickness, smoothing, vx, vy,
            cell_start, x_min, y_min, cell_size, n_cx, n_cy,
            nm[NM_VISCOSITY_SMOOTHING], np.empty(n), np.empty(n),
        )  # fmt: skip
    return vx, vy, gx, gy, mob, px, py


@nb.njit(**JIT)
def _prepare(
    x, y, volume, thickness, smoothing, ux, uy, temperature, born, closed, tx0, ty0, tdx, fc,
    nm, adapt,
):  # fmt: skip
    """Remove the particles off the raster, rebuild the cells, sum the heights.

    The particle arrays come back in cell order; ``adapt`` lets the smoothing lengths follow
    the new heights (each may grow by the cell margin of the largest).
    """
    temp = temperature
    bn = born
    n = x.shape[0]
    out = outside_mask(x, y, closed, tx0, ty0, tdx, np.empty(n, dtype=np.bool_))
    if out.any():
        fc[FC_OUTFLOW] += volume[out].sum()
        keep = ~out
        x, y, volume, thickness = x[keep], y[keep], volume[keep], thickness[keep]
        smoothing, ux, uy = smoothing[keep], ux[keep], uy[keep]
        if temperature is not None:
            temp = temp[keep]
        if born is not None:
            bn = bn[keep]
    n = x.shape[0]
    l_top = smoothing.max() if n else 0.0
    cell_size = nm[NM_CELL_FRACTION] * l_top
    order, cell_start, x_min, y_min, n_cx, n_cy = cell_list_arrays(x, y, cell_size)
    x, y, volume, thickness = x[order], y[order], volume[order], thickness[order]
    smoothing, ux, uy = smoothing[order], ux[order], uy[order]
    if temperature is not None:
        temp = temp[order]
    if born is not None:
        bn = bn[order]
    cells = (order, cell_start, x_min, y_min, cell_size, n_cx, n_cy)
    if n:
        if adapt:
            column_thickness(
                x, y, volume, smoothing, cell_start, x_min, y_min, cell_size, n_cx, n_cy,
                thickness, nm[NM_VARIABLE_SMOOTHING] > 0.0, nm[NM_ETA], nm[NM_L_MIN],
                min(nm[NM_L_MAX], (1.0 + nm[NM_CELL_MARGIN]) * l_top),
            )  # fmt: skip
        else:
            column_thickness(
                x, y, volume, smoothing, cell_start, x_min, y_min, cell_size, n_cx, n_cy,
                thickness,
            )  # fmt: skip
    return x, y, volume, thickness, smoothing, ux, uy, temp, bn, cells


@nb.njit(**JIT)
def _first_non_finite(ax, ay, bx, by):
    """Index of the first particle with a non-finite entry in any of four arrays, or -1."""
    for i in range(ax.shape[0]):
        if not (
            math.isfinite(ax[i]) and math.isfinite(ay[i])
            and math.isfinite(bx[i]) and math.isfinite(by[i])
        ):  # fmt: skip
            return i
    return -1


@nb.njit(**JIT)
def _where(info, n, i, x, y, thickness):
    """``info`` of a NON_FINITE stop: particles, the particle, its position and thickness."""
    info[0] = n
    info[1] = i
    info[2] = x[i]
    info[3] = y[i]
    info[4] = thickness[i]


@nb.njit(**JIT)
def emission_step(vent_times, vent_rates, vent_offsets, t, volume):
    """Longest step (s) from ``t`` (s) in which no vent erupts more than ``volume`` (m3)."""
    dt = np.inf
    for k in range(vent_offsets.shape[0] - 1):
        a, b = vent_offsets[k], vent_offsets[k + 1]
        dt = min(dt, time_to_volume(vent_times[a:b], vent_rates[a:b], t, volume))
    return dt


@nb.njit(**JIT)
def vents_active(vent_times, vent_rates, vent_offsets, t):
    """True while some vent still has volume to give after ``t`` (s)."""
    for k in range(vent_offsets.shape[0] - 1):
        a, b = vent_offsets[k], vent_offsets[k + 1]
        if erupts_after(vent_times[a:b], vent_rates[a:b], t):
            return True
    return False


@nb.njit(**JIT)
def _candidates_short(
    t, dt_bound, vent_times, vent_rates, vent_offsets, backlog, cand_next, cand_filled,
    particle_volume, info,
):  # fmt: skip
    """True (and the vent and the particles it needs in ``info``) if a queue is too short."""
    for k in range(vent_offsets.shape[0] - 1):
        a, b = vent_offsets[k], vent_offsets[k + 1]
        dv = volume_between(vent_times[a:b], vent_rates[a:b], t, t + dt_bound)
        due = int(math.floor((backlog[k] + dv) / particle_volume * (1.0 + 1e-12)))
        if due > cand_filled[k] - cand_next[k]:
            info[0] = k
            info[1] = due
            return True
    return False


@nb.njit(**JIT)
def advance(
    x, y, volume, thickness, smoothing, ux, uy, temperature, born,
    cell_start, x_min, y_min, cell_size, n_cx, n_cy, at_rest,
    elevation, grad_x, grad_y, closed, deposit, held_deposit, tx0, ty0, tdx, scheme,
    vent_times, vent_rates, vent_offsets, vent_geometry, backlog, requested,
    cand_x, cand_y, cand_next, cand_filled,
    particle_volume, emit_pad, h_ref, l0, eruption_temperature,
    nm, well_balanced, correct, adjoint, heun,
    rheology, density, gravity, mu0, tau0,
    viscosity_law, yield_law, cooling, crust, heat_kappa, inertia,
    t, t_end, tol, min_cap, max_steps, max_travel, ic, fc, info,
):  # fmt: skip
    """Explicit steps from ``t`` until ``t_end`` (s), ``max_steps`` of them at most.

    The particle arrays must be in the cell order of a prepared state (heights current); they
    come back the same way. ``elevation``, ``grad_x``, ``grad_y``, ``deposit``, the vents'
    ``backlog``/``requested``, the queues' ``cand_next`` and the counters ``ic``/``fc`` are
    updated in place.

    Parameters
    ----------
    x, y, volume, thickness, smoothing, ux, uy : ndarray of float, shape (n,)
        The particles (m, m, m3, m, m, m s-1, m s-1).
    cell_start, x_min, y_min, cell_size, n_cx, n_cy
        Their cell list (:class:`lavahazard.sph.neighbours.CellList`).
    at_rest : bool
        Whether all the lava was at rest after the last step.
    temperature : ndarray of float, shape (n,), or None
        Temperatures (K) with ``cooling``; None switches every heat law out.
    born : ndarray of float, shape (n,), or None
        With ``crust``: when each particle left its vent (s), the age of its surface.
    elevation, grad_x, grad_y : ndarray of float, shape (n_rows, n_cols)
        Terrain (m) and its gradient (1) at nodes; ``closed`` (bool) the nodata nodes.
    deposit : ndarray of float, shape (n_rows, n_cols), or None
        Solidified lava (m) with ``solidification``.
    held_deposit : ndarray of float, shape (n_rows, n_cols), or None
        With ``solidification`` and ``bingham``: the part of ``deposit`` (m) frozen because its
        yield strength held it (mobility zero) while above the solidus
        (:mod:`lavahazard.stopping`).
    tx0, ty0, tdx : float
        Raster origin and spacing (m); ``scheme`` its gradient's mode
        (:data:`lavahazard.sph.terrain_sampling.GRADIENT_SCHEMES`).
    vent_times, vent_rates, vent_offsets
        The vents' effusion curves, concatenated; vent ``k`` is ``offsets[k]:offsets[k+1]``.
    vent_geometry : ndarray of float, shape (k, 4)
        Each vent's bounding box ``x_lo, x_hi, y_lo, y_hi`` (m).
    backlog, requested : ndarray of float, shape (k,)
        What each vent owes and has erupted (m3).
    cand_x, cand_y, cand_next, cand_filled
        The vents' candidate queues (:class:`lavahazard.vents.VentEmitter`).
    particle_volume, emit_pad, h_ref, l0, eruption_temperature : float
        New particles: volume (m3), the reach (m) around a vent of the particles they keep
        away from, initial thickness and smoothing length (m), temperature (K).
    nm : ndarray of float, shape (N_NUMERICS,)
        Numerics (the ``NM_*`` entries; ``NM_VARIABLE_SMOOTHING`` 1 or 0).
    well_balanced, correct, adjoint, heun : bool
        Surface gradient options (:func:`lavahazard.sph.motion.surface_gradient`), Heun's
        predictor-corrector instead of Euler.
    rheology, density, gravity, mu0, tau0
        Rheology mode, lava density (kg m-3), gravity (m s-2), viscosity and yield strength
        (Pa s, Pa; one-element arrays).
    viscosity_law : ndarray of float, shape (7,), or None
        With ``temperature_viscosity``: law, ``mu_v``, ``T_v``, ``b``, VFT ``A``, ``B``, ``C``.
    yield_law : ndarray of float, shape (4,), or None
        With ``temperature_viscosity`` and ``bingham``: ``tau_0``, ``T_v``, ``B_y``, ``C_y``.
    cooling : ndarray of float, shape (7,)
        Heat-loss constants (the ``CO_*`` entries); read only with a temperature.
    crust : ndarray of float, shape (2,), or None
        With ``crust``: the crust cover's ``f_c`` and ``a`` (s m-1)
        (:mod:`lavahazard.physics.crust`).
    heat_kappa : float or None
        Thermal diffusivity (m2 s-1) with ``heat_diffusion``.
    inertia : float or None
        Anything but None switches the ``inertia`` effect on.
    t, t_end, tol, min_cap : float
        Start, end (s), the tolerance within which ``t_end`` counts as reached, and the
        shortest step the end may cap (s).
    max_steps : int
    max_travel : float
        The loop stops (status :data:`TRAVELLED`) after the step at which the travel counter
        ``fc[FC_TRAVEL]`` reaches this (m). Each step adds its largest particle displacement
        (``dt |u|`` and the separation push), so the counter bounds how far any particle has
        moved since the caller reset it.
    ic, fc : ndarray
        Counters (``IC_*``, ``FC_*``).
    info : ndarray of float, shape (8,)
        Written on an early stop: the queue that ran short, or where the solver failed.

    Returns
    -------
    tuple
        ``x, y, volume, thickness, smoothing, ux, uy, temperature, born, cells, t, status,
        at_rest``
        with ``cells = (order, cell_start, x_min, y_min, cell_size, n_cx, n_cy)``.
    """
    cells = (np.arange(x.shape[0]), cell_start, x_min, y_min, cell_size, n_cx, n_cy)
    temp = temperature
    bn = born
    status = REACHED
    taken = 0
    while t < t_end - tol:
        if taken >= max_steps:
            status = STEP_LIMIT
            break
        cap = max(t_end - t, min_cap)
        cap_e = min(cap, emission_step(vent_times, vent_rates, vent_offsets, t, particle_volume))
        if _candidates_short(
            t, cap_e, vent_times, vent_rates, vent_offsets, backlog, cand_next, cand_filled,
            particle_volume, info,
        ):  # fmt: skip
            status = NEED_CANDIDATES
            break
        dt = cap_e
        n = x.shape[0]
        if n:
            vx, vy, gx, gy, mob, px, py = _lubrication(
                x, y, volume, thickness, smoothing, temp, cells,
                elevation, grad_x, grad_y, tx0, ty0, tdx, well_balanced, correct, adjoint,
                rheology, density, gravity, mu0, tau0, viscosity_law, yield_law, nm,
            )  # fmt: skip
            i_bad = _first_non_finite(vx, vy, px, py)
            if i_bad >= 0:
                status = NON_FINITE
                _where(info, n, i_bad, x, y, thickness)
                break
            speed2 = vx * vx + vy * vy
            i_fast = int(np.argmax(speed2))
            inviscid = 2.0 * math.sqrt(gravity * thickness.max())
            bound = RUNAWAY_FACTOR * (inviscid + math.sqrt(2.0 * gravity * nm[NM_RELIEF]))
            if speed2[i_fast] > bound * bound:
                status = RUNAWAY
                info[0] = math.sqrt(speed2[i_fast])
                info[1] = bound
                info[2] = x[i_fast]
                info[3] = y[i_fast]
                info[4] = thickness[i_fast]
                break
            # the step: the advective and diffusive limits, the vents' and the caller's caps
            wave = 0.0
            sx, sy = vx, vy
            if inertia is not None:
                wave = gravity
                sx = np.maximum(np.abs(vx), np.abs(ux))
                sy = np.maximum(np.abs(vy), np.abs(uy))
            adv, dif, i_adv, i_dif = step_limits(
                smoothing, thickness, sx, sy, mob, wave, nm[NM_WAVE_FACTOR]
            )
            dt_adv = nm[NM_C_ADV] * adv
            dt_dif = nm[NM_C_DIFF] * dif
            dt = min(dt_adv, dt_dif)
            if dt < nm[NM_DT_FLOOR] and dt < cap_e:
                i = i_dif if dt_dif <= dt_adv else i_adv
                status = DT_COLLAPSE
                info[0] = dt
                info[1] = 1.0 if dt_dif <= dt_adv else 0.0
                info[2] = x[i]
                info[3] = y[i]
                info[4] = thickness[i]
                info[5] = math.sqrt(sx[i] * sx[i] + sy[i] * sy[i])
                break
            dt_cap = min(cap_e, nm[NM_MAX_DT])
            if not math.isfinite(dt):
                dt = dt_cap
            if dt >= dt_cap:
                dt = dt_cap
                ic[IC_CAPPED] += 1
            elif dt_dif <= dt_adv:
                ic[IC_DIFFUSIVE] += 1
            else:
                ic[IC_ADVECTIVE] += 1
            if inertia is None:
                # the lubrication law's range (the advisory of the solver)
                re, i, share = reduced_reynolds(
                    vx, vy, mob, smoothing, volume, gravity, nm[NM_REYNOLDS]
                )
                if i >= 0 and re > fc[FC_RE_MAX]:
                    fc[FC_RE_MAX] = re
                    fc[FC_RE_T] = t
                    fc[FC_RE_X] = x[i]
                    fc[FC_RE_Y] = y[i]
                    fc[FC_RE_H] = thickness[i]
                    fc[FC_RE_SPEED] = math.sqrt(vx[i] * vx[i] + vy[i] * vy[i])
                fc[FC_RE_SHARE_TIME] += share * dt
            else:
                vx, vy = inertial_velocity(gx, gy, mob, ux, uy, dt, gravity, np.empty(n),
                                           np.empty(n))  # fmt: skip
            at_rest = rheology == 1 and not np.any(mob > 0.0)
            if temperature is not None:
                if heat_kappa is not None:
                    _, cell_start, x_min, y_min, cell_size, n_cx, n_cy = cells
                    temp = conduct_steps(
                        x, y, volume, thickness, smoothing, temp,
                        cell_start, x_min, y_min, cell_size, n_cx, n_cy, dt, heat_kappa,
                    )  # fmt: skip
                if crust is None:
                    cool(
                        thickness, temp, dt, cooling[CO_DENSITY], cooling[CO_HEAT_CAPACITY],
                        cooling[CO_AMBIENT], cooling[CO_EMISSIVITY], cooling[CO_CONVECTIVE],
                        cooling[CO_GROUND], temp,
                    )  # fmt: skip
                else:
                    cool(
                        thickness, temp, dt, cooling[CO_DENSITY], cooling[CO_HEAT_CAPACITY],
                        cooling[CO_AMBIENT], cooling[CO_EMISSIVITY], cooling[CO_CONVECTIVE],
                        cooling[CO_GROUND], temp, t - bn, np.sqrt(vx * vx + vy * vy), crust,
                    )  # fmt: skip
            if deposit is not None:
                frozen = np.zeros(n, dtype=np.bool_)
                if temperature is not None:
                    frozen |= temp < cooling[CO_SOLIDUS]
                if rheology == 1:
                    frozen |= mob <= 0.0
                if frozen.any():
                    freeze_into_terrain(
                        x[frozen], y[frozen], volume[frozen], smoothing[frozen],
                        elevation, grad_x, grad_y, closed, deposit, tx0, ty0, tdx, scheme,
                    )  # fmt: skip
                    fc[FC_SOLIDIFIED] += volume[frozen].sum()
                    ic[IC_FROZEN] += int(frozen.sum())
                    if held_deposit is not None:
                        # the same spreading as the deposit's, for the particles the yield
                        # strength stopped before they cooled to the solidus
                        held = frozen & (mob <= 0.0)
                        if temperature is not None:
                            held &= temp >= cooling[CO_SOLIDUS]
                        if held.any():
                            deposit_particles(
                                x[held], y[held], volume[held], smoothing[held], closed,
                                tx0, ty0, tdx, held_deposit,
                            )  # fmt: skip
                    keep = ~frozen
                    x, y, volume, thickness = x[keep], y[keep], volume[keep], thickness[keep]
                    smoothing, ux, uy = smoothing[keep], ux[keep], uy[keep]
                    vx, vy, mob, px, py = vx[keep], vy[keep], mob[keep], px[keep], py[keep]
                    if temperature is not None:
                        temp = temp[keep]
                    if born is not None:
                        bn = bn[keep]
                    n = x.shape[0]
            ic[IC_STEPS] += 1
            ic[IC_PARTICLE_STEPS] += n
            fc[FC_DT_MIN] = min(fc[FC_DT_MIN], dt)
            fc[FC_DT_MAX] = max(fc[FC_DT_MAX], dt)
            fc[FC_DT_LAST] = dt
            if n and heun and inertia is None:
                x0, y0, u0x, u0y = x, y, vx, vy
                x = x0 + dt * u0x
                y = y0 + dt * u0y
                # heights at the predicted positions, the smoothing lengths kept
                l_top = smoothing.max()
                cs = nm[NM_CELL_FRACTION] * l_top
                order, cell_start, x_min, y_min, n_cx, n_cy = cell_list_arrays(x, y, cs)
                x, y, volume, thickness = x[order], y[order], volume[order], thickness[order]
                smoothing = smoothing[order]
                x0, y0, u0x, u0y = x0[order], y0[order], u0x[order], u0y[order]
                px, py = px[order], py[order]
                if temperature is not None:
                    temp = temp[order]
                if born is not None:
                    bn = bn[order]
                cells = (order, cell_start, x_min, y_min, cs, n_cx, n_cy)
                column_thickness(
                    x, y, volume, smoothing, cell_start, x_min, y_min, cs, n_cx, n_cy, thickness
                )
                u1x, u1y, _, _, _, _, _ = _lubrication(
                    x, y, volume, thickness, smoothing, temp, cells,
                    elevation, grad_x, grad_y, tx0, ty0, tdx, well_balanced, correct, adjoint,
                    rheology, density, gravity, mu0, tau0, viscosity_law, yield_law, nm,
                )  # fmt: skip
                i_bad = _first_non_finite(u1x, u1y, u1x, u1y)
                if i_bad >= 0:  # the run ends with an error: the state is not handed on
                    status = NON_FINITE
                    _where(info, n, i_bad, x0, y0, thickness)
                    break
                ux = 0.5 * (u0x + u1x)
                uy = 0.5 * (u0y + u1y)
                x = x0 + dt * ux
                y = y0 + dt * uy
            elif n:
                ux, uy = vx, vy
                x = x + dt * vx
                y = y + dt * vy
            if n:
                fc[FC_TRAVEL] += dt * math.sqrt(np.max(ux * ux + uy * uy))
            if nm[NM_MIN_SEPARATION] > 0.0 and n:
                x = x + px
                y = y + py
                fc[FC_TRAVEL] += math.sqrt(np.max(px * px + py * py))
        else:
            ic[IC_STEPS] += 1
        ex, ey = emit_particles(
            t, t + dt, x, y, vent_times, vent_rates, vent_offsets, vent_geometry, backlog,
            requested, cand_x, cand_y, cand_next, particle_volume, emit_pad,
        )  # fmt: skip
        k = ex.shape[0]
        if k:
            x = np.concatenate((x, ex))
            y = np.concatenate((y, ey))
            volume = np.concatenate((volume, np.full(k, particle_volume)))
            thickness = np.concatenate((thickness, np.full(k, h_ref)))
            smoothing = np.concatenate((smoothing, np.full(k, l0)))
            ux = np.concatenate((ux, np.zeros(k)))
            uy = np.concatenate((uy, np.zeros(k)))
            if temperature is not None:
                temp = np.concatenate((temp, np.full(k, eruption_temperature)))
            if born is not None:
                bn = np.concatenate((bn, np.full(k, t + dt)))
            fc[FC_EMITTED] += k * particle_volume
            at_rest = False
        t += dt
        taken += 1
        x, y, volume, thickness, smoothing, ux, uy, temp, bn, cells = _prepare(
            x, y, volume, thickness, smoothing, ux, uy, temp, bn, closed, tx0, ty0, tdx,
            fc, nm, True,
        )  # fmt: skip
        if (x.shape[0] == 0 or at_rest) and not vents_active(
            vent_times, vent_rates, vent_offsets, t
        ):
            status = STOPPED
            break
        if fc[FC_TRAVEL] >= max_travel:
            status = TRAVELLED
            break
    return x, y, volume, thickness, smoothing, ux, uy, temp, bn, cells, t, status, at_rest
