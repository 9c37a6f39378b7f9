"""The implicit integrator's step: the lava's heights solved on a background grid.

One :class:`GridStep` per solver runs every implicit step (``[numerics] integrator =
"implicit"``). Each step spreads the particles over square cells one particle spacing wide,
advances the lubrication equation there with the vents' supply (the Newton step,
:func:`lavahazard.lubrication_grid.advance`, or the Picard step,
:func:`lavahazard.lubrication_grid.advance_picard`, by ``[numerics] implicit_step``), and moves
the particles along the mass-preserving map that the faces' volumes define
(:func:`lavahazard.lubrication_grid.transport`). :meth:`GridStep.step` reads the solver's state
and returns what the step produced (:class:`GridStepResult`); the solver applies it (heat,
freezing, the moves, the new particles). The step keeps only its controller's memory: the
next trial step and the window's margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import SolverError
from .lubrication_grid import ERROR_SMOOTHING_PASSES
from .sph.motion import separation_pushes
from .sph.neighbours import build_cell_list
from .sph.terrain_sampling import outside_mask, sample_elevation

__all__ = ["GridStep", "GridStepResult"]

# The first trial step in explicit diffusive limits, the most a step may grow over the last,
# the fewest cells of window around the lava, the share of the largest height that counts as
# lava reaching the window's edge, and the points (with a fixed seed) that spread a vent's
# supply over its area.
GRID_FIRST_STEP = 10.0
GRID_MAX_GROWTH = 3.0
GRID_MIN_MARGIN = 4
# Rings of dry cells around the lava that a Picard step's window fills with the mobility of
# the lava beside them: its predictor wets one ring, its corrector's mobilities reach no
# farther (a dry cell's mobility times its zero height is zero); one more for safety.
PICARD_FILL_RINGS = 2
# The Picard step's window (GridStep.step) need not grow with the particles' moves, as the
# Newton step's does: a front advances one cell per solve whatever the step, so the lava ends
# within the particles' kernels' reach plus PICARD_FILL_RINGS, and the particles with it. The
# window also holds their kernels at the step's end (the thickness and velocity gathered there
# are normalised over the window's cells) and the error filter's spread of the change, and
# this many outermost rings beyond, which hold no lava.
PICARD_EDGE_RING = 1
GRID_EDGE_FRACTION = 1e-6
GRID_SUPPLY_POINTS = 256
GRID_SUPPLY_SEED = 0
GRID_NEWTON_ACCEPT = 1.0e3  # a stage is converged at this many times solver_tolerance
# Share of a cell's larger height below which the Picard step's transport does not let the
# height fall in the map's velocity (lavahazard.lubrication_grid.transport): with velocities
# frozen over a long step a cell can drain almost completely, and the speed of a point in an
# emptied cell diverges.
GRID_DRAINED_FLOOR = 0.1
# Share of a particle's SPH thickness below which the grid's thickness under it at a step's
# end counts as none: the particle's heat and push then see its SPH thickness.
GRID_THIN_FRACTION = 1e-6
# The most a Picard step's particle moves against the grid's map, as a multiple of it: its own
# mobility coefficient over its cells' (GridStep._own_mobility). Twelve hours of the ten-day
# scene, two seeds, footprint Jaccard against explicit Euler: 0.861 / 0.846 with this bound,
# 0.857 / 0.837 unbounded, 0.815 / 0.838 at 1 (no particle faster than its cells).
GRID_OWN_MOBILITY_MAX = 2.0


@dataclass
class GridStepResult:
    """What one grid step produced, for the solver to apply.

    Attributes
    ----------
    ux, uy : ndarray of float, shape (n,)
        The step's mean velocity of each particle, its displacement over ``dt`` (m s-1).
    mob : ndarray of float, shape (n,)
        The particles' mobility at the step's start (m s-1).
    dt : float
        The step taken (s).
    gradient : tuple of ndarray
        The surface gradient that moves the particles by ``u = -mob grad S`` (1), for the
        ``inertia`` effect.
    thickness : ndarray of float, shape (n,)
        The grid's thickness under each particle at the step's end (m), its SPH thickness where
        the grid holds (almost) none: what the heat laws see.
    flow_velocity : tuple of ndarray
        The grid's lava velocity at each particle's end position (m s-1), on which the
        lubrication law's range is judged.
    push : tuple of ndarray
        The separation push at the end positions (m).
    supply : tuple
        What the solve leaves for the particles the vents emit during the step
        (:meth:`GridStep.new_particles`).
    """

    ux: np.ndarray
    uy: np.ndarray
    mob: np.ndarray
    dt: float
    gradient: tuple
    thickness: np.ndarray
    flow_velocity: tuple
    push: tuple
    supply: tuple


class GridStep:
    """The implicit integrator's step on a background grid, with its step controller.

    Attributes
    ----------
    dt_next : float or None
        The controller's next trial step (s); None before the first step.
    margin : int
        Cells of window around the lava for the next Newton step (a Picard step's window
        follows from its kernels' reach alone, :data:`PICARD_EDGE_RING`).
    """

    def __init__(self):
        self.dt_next = None
        self.margin = GRID_MIN_MARGIN

    def proposed_step(self, s):
        """The length (s) the next step of ``s`` tries first, or None before the first step.

        A rejected try makes the step shorter, never longer.
        """
        return None if self.dt_next is None else _first_try(s, self.dt_next)

    def step(self, s, dt_cap: float) -> GridStepResult:
        """The implicit step with the heights solved on a background grid.

        The particles are deposited on cells one particle spacing wide (each spread over its
        smoothing length), the lubrication equation is advanced there by two-stage L-stable
        SDIRK with the vents' supply (:func:`lavahazard.lubrication_grid.advance`), and the
        particles move along the mass-preserving map that the faces' volumes define
        (:func:`lavahazard.lubrication_grid.transport`). The step is the longest whose local
        error estimate stays below ``implicit_tolerance`` of the volume.

        Parameters
        ----------
        s : lavahazard.solver.SPHSolver
            The state: particles, terrain, vents and settings, prepared at the current
            positions. The step reads it and moves nothing; the solver applies the result.
        dt_cap : float
            The longest step allowed (s).

        Returns
        -------
        GridStepResult
        """
        from .lubrication_grid import (
            LubricationGrid,
            advance,
            advance_picard,
            deposit_kernels,
            fill_dry,
            flow_at,
            transport,
        )

        nm, lava = s.numerics, s.lava
        picard = nm.implicit_step == "picard"
        n = s.n
        terrain = s.terrain_at(s.x, s.y)
        mob = self._mobility(s, terrain)
        if nm.max_dt is not None:
            dt_cap = min(dt_cap, nm.max_dt)
        diff = mob * s.thickness
        explicit = (
            float(np.min(s.smoothing**2 / np.where(diff > 0.0, diff, np.inf))) if n else math.inf
        )
        # the explicit limit the Newton step trusts (below), with the columns at least the
        # reference thickness: a lone thin particle (an empty scene's first, l_max wide) has an
        # explicit limit of most of the run, and the Newton step took the rest of it in one
        # step (constant flux, 4 m: the front 19.3 % ahead at 600 s, 0.12 % behind with this
        # floor; the 1000 m3/s hard case: 12-14 m at the vent against its 11.6 m bound, within
        # it with the floor)
        # (the Picard step trusts no limit: its estimate has no floor)
        trusted = explicit
        if n and not picard:
            floor_h = np.maximum(s.thickness, nm.particle_thickness)
            diff_ref = diff * (floor_h / s.thickness) ** 3
            trusted = float(np.min(s.smoothing**2 / np.where(diff_ref > 0.0, diff_ref, np.inf)))
        first = GRID_FIRST_STEP * explicit if math.isfinite(explicit) else dt_cap
        dt_trial = self.dt_next or first
        dt = min(dt_cap, _first_try(s, dt_trial))
        cell = nm.particle_spacing
        # each particle's mobility coefficient c = M / h^2 (K = c h^3), volume-weighted per cell
        coef_p = mob / s.thickness**2
        default_coef = lava.density * lava.gravity / (3.0 * lava.viscosity)
        # each particle spread over its own smoothing length (at least a cell)
        rad = np.maximum(s.smoothing, cell)
        reach_l = int(math.ceil(float(rad.max(initial=cell)) / cell))
        if picard:  # the particles' kernels at the step's start and end, the estimate's filter
            margin = (
                reach_l + PICARD_FILL_RINGS + max(reach_l, ERROR_SMOOTHING_PASSES)
                + PICARD_EDGE_RING
            )  # fmt: skip
        else:
            margin = max(self.margin, reach_l + GRID_MIN_MARGIN)
        c = s.counters.extra
        rejected = False
        window_margin = None
        for _ in range(40):
            if margin != window_margin:  # a retry with a shorter step keeps the window
                window_margin = margin
                win, sink, bed = self._window(s, cell, margin)
                shape = (win.n_rows, win.n_cols)
                args = (win.x0, win.y0, cell, win.n_rows, win.n_cols)
                weights = np.stack([s.volume / cell**2, s.volume * coef_p, s.volume])
                h0, vc, vv = deposit_kernels(s.x, s.y, rad, weights, *args,
                                             np.zeros((3,) + shape))  # fmt: skip
                wet = vv > 0.0
                # the dry cells' mobility, ring by ring from the lava's: the Newton step wets
                # as many rings as its iterations ask, the Picard step one per solve (its
                # corrector's unknowns reach a ring beyond; the lava's own coefficient beyond)
                rings = PICARD_FILL_RINGS if picard else margin
                coef = fill_dry(vc / np.where(wet, vv, 1.0), wet, default_coef, rings)
            supply = self._vent_supply(s, win, s.t, s.t + dt) / dt
            op = LubricationGrid(win, bed, coef, supply, sink)
            if picard:
                res = advance_picard(op, h0.ravel(), dt)
            else:
                res = advance(op, h0.ravel(), dt, tol=nm.solver_tolerance)
            c["solve_iterations"] = c.get("solve_iterations", 0) + res.iterations
            c["solve_factorisations"] = c.get("solve_factorisations", 0) + res.factorisations
            c["solve_max_residual"] = max(c.get("solve_max_residual", 0.0), res.residual)
            c["backward_euler_steps"] = c.get("backward_euler_steps", 0) + int(res.backward_euler)
            if _reaches_edge(res.h_end, sink) and margin < max(shape):
                margin *= 2  # the lava reached the window's edge: a wider window, same step
                continue
            # a step whose Newton iteration did not converge (a step far too long: the stage
            # nears the degenerate steady state) is rejected like an inaccurate one
            converged = res.residual <= GRID_NEWTON_ACCEPT * nm.solver_tolerance
            ratio = res.error / nm.implicit_tolerance if converged else 4.0
            # Below the explicit limit the SDIRK2 estimate no longer falls with dt: the
            # deposit's short-wave noise relaxes within any step and sets a floor; such a step
            # is as accurate as an explicit one and is taken (if Newton converged). The Picard
            # estimate (predictor against corrector) falls with dt to zero and has no floor:
            # its steps are judged by the estimate alone, which also keeps a lone particle
            # (whose smoothing length, l_max, makes the explicit limit long) from accepting a
            # long first step.
            trust = converged and not picard
            if ratio <= 1.0 or (trust and dt <= trusted):
                break
            if dt <= s.dt_floor:
                raise SolverError(
                    f"implicit time step collapsed: at t = {s.t:.6g} s a step of {dt:.3e} s "
                    f"(the floor {s.dt_floor:.3e} s, [numerics] min_dt or the scene's own) "
                    f"has a local error of {res.error:.3g} of the volume, above the bound "
                    f"{nm.implicit_tolerance:g}"
                    + ("" if converged else " (its Newton iteration did not converge)")
                    + "; lower [numerics] min_dt, raise implicit_tolerance, or raise the "
                    "particle spacing"
                )
            floor = max(s.dt_floor, trusted if trust else 0.0)
            c["rejected_steps"] = c.get("rejected_steps", 0) + 1
            rejected = True
            # the retry from the error as if first order: near fronts and freezing lobes the
            # estimate falls about as dt (0.114, 0.101, 0.094 at 121, 103, 92 s on the ten-day
            # scene), and the second-order rule, 0.9 / sqrt(ratio), took up to three tries
            dt = max(dt * min(max(0.9 / ratio, 0.1), 0.9), min(floor, dt))
        h_start, h_end = h0.ravel(), res.h_end.ravel()
        # the Picard step's frozen velocities can drain a cell almost completely, where the
        # map's speed diverges: its transport bounds the height there. Both bound the sub-steps
        # (lubrication_grid.MIN_SUBSTEP): a random scene whose 10^6 s steps pass the lava
        # through the window took 4 s a Newton step without, nearly all in the paths of points
        # in draining cells. The Newton step's height is not bounded: that spiked the recorded
        # maximum thickness by 13 % (tests/test_recording.py). The Picard step's points also
        # take the sub-cell part of the velocity, which parts the crowds a cell-wide gather
        # leaves together (lubrication_grid.transport); the Newton step's floor of 0 makes that
        # part diverge in the cells filling from dry.
        if picard:
            paths = dict(floor=GRID_DRAINED_FLOOR, min_substep=None, subcell=True)
        else:
            paths = dict(floor=0.0, min_substep=None, subcell=False)
        # a Picard step's particles whose mobilities differ (with temperature or stress) follow
        # the map gathered over one cell, each at its own mobility (_own_mobility): the lava at
        # a channel's margins stalls as it cools
        own = picard and (s.effects.temperature_viscosity or s.effects.bingham)
        gather = np.full(s.n, cell) if own else rad
        new_x, new_y = transport(op, s.x, s.y, gather, res.moved, h_start, h_end, **paths)
        if own:
            share = self._own_mobility(s, rad, coef_p, coef, win)
            new_x = s.x + share * (new_x - s.x)
            new_y = s.y + share * (new_y - s.y)
        # the lubrication law's range is judged on the grid's velocity at the step's end, where
        # the solve leaves the lava: the particles' SPH velocity after a long step reflects their
        # disorder, and the grid's at the step's start sees the lava just erupted as a spike on
        # the vent (619 and 207 m/s at the 2 m constant-flux vent: false advisories, 7.9 % and
        # 7.6 % of the volume; none from the step's end); with it, the grid's thickness under
        # each particle at the step's end (the SPH one where none). The Picard step's fluxes
        # are those it applied, its face volumes over dt: the lubrication fluxes at its end
        # heights are not what a linearised step moved, and where its end leaves a steep
        # surface on thin cells they gave speeds of 10^4 m/s (a reduced Reynolds number up to
        # 1.8 10^5 in four days of the ten-day scene, a false advisory on 6 % of the lava;
        # 1.0 10^3 and none from the applied fluxes)
        applied = res.moved / dt if picard else None
        ux_end, uy_end, he = flow_at(op, new_x, new_y, rad, h_end, fluxes=applied)
        # where the grid leaves (almost) no lava under a particle, its own SPH thickness: a
        # grid thickness of 1e-11 m under a 3.7 m column froze it at once and made its push's
        # area V/h overflow (three times in three days of the ten-day scene)
        he = np.where(he > GRID_THIN_FRACTION * s.thickness, he, s.thickness)
        # the separation push, at the positions the particles reach, spaced by the grid's lava
        push = self._push(s, new_x, new_y, he)
        dxp, dyp = new_x - s.x, new_y - s.y
        # the Newton step's window for the next step: wide enough for this step's moves, twice
        # over (a Newton step's front goes as far as its iterations ask)
        reach = float(np.max(np.hypot(dxp, dyp), initial=0.0)) / cell
        self.margin = max(GRID_MIN_MARGIN, int(math.ceil(2.0 * reach)) + 2)
        # the Picard step's new particles follow the supply from their vent points with one
        # cell's kernel (new_particles)
        follow = (cell, paths) if picard else None
        # second-order local error ~ dt^2: next step from how close this one came to the bound
        self.dt_next = max(
            dt * min(max(0.9 / math.sqrt(max(ratio, 1e-12)), 0.2), GRID_MAX_GROWTH),
            0.0 if picard else trusted,
        )
        if dt >= dt_cap and not rejected:
            self.dt_next = max(self.dt_next, dt_trial)
        _count(s.counters, dt, dt_cap, explicit)
        ux, uy = dxp / dt, dyp / dt
        safe = np.where(mob > 0.0, mob, np.inf)
        # a step's cooling sees the thickness at the step's end, where the solve leaves the
        # lava (the new level, as for the heights): a spreading lobe thins within a long step,
        # and its start's thickness cools it too slowly. Six hours of the ten-day scene with
        # cooling and solidification, no latent heat, 10 m: the runout 580 m from the start's
        # thickness, 400 m from the end's, explicit Euler's 370 m.
        return GridStepResult(
            ux, uy, mob, dt, gradient=(-ux / safe, -uy / safe), thickness=he,
            flow_velocity=(ux_end, uy_end), push=push,
            supply=(op, res.moved, h_start, h_end, dt, follow),
        )  # fmt: skip

    def _mobility(self, s, terrain):
        """The particles' mobility (m s-1) for the grid step; ``terrain`` is ``(z, gx, gy)``.

        The grid solves its own surface, so the SPH gradient is needed only by a law whose
        mobility depends on the slope (Bingham); the others take
        :func:`lavahazard.sph.motion.column_mobility`. The separation push is taken at the
        step's end, spaced by the grid's thickness (:meth:`_push`).
        """
        if s.effects.bingham:
            return s.surface_mobility(terrain)
        from .sph.motion import column_mobility

        lava = s.lava
        mu, tau = s.rheology_arrays()
        return column_mobility(
            s.thickness, terrain[1], terrain[2], s.effects.rheology, lava.density,
            lava.gravity, mu, tau, np.empty(s.n),
        )  # fmt: skip

    @staticmethod
    def _own_mobility(s, rad, coef_p, coef, win):
        """Each particle's share of the grid's move in a Picard step: its mobility over its cells'.

        The solve sees one mobility per cell, the volume-weighted mean of its particles'
        coefficients ``c = M / h^2`` (``coef``, m-1 s-1, per cell of the window ``win``), and
        the map it defines moves every particle of a cell alike. In a channel a few cells wide
        the margins have no cells of their own: the map alone carries their particles, cooler
        and stiffer than the channel's middle, at its speed, and they never stall into the
        margins explicit Euler builds. With ``c_i / c_bar`` (``c_bar`` the kernel mean of
        ``coef`` over the particle's deposit, radius ``rad``, m) a particle stiffer than its
        cells lags their move and one more fluid leads it, at most
        :data:`GRID_OWN_MOBILITY_MAX` times; the share's volume-weighted mean over a cell is
        about one, and a lava of one mobility moves as the map (the step takes no share then:
        ``GridStep.step``). On the ten-day scene at 3.5 h, the particles 10-20 m from the
        channel's axis (350-700 m from the vent) move at a median 0.24 m/s at 1 112 C with the
        map alone gathered over their smoothing lengths, against explicit Euler's 0.008 m/s at
        1 061 C; with this share and the map gathered over one cell, 0.019 m/s at 1 067 C.
        """
        from .lubrication_grid import kernel_means

        c_bar = kernel_means(s.x, s.y, rad, coef, win.x0, win.y0, win.dx)
        share = np.divide(coef_p, c_bar, out=np.zeros(s.n), where=c_bar > 0.0)
        return np.minimum(share, GRID_OWN_MOBILITY_MAX)

    def _push(self, s, x, y, thickness):
        """The separation push (m) of the grid step, at its end positions ``(x, y)`` (m).

        Pairs closer than ``min_separation`` local spacings ``sqrt(V / h)`` are pushed apart
        (:func:`lavahazard.sph.motion.separation_pushes`), with ``h`` the grid's ``thickness``
        (m) under each particle rather than the SPH one. The grid step moves the particles
        with a velocity smooth over a cell, and neither the deposit nor the solve sees how they
        lie within one: particles that the transport brings together stay together, their SPH
        thickness grows with their crowding, and a push spaced by that thickness never parts a
        crowd of even density (its spacing shrinks with the crowd). Spaced by the lava the grid
        holds, a crowd denser than that lava is parted.
        """
        nm = s.numerics
        n = x.shape[0]
        px, py = np.zeros(n), np.zeros(n)
        if nm.min_separation <= 0.0 or n == 0:
            return px, py
        area_ref = nm.particle_spacing**2
        reach = nm.min_separation * math.sqrt(area_ref)
        cl = build_cell_list(x, y, reach)
        o = cl.order
        spx, spy = separation_pushes(
            x[o], y[o], s.volume[o] / thickness[o], cl.cell_start, cl.x_min, cl.y_min,
            cl.cell_size, cl.n_cx, cl.n_cy, nm.min_separation, area_ref, np.empty(n),
            np.empty(n),
        )  # fmt: skip
        px[o], py[o] = spx, spy
        return px, py

    def _window(self, s, cell, margin):
        """Cells (of side ``cell``, on a lattice anchored at the terrain's origin) around the lava.

        The bounding box of the particles and the active vents, padded by ``margin`` cells and
        clipped to one ring beyond the raster. Returns ``(grid, sink, bed)``: cells beyond the
        raster or nearest a closed (nodata, sea) node are sinks.
        """
        from .lubrication_grid import CellGrid

        ta = s.terrain
        xs, ys = [s.x], [s.y]
        for v in s.emitter.vents:
            if v.erupts_after(s.t):
                x_lo, x_hi, y_lo, y_hi = v.reach()
                xs.append(np.array([x_lo, x_hi]))
                ys.append(np.array([y_lo, y_hi]))
        xa, ya = np.concatenate(xs), np.concatenate(ys)
        n_rows_t, n_cols_t = ta.elevation.shape
        width, height = (n_cols_t - 1) * ta.dx, (n_rows_t - 1) * ta.dx
        last_c = int(math.ceil(width / cell))  # cells 0 .. last_c - 1 cover the raster
        last_r = int(math.ceil(height / cell))
        c0 = max(int(math.floor((xa.min() - ta.x0) / cell)) - margin, -1)
        c1 = min(int(math.floor((xa.max() - ta.x0) / cell)) + margin + 1, last_c + 1)
        r0 = max(int(math.floor((ya.min() - ta.y0) / cell)) - margin, -1)
        r1 = min(int(math.floor((ya.max() - ta.y0) / cell)) + margin + 1, last_r + 1)
        grid = CellGrid(ta.x0 + c0 * cell, ta.y0 + r0 * cell, cell, r1 - r0, c1 - c0)
        cx, cy = grid.centres
        xx, yy = np.meshgrid(cx, cy)
        bed = sample_elevation(
            xx.ravel(), yy.ravel(), ta.elevation, ta.x0, ta.y0, ta.dx, np.empty(xx.size)
        ).reshape(xx.shape)
        sink = outside_mask(
            xx.ravel(), yy.ravel(), ta.closed, ta.x0, ta.y0, ta.dx,
            np.empty(xx.size, dtype=np.bool_),
        ).reshape(xx.shape)  # fmt: skip
        return grid, sink, bed

    def _vent_supply(self, s, win, t0, t1):
        """Volume (m) per cell the vents erupt between ``t0`` and ``t1``, as a thickness.

        Each vent's exact volume is spread over a fixed set of points uniform in its area
        (cloud-in-cell).
        """
        from .lubrication_grid import deposit

        out = np.zeros((win.n_rows, win.n_cols))
        rng = np.random.default_rng(GRID_SUPPLY_SEED)
        for v in s.emitter.vents:
            dv = v.volume_between(t0, t1)
            if dv <= 0.0:
                continue
            px, py = v.sample(rng, GRID_SUPPLY_POINTS)
            w = np.full(px.size, dv / (px.size * win.dx**2))
            deposit(px, py, w, win.x0, win.y0, win.dx, win.n_rows, win.n_cols, out)
        return out

    def new_particles(self, s, t0, t1, supply):
        """Positions (m) of the particles the vents emit between ``t0`` and ``t1`` (s), a step.

        ``supply`` is what the step's solve left (:attr:`GridStepResult.supply`); the state
        ``s`` holds the old particles at their new positions. The Newton step puts them where
        the solve carried their lava (:mod:`lavahazard.erupted_lava`): the erupted lava
        followed through the step on the grid, the particles on the cells it reaches where the
        old ones leave room. The Picard step moves each from its vent point by a uniform random
        share of the step's displacement there (the lava erupted at a time uniform in the step
        travels for the rest of it), gathered over one cell. That placement piles lava on a
        vent on flat ground (``docs/validation.md``, "The lava at the vent"), but the Picard
        step's runouts on slopes rest on it: placed where its solve carried the lava, the
        default scene's hour at 5 m particles runs 550 m instead of 590 m (explicit Euler
        650 m; Jaccard 0.75 instead of 0.82), and lava with cooling 560 m instead of 590 m
        against Euler's 660 m (``tests/validation/test_implicit.py``).
        """
        op, moved, h_start, h_end, dt, follow = supply
        if follow is not None:
            from .lubrication_grid import transport

            x, y = s.emitter.emit(t0, t1, s.x, s.y)
            radius, paths = follow
            to_x, to_y = transport(
                op, x, y, np.full(x.size, radius), moved, h_start, h_end, **paths
            )
            f = s.emitter.rng.random(x.size)
            return x + f * (to_x - x), y + f * (to_y - y)
        from .erupted_lava import erupted_heights, place_new_particles

        n = s.emitter.due(t0, t1)
        if n == 0:
            return np.zeros(0), np.zeros(0)
        erupted = erupted_heights(op, moved, h_start, h_end, dt)
        # the particles left after freezing, spread as the step's deposit spread them
        rad = np.maximum(s.smoothing, op.grid.dx)
        return place_new_particles(op, erupted, h_end, s.x, s.y, rad, s.volume, n, s.emitter.rng)


def _first_try(s, dt_trial):
    """The first try (s) of a step whose controller proposes ``dt_trial`` (s).

    No try below the floor: a step the controller finds accurate there is taken at the floor,
    one it does not is the collapse :meth:`GridStep.step` reports; none above ``max_dt``.
    """
    dt = max(dt_trial, s.dt_floor)
    max_dt = s.numerics.max_dt
    return dt if max_dt is None else min(dt, max_dt)


def _count(cnt, dt, dt_cap, explicit):
    """Counters of an implicit step: steps, capped steps, the step over the explicit limit."""
    c = cnt.extra
    if dt >= dt_cap:
        cnt.n_capped += 1
    c["implicit_steps"] = c.get("implicit_steps", 0) + 1
    if math.isfinite(explicit) and explicit > 0.0:
        r = dt / explicit
        c["dt_over_explicit_sum"] = c.get("dt_over_explicit_sum", 0.0) + r
        c["dt_over_explicit_min"] = min(c.get("dt_over_explicit_min", math.inf), r)
        if dt < dt_cap:
            c.setdefault("dt_over_explicit_uncapped", []).append(r)


def _reaches_edge(h, sink):
    """True if lava stands in the window's outermost ring where that ring is not a sink."""
    ring = np.zeros(h.shape, dtype=bool)
    ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
    ring &= ~sink
    return bool(np.any(h[ring] > GRID_EDGE_FRACTION * max(float(h.max()), 1e-30)))
