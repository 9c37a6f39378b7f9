"""The time loop of the SPH lava solver.

Each step, as in the seed paper: (1) remove particles that left the raster or reached a
closed (nodata, sea) node, counted as outflow; (2) rebuild the cell list and put the
particle arrays in cell order; (3) column heights by Poly6 summation and the smoothing
length that follows them; (4) velocities from the free-surface gradient and the
rheology's mobility, optionally smoothed by the viscosity kernel; (5) an explicit step
(Euler or Heun) of adaptive length ``dt = min(C_adv l/|u|, C_diff l^2/D)``; (6) vents
emit the particles now due. The effects a scene asks for (:class:`lavahazard.effects.Effects`)
add their work between (4) and (5): heat loss and exchange, temperature-dependent
viscosity, freezing into the terrain. The explicit integrators take whole steps in one
compiled loop (:mod:`lavahazard.sph.explicit`), which :meth:`SPHSolver.advance` calls once
for many steps; the implicit integrator's steps are driven from here, each loop over
particles or cells a Numba kernel of :mod:`lavahazard.sph`, :mod:`lavahazard.physics` or
:mod:`lavahazard.lubrication_grid`.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ._jit import threads_for
from .effects import Effects
from .errors import SolverError
from .scenario import parameters
from .sph.density import column_thickness
from .sph.motion import (
    KINEMATIC_WAVE_FACTOR,
    inertial_velocity,
    reduced_reynolds,
    surface_gradient,
)
from .sph.neighbours import CELL_FRACTION, CellList, build_cell_list
from .sph.terrain_sampling import outside_mask, sample_terrain, terrain_gradient
from .terrain import TerrainArrays
from .vents import VentEmitter

__all__ = ["LavaProperties", "Numerics", "SPHSolver", "StepCounters"]


@parameters("LavaProperties")
class LavaProperties:
    """Physical parameters of the lava (SI units; see ``docs/physics.md``).

    One field per scenario key that goes to ``LavaProperties`` (:data:`lavahazard.scenario.SCHEMA`):
    the ``[lava]`` keys and ``[physics] gravity``, with their defaults.
    """

    @property
    def cooling_heat_capacity(self) -> float:
        """Apparent heat capacity of the cooling lava (J kg-1 K-1).

        ``c_p + L phi_g / (T_erupt - T_solidus)`` (``heat_capacity``, ``latent_heat``,
        ``crystals_grown``): FLOWGO's basic crystallisation (Harris & Rowland 2001) grows
        crystals at a constant rate per kelvin of cooling between the eruption temperature and
        the solidus, each releasing its latent heat, so a kelvin of cooling costs the core this
        much heat. ``c_p`` when no crystals grow.
        """
        span = self.eruption_temperature - self.solidus_temperature
        if self.crystals_grown <= 0.0 or span <= 0.0:
            return self.heat_capacity
        return self.heat_capacity + self.latent_heat * self.crystals_grown / span

    def diffusivity(self, thickness: float) -> float:
        """Newtonian lubrication diffusivity ``D = rho g h^3 / (3 mu)`` (m2 s-1)."""
        return self.density * self.gravity * thickness**3 / (3.0 * self.viscosity)


#: Default separation push (local spacings) of the particle gradient's integrators, Euler and
#: Heun. With the adjoint gradient the 2 cm sheet on 10 degrees
#: of tests/stability/test_viscosity_and_thin_flows.py reaches 1.34 h0 at 0.45 and 1.17 h0 at
#: 0.6, against its bound of 1.25 h0 (docs/physics.md).
MIN_SEPARATION = 0.6
#: Default of the implicit grid solve, whose particles move with the grid's solved lava, not
#: with their own gradient: nothing but the push keeps them from crowding below the grid's cell,
#: so it spaces them by the grid's thickness and reaches most of a spacing
#: (:meth:`SPHSolver._grid_push`). At 0.45, the first 2.5 days of the crusted ten-day scene
#: (Picard step) crowded 24 particles within 2 m at the cone's foot (SPH thickness 113 m, the
#: grid's 10 m cells 33 m); at 0.9 the thickest particle was 20 m and the thickest cell 16 m.
MIN_SEPARATION_GRID_IMPLICIT = 0.9


def default_min_separation(integrator: str) -> float:
    """The separation push (local spacings) a scenario gets when it does not set one."""
    if integrator == "implicit":
        return MIN_SEPARATION_GRID_IMPLICIT
    return MIN_SEPARATION


@parameters("Numerics", required=("particle_spacing", "particle_thickness"))
class Numerics:
    """Numerical parameters of the solver (see ``docs/accuracy.md`` for their cost).

    One field per scenario key that goes to ``Numerics`` (:data:`lavahazard.scenario.SCHEMA`),
    with its default. ``particle_spacing`` (the nominal spacing ``s`` at the reference
    thickness) and ``particle_thickness`` (the reference thickness ``h_ref``; a particle's
    volume is ``s^2 h_ref``) have none: the scenario leaves them automatic and
    :func:`lavahazard.eruption.build_solver` works them out from the terrain and the
    vents. ``min_separation = None`` becomes :func:`default_min_separation` of the integrator.
    """

    def __post_init__(self):
        if self.min_separation is None:
            separation = default_min_separation(self.integrator)
            object.__setattr__(self, "min_separation", separation)

    @property
    def particle_volume(self) -> float:
        """Volume of one particle, ``s^2 h_ref`` (m3)."""
        return self.particle_spacing**2 * self.particle_thickness

    @property
    def reference_smoothing(self) -> float:
        """``l_0 = eta s`` (m)."""
        return self.smoothing_factor * self.particle_spacing


@dataclass
class StepCounters:
    """What the run did: steps, particle-steps and which limit chose each step."""

    n_steps: int = 0
    particle_steps: int = 0
    n_advective_limited: int = 0
    n_diffusive_limited: int = 0
    n_capped: int = 0
    wall_time_s: float = 0.0
    dt_min: float = math.inf
    dt_max: float = 0.0
    dt_last: float = 0.0
    extra: dict = field(default_factory=dict)


#: Reduced Reynolds number above which a particle is outside the lubrication law's range, and
#: the share of the lava (by volume, averaged over the run) beyond which the run is flagged
#: (see :meth:`SPHSolver.reynolds_advisory`). A share, not the largest value: a released
#: body's vertical walls exceed ``Re* = 1`` for a moment, as a dam break does (the
#: constant-volume validation reaches 18 in its first second), and so do a few particles in a
#: vent's emission noise; a watery or fast-fed flow exceeds it over much of its volume.
REYNOLDS_ADVISORY = 1.0
REYNOLDS_ADVISORY_SHARE = 0.05

# The grid implicit step: the first trial step in explicit
# diffusive limits, the most a step may grow over the last, the fewest cells of window around
# the lava, the share of the largest height that counts as lava reaching the window's edge, and
# the points (with a fixed seed) that spread a vent's supply over its area.
GRID_FIRST_STEP = 10.0
GRID_MAX_GROWTH = 3.0
GRID_MIN_MARGIN = 4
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

_BASE_FIELDS = ("x", "y", "volume", "thickness", "smoothing", "ux", "uy")


def non_finite_message(t, particle, n, x, y, thickness, what="velocity") -> str:
    """The :class:`~lavahazard.errors.SolverError` message of a state that went non-finite."""
    return (
        f"the solver went non-finite at t = {t:.6g} s: particle {particle} of {n}, at "
        f"({x:.2f}, {y:.2f}) m with thickness {thickness:.3g} m, has a non-finite {what}; "
        "no maps are written. Lower [numerics] cfl or c_diff, or check the lava's properties"
    )


class SPHSolver:
    """Lagrangian shallow-layer lava solver on a raster terrain.

    Parameters
    ----------
    terrain : TerrainArrays
        The raster the lava flows on (its elevation grows where lava freezes).
    lava : LavaProperties
    numerics : Numerics
    vents : sequence of lavahazard.vents.Vent
    initial : tuple of ndarray or None
        ``(x, y, volume)`` of an initial lava body (m, m, m3), at the eruption temperature.
    seed : int
        Seed of the vent placement (reproducible runs).
    effects : Effects
        The physical effects to simulate (default: isothermal Newtonian).
    """

    def __init__(
        self, terrain: TerrainArrays, lava: LavaProperties, numerics: Numerics, vents=(),
        initial=None, seed=0, effects: Effects | None = None,
    ):  # fmt: skip
        self.terrain = terrain
        self.lava = lava
        self.numerics = numerics
        self.effects = effects if effects is not None else Effects()
        fx = self.effects
        heat = (("temperature",) if fx.cooling else ()) + (("born",) if fx.crust else ())
        self._fields = _BASE_FIELDS + heat
        self.grad_x, self.grad_y = terrain_gradient(
            terrain.elevation, terrain.dx, numerics.terrain_gradient
        )
        self.l0 = numerics.reference_smoothing
        ratio = numerics.max_smoothing_ratio if numerics.variable_smoothing else 1.0
        self.l_min = self.l0 / ratio
        self.l_max = self.l0 * ratio
        self.emitter = VentEmitter(
            vents, numerics.particle_volume, numerics.particle_spacing, seed=seed
        )
        self.t = 0.0
        self.counters = StepCounters()
        self.emitted_volume = 0.0
        self.initial_volume = 0.0
        self.outflow_volume = 0.0
        self.solidified_volume = 0.0
        self.deposit = np.zeros(terrain.elevation.shape) if fx.solidification else None
        # the part of the deposit the yield strength froze above the solidus (stopping.py)
        self.held_deposit = (
            np.zeros(terrain.elevation.shape) if fx.solidification and fx.bingham else None
        )
        self.at_rest = False
        # how far any particle may have moved since the caller last reset it (m): the sum of
        # each step's largest displacement (see advance's ``max_travel``)
        self.travelled = 0.0
        self.reynolds = {"max": 0.0, "share_time": 0.0}
        self.cells = None
        self._mu = np.array([lava.viscosity], dtype=np.float64)
        self._tau = np.array([lava.yield_strength if fx.bingham else 0.0], dtype=np.float64)
        for name in self._fields:
            setattr(self, name, np.empty(0))
        if initial is not None and len(initial[0]):
            ix, iy, iv = (np.asarray(a, dtype=np.float64) for a in initial)
            self._add(ix, iy, iv)
            self.initial_volume = float(iv.sum())
            self.emitted_volume = self.initial_volume
        ref_d = lava.diffusivity(numerics.particle_thickness)
        self.dt_floor = (
            numerics.min_dt
            if numerics.min_dt is not None
            else 1e-6 * numerics.c_diff * self.l0**2 / ref_d
        )
        if self.n:
            self._remove_outside()
            for _ in range(4):  # converge l = eta sqrt(V/h) on the initial body
                self._prepare()

    # -- state -------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of active particles."""
        return self.x.shape[0]

    @property
    def active_volume(self) -> float:
        """Volume carried by the active particles (m3)."""
        return float(self.volume.sum())

    def volume_error(self) -> float:
        """Relative budget error ``|emitted - active - outflow - solidified| / emitted``."""
        if self.emitted_volume == 0.0:
            return 0.0
        rest = (
            self.emitted_volume - self.active_volume - self.outflow_volume - self.solidified_volume
        )
        return abs(rest) / self.emitted_volume

    def _add(self, px, py, pv, born=0.0):
        """Append particles at rest at the eruption temperature, surfaces born at ``born`` (s)."""
        k = px.shape[0]
        if k == 0:
            return
        new = {
            "x": px, "y": py, "volume": pv,
            "thickness": np.full(k, self.numerics.particle_thickness),
            "smoothing": np.full(k, self.l0), "ux": np.zeros(k), "uy": np.zeros(k),
            "temperature": np.full(k, self.lava.eruption_temperature),
            "born": np.full(k, float(born)),
        }  # fmt: skip
        for name in self._fields:
            setattr(self, name, np.concatenate([getattr(self, name), new[name]]))

    def _keep(self, mask, extra=()):
        for name in self._fields:
            setattr(self, name, getattr(self, name)[mask])
        return tuple(a[mask] for a in extra)

    def _permute(self, order, extra=()):
        for name in self._fields:
            setattr(self, name, getattr(self, name)[order])
        return tuple(a[order] for a in extra)

    def _remove_outside(self):
        if self.n == 0:
            return
        ta = self.terrain
        out = outside_mask(
            self.x, self.y, ta.closed, ta.x0, ta.y0, ta.dx, np.empty(self.n, dtype=np.bool_)
        )
        if out.any():
            self.outflow_volume += float(self.volume[out].sum())
            self._keep(~out)

    # -- the pieces of a step -----------------------------------------------------------
    def _build_cells(self, extra=()):
        l_max = float(self.smoothing.max())
        # l may grow by cell_margin a step (the cap of column_thickness below)
        self._l_growth_cap = (1.0 + self.numerics.cell_margin) * l_max
        self.cells = build_cell_list(self.x, self.y, CELL_FRACTION * l_max)
        return self._permute(self.cells.order, extra)

    def _cell_args(self):
        c = self.cells
        return c.cell_start, c.x_min, c.y_min, c.cell_size, c.n_cx, c.n_cy

    def _sample(self, x, y):
        ta = self.terrain
        n = x.shape[0]
        return sample_terrain(
            x,
            y,
            ta.elevation,
            self.grad_x,
            self.grad_y,
            ta.x0,
            ta.y0,
            ta.dx,
            np.empty(n),
            np.empty(n),
            np.empty(n),
        )

    def _prepare(self, extra=()):
        """Cell list, heights and smoothing lengths at the current positions."""
        extra = self._build_cells(extra)
        column_thickness(
            self.x, self.y, self.volume, self.smoothing, *self._cell_args(), self.thickness,
            self.numerics.variable_smoothing, self.numerics.smoothing_factor, self.l_min,
            min(self.l_max, self._l_growth_cap),
        )  # fmt: skip
        return extra

    def _rheology_arrays(self):
        """Viscosity and yield strength, per particle when they follow temperature."""
        fx, lava = self.effects, self.lava
        if not fx.temperature_viscosity:
            return self._mu, self._tau
        from .physics.viscosity import (
            EXPONENTIAL,
            VFT,
            viscosity_at_temperature,
            yield_strength_at_temperature,
        )

        n = self.n
        law = VFT if lava.viscosity_law == "vft" else EXPONENTIAL
        mu = viscosity_at_temperature(
            self.temperature, law, lava.viscosity, lava.eruption_temperature, lava.viscosity_b,
            lava.vft_a, lava.vft_b, lava.vft_c, np.empty(n),
        )  # fmt: skip
        tau = self._tau
        if fx.bingham:
            tau = yield_strength_at_temperature(
                self.temperature,
                lava.yield_strength,
                lava.eruption_temperature,
                lava.yield_b,
                lava.yield_c,
                np.empty(n),
            )
        return mu, tau

    def _surface(self, x, y, thickness, terrain=None, push=True):
        """Free-surface gradient and mobility at the particles (the cell list must be current).

        ``terrain`` is ``(z, gx, gy)`` at the particles when the caller has sampled it already.
        ``push``: also the separation push (``self._push``; zero without).
        """
        nm = self.numerics
        lava = self.lava
        n = x.shape[0]
        tz, tgx, tgy = self._sample(x, y) if terrain is None else terrain
        gx, gy, mob = np.empty(n), np.empty(n), np.empty(n)
        px, py = np.empty(n), np.empty(n)
        mu, tau = self._rheology_arrays()
        surface_gradient(
            x, y, self.volume, thickness, self.smoothing, tz, tgx, tgy, *self._cell_args(),
            nm.well_balanced, nm.gradient_correction, nm.gradient_form == "adjoint", gx, gy,
            self.effects.rheology, lava.density, lava.gravity, mu, tau, mob,
            nm.min_separation if push else 0.0, nm.particle_spacing**2, px, py,
        )  # fmt: skip
        self._push = (px, py)
        return gx, gy, mob

    def _emission_limit(self):
        """Longest step (s) that emits at most about one particle per vent."""
        if self.numerics.integrator == "implicit" and self.n:
            # the grid solve feeds the vents' supply in and new particles follow it
            return math.inf
        # The grid solve's first step, with no lava yet to solve for, emits one particle per
        # vent as the explicit integrators do: the particles of a step with no solve stay where
        # they are born, and 64 of them piled 7.4 m of lava on a 5 m vent (the cliff hard case,
        # tests/stability) where its steady current is 4.7 m thick. The step is the
        # time the curve takes to erupt them, not their volume over the rate at its start,
        # which is unbounded on a curve that opens at zero rate (the whole stretch to the next
        # record in one step, all its lava born on the vent).
        volume = self.emitter.particle_volume
        return min((v.time_to_volume(self.t, volume) for v in self.emitter.vents), default=math.inf)

    def _track_reynolds(self, ux, uy, mob):
        """Keep the largest reduced Reynolds number of the lubrication law, and where it was.

        Return the share of the volume above :data:`REYNOLDS_ADVISORY` now.

        ``Re* = (h / l) Re = 3 |u| M / (g l)``: the distance a column travels while basal drag
        brings it to its lubrication speed (``|u| M / g``, the drag time ``M / g =
        h^2 / (3 nu)``), over the smoothing length ``l``, times 3. The lubrication law assumes
        it small; at ``Re* > 1`` the inertia the ``inertia`` effect adds would change the flow
        (:data:`REYNOLDS_ADVISORY`).
        """
        re, i, share = reduced_reynolds(
            ux, uy, mob, self.smoothing, self.volume, self.lava.gravity, REYNOLDS_ADVISORY
        )
        r = self.reynolds
        if i >= 0 and re > r["max"]:
            r.update(
                max=re, t=self.t, x=float(self.x[i]), y=float(self.y[i]),
                thickness=float(self.thickness[i]), speed=float(math.hypot(ux[i], uy[i])),
            )  # fmt: skip
        return share

    def inertial_share(self) -> float:
        """Share of the lava, by volume and averaged over the simulated time, with ``Re* > 1``.

        ``Re*`` is the reduced Reynolds number of :meth:`_track_reynolds`; 0 with the
        ``inertia`` effect (which does not need the lubrication law to hold) or the implicit
        integrator (which does not track it).
        """
        return self.reynolds["share_time"] / self.t if self.t > 0.0 else 0.0

    def lubrication_attrs(self) -> dict:
        """Dataset attributes of the lubrication law's range.

        ``max_reduced_reynolds``, ``inertial_volume_share`` and, when
        :meth:`reynolds_advisory` has one, ``lubrication_advisory``.
        """
        attrs = {
            "max_reduced_reynolds": self.reynolds["max"],
            "inertial_volume_share": self.inertial_share(),
        }
        advisory = self.reynolds_advisory()
        if advisory is not None:
            attrs["lubrication_advisory"] = advisory
        return attrs

    def reynolds_advisory(self) -> str | None:
        """Why the lubrication law was out of its range in this run, or None.

        Without the ``inertia`` effect, a run in which more than
        :data:`REYNOLDS_ADVISORY_SHARE` of the lava (:meth:`inertial_share`) had a reduced
        Reynolds number above :data:`REYNOLDS_ADVISORY` overestimates its speed there.
        """
        r = self.reynolds
        share = self.inertial_share()
        if self.effects.inertia or share <= REYNOLDS_ADVISORY_SHARE:
            return None
        return (
            f"the lubrication (Stokes) law was used outside its range: {share:.1%} of the lava "
            f"(by volume, averaged over the {self.t:.6g} s simulated) had a reduced Reynolds "
            f"number 3|u|M/(g l) above {REYNOLDS_ADVISORY:g}, up to {r['max']:.3g} at "
            f"t = {r['t']:.6g} s, ({r['x']:.1f}, {r['y']:.1f}) m (thickness "
            f"{r['thickness']:.3g} m, speed {r['speed']:.3g} m/s): the flow is inertial there "
            "and its speed overestimated; add 'inertia' to [physics] effects"
        )

    def _implicit_grid(self, dt_cap):
        """The implicit step with the heights solved on a background grid.

        The particles are deposited on cells one particle spacing wide (each spread over its
        smoothing length), the lubrication equation is advanced there by two-stage L-stable
        SDIRK with the vents' supply (:func:`lavahazard.lubrication_grid.advance`), and the
        particles move along the mass-preserving map that the faces' volumes define
        (:func:`lavahazard.lubrication_grid.transport`). The step is the longest whose local
        error estimate stays below ``implicit_tolerance`` of the volume. Returns
        ``(ux, uy, mob, dt)`` with ``u`` the step's mean velocity (displacement over ``dt``).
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

        nm, lava = self.numerics, self.lava
        picard = nm.implicit_step == "picard"
        n = self.n
        terrain = self._sample(self.x, self.y)
        mob = self._grid_mobility(terrain)
        if nm.max_dt is not None:
            dt_cap = min(dt_cap, nm.max_dt)
        diff = mob * self.thickness
        explicit = (
            float(np.min(self.smoothing**2 / np.where(diff > 0.0, diff, np.inf))) if n else math.inf
        )
        first = GRID_FIRST_STEP * explicit if math.isfinite(explicit) else dt_cap
        dt_trial = getattr(self, "_dt_next", None) or first
        # no trial below the floor: a step the controller finds accurate there is taken at
        # the floor, one it does not is the collapse reported below
        dt = min(dt_cap, max(dt_trial, self.dt_floor))
        cell = nm.particle_spacing
        # each particle's mobility coefficient c = M / h^2 (K = c h^3), volume-weighted per cell
        coef_p = mob / self.thickness**2
        default_coef = lava.density * lava.gravity / (3.0 * lava.viscosity)
        # each particle spread over its own smoothing length (at least a cell)
        rad = np.maximum(self.smoothing, cell)
        reach_l = int(math.ceil(float(rad.max(initial=cell)) / cell))
        margin = max(getattr(self, "_grid_margin", GRID_MIN_MARGIN), reach_l + GRID_MIN_MARGIN)
        c = self.counters.extra
        rejected = False
        window_margin = None
        for _ in range(40):
            if margin != window_margin:  # a retry with a shorter step keeps the window
                window_margin = margin
                win, sink, bed = self._grid_window(cell, margin)
                shape = (win.n_rows, win.n_cols)
                args = (win.x0, win.y0, cell, win.n_rows, win.n_cols)
                weights = np.stack([self.volume / cell**2, self.volume * coef_p, self.volume])
                h0, vc, vv = deposit_kernels(self.x, self.y, rad, weights, *args,
                                             np.zeros((3,) + shape))  # fmt: skip
                wet = vv > 0.0
                coef = fill_dry(vc / np.where(wet, vv, 1.0), wet, default_coef, margin)
            supply = self._vent_supply(win, self.t, self.t + dt) / dt
            op = LubricationGrid(win, bed, coef, supply, sink)
            if picard:
                res = advance_picard(op, h0.ravel(), dt)
            else:
                res = advance(op, h0.ravel(), dt, tol=nm.solver_tolerance)
            c["solve_iterations"] = c.get("solve_iterations", 0) + res.iterations
            c["solve_factorisations"] = c.get("solve_factorisations", 0) + res.factorisations
            c["solve_max_residual"] = max(c.get("solve_max_residual", 0.0), res.residual)
            c["backward_euler_steps"] = c.get("backward_euler_steps", 0) + int(res.backward_euler)
            if self._grid_reaches_edge(res.h_end, sink) and margin < max(shape):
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
            if ratio <= 1.0 or (trust and dt <= explicit):
                break
            if dt <= self.dt_floor:
                raise SolverError(
                    f"implicit time step collapsed: at t = {self.t:.6g} s a step of {dt:.3e} s "
                    f"(the floor {self.dt_floor:.3e} s, [numerics] min_dt or the scene's own) "
                    f"has a local error of {res.error:.3g} of the volume, above the bound "
                    f"{nm.implicit_tolerance:g}"
                    + ("" if converged else " (its Newton iteration did not converge)")
                    + "; lower [numerics] min_dt, raise implicit_tolerance, or raise the "
                    "particle spacing"
                )
            floor = max(self.dt_floor, explicit if trust else 0.0)
            c["rejected_steps"] = c.get("rejected_steps", 0) + 1
            rejected = True
            # the retry from the error as if first order: near fronts and freezing lobes the
            # estimate falls about as dt (0.114, 0.101, 0.094 at 121, 103, 92 s on the ten-day
            # scene), and the second-order rule, 0.9 / sqrt(ratio), took up to three tries
            dt = max(dt * min(max(0.9 / ratio, 0.1), 0.9), min(floor, dt))
        h_start, h_end = h0.ravel(), res.h_end.ravel()
        # the Picard step's frozen velocities can drain a cell almost completely, where the
        # map's speed diverges: its transport bounds the height and the sub-steps. The Newton
        # step's does neither: bounding them put its 4 m constant-flux front within 0.1 % of
        # Huppert's (+19 % at 600 s without), but spiked the recorded maximum thickness by 13 %
        # (tests/test_recording.py) and piled its new particles on the nodata-hole case's vent.
        # The Picard step's points also take the sub-cell part of the velocity, which parts the
        # crowds a cell-wide gather leaves together (lubrication_grid.transport); the Newton
        # step's floor of 0 makes that part diverge in the cells filling from dry.
        if picard:
            paths = dict(floor=GRID_DRAINED_FLOOR, min_substep=None, subcell=True)
        else:
            paths = dict(floor=0.0, min_substep=0.0, subcell=False)
        new_x, new_y = transport(op, self.x, self.y, rad, res.moved, h_start, h_end, **paths)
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
        self._reynolds_velocity = (ux_end, uy_end)
        # where the grid leaves (almost) no lava under a particle, its own SPH thickness: a
        # grid thickness of 1e-11 m under a 3.7 m column froze it at once and made its push's
        # area V/h overflow (three times in three days of the ten-day scene)
        he = np.where(he > GRID_THIN_FRACTION * self.thickness, he, self.thickness)
        if self.effects.cooling:
            # a step's cooling sees the thickness at the step's end, where the solve leaves the
            # lava (the new level, as for the heights): a spreading lobe thins within a long
            # step, and its start's thickness cools it too slowly. Six hours of the ten-day
            # scene with cooling and solidification, no latent heat, 10 m: the runout 580 m
            # from the start's thickness, 400 m from the end's, explicit Euler's 370 m.
            self._cooling_thickness = he
        # the separation push, at the positions the particles reach, spaced by the grid's lava
        self._push = self._grid_push(new_x, new_y, he)
        dxp, dyp = new_x - self.x, new_y - self.y
        # the window for the next step: wide enough for this step's moves, twice over
        reach = float(np.max(np.hypot(dxp, dyp), initial=0.0)) / cell
        self._grid_margin = max(GRID_MIN_MARGIN, int(math.ceil(2.0 * reach)) + 2)
        # the new particles follow the supply with the median kernel (Newton) or one cell's
        # (Picard): a kernel over the vent averages a flow diverging from it to nothing, and
        # the step's eruption stays on the vent. Constant flux, 10 m3/s, 4 m, 1800 s, lava within
        # 10 m of the vent: explicit Euler 630.2 m3, Picard 679.3 m3, Newton 630.3 m3 (the case
        # of tests/validation/test_implicit.py).
        follow = cell if picard else float(np.median(rad))
        self._grid_last = (op, res.moved, h_start, h_end, follow, paths)
        # second-order local error ~ dt^2: next step from how close this one came to the bound
        self._dt_next = max(
            dt * min(max(0.9 / math.sqrt(max(ratio, 1e-12)), 0.2), GRID_MAX_GROWTH),
            0.0 if picard else explicit,
        )
        if dt >= dt_cap and not rejected:
            self._dt_next = max(self._dt_next, dt_trial)
        self._count_implicit_step(dt, dt_cap, explicit)
        ux, uy = dxp / dt, dyp / dt
        safe = np.where(mob > 0.0, mob, np.inf)
        self._implicit_gradient = (-ux / safe, -uy / safe)
        return ux, uy, mob, dt

    def _grid_mobility(self, terrain):
        """The particles' mobility (m s-1) for the grid step; ``terrain`` is ``(z, gx, gy)``.

        The grid solves its own surface, so the SPH gradient is needed only by a law whose
        mobility depends on the slope (Bingham); the others take
        :func:`lavahazard.sph.motion.column_mobility`. The separation push is taken at the
        step's end, spaced by the grid's thickness (:meth:`_grid_push`).
        """
        if self.effects.bingham:
            return self._surface(self.x, self.y, self.thickness, terrain, push=False)[2]
        from .sph.motion import column_mobility

        lava = self.lava
        mu, tau = self._rheology_arrays()
        return column_mobility(
            self.thickness, terrain[1], terrain[2], self.effects.rheology, lava.density,
            lava.gravity, mu, tau, np.empty(self.n),
        )  # fmt: skip

    def _grid_push(self, x, y, thickness):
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
        from .sph.motion import separation_pushes

        nm = self.numerics
        n = x.shape[0]
        px, py = np.zeros(n), np.zeros(n)
        if nm.min_separation <= 0.0 or n == 0:
            return px, py
        area_ref = nm.particle_spacing**2
        reach = nm.min_separation * math.sqrt(area_ref)
        cl = build_cell_list(x, y, reach)
        o = cl.order
        spx, spy = separation_pushes(
            x[o], y[o], self.volume[o] / thickness[o], cl.cell_start, cl.x_min, cl.y_min,
            cl.cell_size, cl.n_cx, cl.n_cy, nm.min_separation, area_ref, np.empty(n),
            np.empty(n),
        )  # fmt: skip
        px[o], py[o] = spx, spy
        return px, py

    def _count_implicit_step(self, dt, dt_cap, explicit):
        """Counters of an implicit step: steps, capped steps, the step over the explicit limit."""
        cnt = self.counters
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

    def _grid_window(self, cell, margin):
        """Cells (of side ``cell``, on a lattice anchored at the terrain's origin) around the lava.

        The bounding box of the particles and the active vents, padded by ``margin`` cells and
        clipped to one ring beyond the raster. Returns ``(grid, sink, bed)``: cells beyond the
        raster or nearest a closed (nodata, sea) node are sinks.
        """
        from .lubrication_grid import CellGrid

        ta = self.terrain
        xs, ys = [self.x], [self.y]
        for v in self.emitter.vents:
            if v.erupts_after(self.t):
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
        bed = self._sample(xx.ravel(), yy.ravel())[0].reshape(xx.shape)
        sink = outside_mask(
            xx.ravel(), yy.ravel(), ta.closed, ta.x0, ta.y0, ta.dx,
            np.empty(xx.size, dtype=np.bool_),
        ).reshape(xx.shape)  # fmt: skip
        return grid, sink, bed

    def _grid_reaches_edge(self, h, sink):
        """True if lava stands in the window's outermost ring where that ring is not a sink."""
        ring = np.zeros(h.shape, dtype=bool)
        ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
        ring &= ~sink
        return bool(np.any(h[ring] > GRID_EDGE_FRACTION * max(float(h.max()), 1e-30)))

    def _vent_supply(self, win, t0, t1):
        """Volume (m) per cell the vents erupt between ``t0`` and ``t1``, as a thickness.

        Each vent's exact volume is spread over a fixed set of points uniform in its area
        (cloud-in-cell).
        """
        from .lubrication_grid import deposit

        out = np.zeros((win.n_rows, win.n_cols))
        rng = np.random.default_rng(GRID_SUPPLY_SEED)
        for v in self.emitter.vents:
            dv = v.volume_between(t0, t1)
            if dv <= 0.0:
                continue
            px, py = v.sample(rng, GRID_SUPPLY_POINTS)
            w = np.full(px.size, dv / (px.size * win.dx**2))
            deposit(px, py, w, win.x0, win.y0, win.dx, win.n_rows, win.n_cols, out)
        return out

    def _near_active_vent(self):
        """True for particles within one smoothing length of an erupting vent's area."""
        near = np.zeros(self.n, dtype=np.bool_)
        for v in self.emitter.vents:
            if v.rate(self.t) <= 0.0:
                continue
            reach = v.radius + self.l0
            px, py = self.x - v.x, self.y - v.y
            if v.is_fissure:
                ex, ey = v.x2 - v.x, v.y2 - v.y
                s = np.clip((px * ex + py * ey) / (ex * ex + ey * ey), 0.0, 1.0)
                px, py = px - s * ex, py - s * ey
            near |= px * px + py * py <= reach * reach
        return near

    # -- effects ---------------------------------------------------------------------------
    def _heat(self, dt, ux, uy):
        """Heat exchange between neighbours, then surface and basal losses, over ``dt``.

        ``ux, uy`` (m s-1) is the step's velocity, which opens the crust (effect ``crust``).
        """
        fx, lava = self.effects, self.lava
        if fx.heat_diffusion:
            from .sph.conduction import conduct

            kappa = lava.thermal_conductivity / (lava.density * lava.cooling_heat_capacity)
            self.temperature = conduct(
                self.x,
                self.y,
                self.volume,
                self.thickness,
                self.smoothing,
                self.temperature,
                self.cells,
                dt,
                kappa,
            )
        from .physics.thermal import cool

        # the grid implicit step leaves the thickness at its end (see _implicit_grid)
        args = (
            self.__dict__.pop("_cooling_thickness", self.thickness), self.temperature, dt,
            lava.density, lava.cooling_heat_capacity, lava.ambient_temperature,
            lava.emissivity, lava.convective_coefficient,
            lava.ground_conductivity / lava.ground_layer,
            self.temperature,
        )  # fmt: skip
        if fx.crust:
            crust = self._explicit_constants()["crust"]
            cool(*args, self.t - self.born, np.hypot(ux, uy), crust)
        else:
            cool(*args)

    def _freeze(self, mob, extra):
        """Freeze particles into terrain.

        Particles colder than the solidus, or arrested by their yield strength, become terrain.
        """
        fx = self.effects
        frozen = np.zeros(self.n, dtype=np.bool_)
        if fx.cooling:
            frozen |= self.temperature < self.lava.solidus_temperature
        if fx.bingham:
            frozen |= mob <= 0.0
        if not frozen.any():
            return extra
        from .sph.deposition import freeze_into_terrain
        from .sph.terrain_sampling import GRADIENT_SCHEMES

        ta = self.terrain
        freeze_into_terrain(
            self.x[frozen], self.y[frozen], self.volume[frozen], self.smoothing[frozen],
            ta.elevation, self.grad_x, self.grad_y, ta.closed, self.deposit, ta.x0, ta.y0, ta.dx,
            GRADIENT_SCHEMES[self.numerics.terrain_gradient],
        )  # fmt: skip
        self.solidified_volume += float(self.volume[frozen].sum())
        if self.held_deposit is not None:
            from .sph.deposition import deposit_particles

            held = frozen & (mob <= 0.0)
            if fx.cooling:
                held &= self.temperature >= self.lava.solidus_temperature
            if held.any():
                deposit_particles(
                    self.x[held], self.y[held], self.volume[held], self.smoothing[held],
                    ta.closed, ta.x0, ta.y0, ta.dx, self.held_deposit,
                )  # fmt: skip
        self.counters.extra["n_frozen"] = self.counters.extra.get("n_frozen", 0) + int(frozen.sum())
        return self._keep(~frozen, extra)

    # -- a step ------------------------------------------------------------------------
    def prepare(self):
        """Make the state consistent at the current time (cell list, heights).

        Call before recording.
        """
        self._remove_outside()
        if self.n:
            self._prepare()

    def step(self, dt_cap: float) -> float:
        """Advance by one adaptive step no longer than ``dt_cap`` (s); return the step taken.

        :meth:`prepare` must have been called at the current positions.
        """
        t_wall = _time.perf_counter()
        with threads_for(self.n):
            dt = self._step(dt_cap)
        self.counters.wall_time_s += _time.perf_counter() - t_wall
        return dt

    def _step(self, dt_cap):
        if self.numerics.integrator != "implicit":
            t0 = self.t
            self._advance_explicit(t0 + dt_cap, 0.0, 0.0, 1)
            return self.t - t0
        fx = self.effects
        dt = min(dt_cap, self._emission_limit())
        if self.n:
            # a non-finite particle would reach the sparse solve, which fails without saying where
            state = np.isfinite(self.volume) & np.isfinite(self.thickness)
            bad = np.flatnonzero(~state)
            if bad.size:
                i = int(bad[0])
                raise SolverError(
                    non_finite_message(self.t, i, self.n, self.x[i], self.y[i],
                                       self.thickness[i], "volume or thickness")
                )  # fmt: skip
            ux, uy, mob, dt = self._implicit_grid(dt_cap)
            gx, gy = self._implicit_gradient
            bad = np.flatnonzero(~(np.isfinite(ux) & np.isfinite(uy)))
            if bad.size:
                i = int(bad[0])
                raise SolverError(
                    non_finite_message(self.t, i, self.n, self.x[i], self.y[i], self.thickness[i])
                )
            if not fx.inertia:
                # the lubrication law's range (the advisory)
                rx, ry = self.__dict__.pop("_reynolds_velocity", (ux, uy))
                self.reynolds["share_time"] += self._track_reynolds(rx, ry, mob) * dt
            if fx.inertia:
                ux, uy = inertial_velocity(
                    gx, gy, mob, self.ux, self.uy, dt, self.lava.gravity,
                    np.empty(self.n), np.empty(self.n),
                )  # fmt: skip
            self.at_rest = fx.bingham and not np.any(mob > 0.0)
            if fx.cooling:
                self._heat(dt, ux, uy)
            # the separation push of this step's gradient pass (zero when switched off)
            px, py = self._push
            if fx.solidification:
                ux, uy, mob, px, py = self._freeze(mob, (ux, uy, mob, px, py))
            c = self.counters
            c.n_steps += 1
            c.particle_steps += self.n
            c.dt_min = min(c.dt_min, dt)
            c.dt_max = max(c.dt_max, dt)
            c.dt_last = dt
            x_old, y_old = self.x, self.y
            if self.n:
                self.ux, self.uy = ux, uy
                self.x = self.x + dt * ux
                self.y = self.y + dt * uy
                self.travelled += dt * math.sqrt(float(np.max(ux * ux + uy * uy)))
            if self.numerics.min_separation > 0.0 and self.n:
                self.x = self.x + px
                self.y = self.y + py
                self.travelled += math.sqrt(float(np.max(px * px + py * py)))
            # a non-finite position would be counted as outflow by the next removal
            bad = np.flatnonzero(~(np.isfinite(self.x) & np.isfinite(self.y)))
            if bad.size:
                i = int(bad[0])
                raise SolverError(
                    non_finite_message(self.t, i, self.n, x_old[i], y_old[i], self.thickness[i])
                )
        else:
            self.counters.n_steps += 1
        new_x, new_y = self.emitter.emit(self.t, self.t + dt, self.x, self.y)
        grid_last = self.__dict__.pop("_grid_last", None)  # this step's grid solve, if any
        if new_x.size and grid_last is not None:
            new_x, new_y = self._follow_supply(new_x, new_y, grid_last)
        if new_x.size:
            self._add(new_x, new_y, np.full(new_x.size, self.emitter.particle_volume), self.t + dt)
            self.emitted_volume += new_x.size * self.emitter.particle_volume
            self.at_rest = False
        self.t += dt
        self.prepare()
        return dt

    def advance(self, t_end: float, *, tol: float = 0.0, min_cap: float = 0.0,
                max_steps: int = 1 << 62, max_travel: float = math.inf) -> None:  # fmt: skip
        """Step until ``t_end`` (s), within ``tol`` (s), ``max_steps`` steps at most.

        Each step is capped at ``max(t_end - t, min_cap)``; the run also stops when nothing is
        left to move (:meth:`stop_reason`), and after the step at which :attr:`travelled` (the
        sum of each step's largest particle displacement since the caller reset it, m) reaches
        ``max_travel``. The explicit integrators take these steps in one compiled loop
        (:func:`lavahazard.sph.explicit.advance`); the implicit one step by step.
        :meth:`prepare` must have been called at the current positions.
        """
        if self.numerics.integrator == "implicit":
            self.advance_by_steps(
                t_end, tol=tol, min_cap=min_cap, max_steps=max_steps, max_travel=max_travel
            )
            return
        t_wall = _time.perf_counter()
        with threads_for(self.n):
            self._advance_explicit(t_end, tol, min_cap, max_steps, max_travel)
        self.counters.wall_time_s += _time.perf_counter() - t_wall

    def advance_by_steps(
        self, t_end: float, *, tol: float = 0.0, min_cap: float = 0.0, max_steps: int = 1 << 62,
        max_travel: float = math.inf,
    ) -> None:  # fmt: skip
        """:meth:`advance`, one :meth:`step` at a time (the implicit integrator's way).

        The explicit integrators give the same steps either way; tests that check the state
        after every step (``tests/stability``) run them so.
        """
        taken = 0
        while (
            self.t < t_end - tol
            and taken < max_steps
            and self.travelled < max_travel
            and not self.stopped()
        ):
            self.step(max(t_end - self.t, min_cap))
            taken += 1

    def _explicit_constants(self):
        """The compiled kernels' inputs that do not change during a run (built once)."""
        if getattr(self, "_explicit_args", None) is not None:
            return self._explicit_args
        from .physics.viscosity import EXPONENTIAL, VFT
        from .sph import explicit as ex
        from .sph.terrain_sampling import GRADIENT_SCHEMES

        nm, lava, fx = self.numerics, self.lava, self.effects
        arr = np.zeros(ex.N_NUMERICS)
        arr[ex.NM_C_ADV] = nm.c_adv
        arr[ex.NM_C_DIFF] = nm.c_diff
        arr[ex.NM_WAVE_FACTOR] = KINEMATIC_WAVE_FACTOR
        arr[ex.NM_MAX_DT] = nm.max_dt if nm.max_dt is not None else math.inf
        arr[ex.NM_DT_FLOOR] = self.dt_floor
        arr[ex.NM_MIN_SEPARATION] = nm.min_separation
        arr[ex.NM_REFERENCE_AREA] = nm.particle_spacing**2
        arr[ex.NM_VISCOSITY_SMOOTHING] = nm.viscosity_smoothing
        arr[ex.NM_ETA] = nm.smoothing_factor
        arr[ex.NM_L_MIN] = self.l_min
        arr[ex.NM_L_MAX] = self.l_max
        arr[ex.NM_CELL_MARGIN] = nm.cell_margin
        arr[ex.NM_CELL_FRACTION] = CELL_FRACTION
        arr[ex.NM_REYNOLDS] = REYNOLDS_ADVISORY
        arr[ex.NM_VARIABLE_SMOOTHING] = 1.0 if nm.variable_smoothing else 0.0
        z = self.terrain.elevation[np.isfinite(self.terrain.elevation)]
        arr[ex.NM_RELIEF] = float(z.max() - z.min()) if z.size else 0.0
        law = VFT if lava.viscosity_law == "vft" else EXPONENTIAL
        visc = np.array([law, lava.viscosity, lava.eruption_temperature, lava.viscosity_b,
                         lava.vft_a, lava.vft_b, lava.vft_c], dtype=np.float64)  # fmt: skip
        yld = np.array([lava.yield_strength, lava.eruption_temperature, lava.yield_b,
                        lava.yield_c], dtype=np.float64)  # fmt: skip
        cooling = np.array([lava.density, lava.cooling_heat_capacity, lava.ambient_temperature,
                            lava.emissivity, lava.convective_coefficient,
                            lava.ground_conductivity / lava.ground_layer,
                            lava.solidus_temperature], dtype=np.float64)  # fmt: skip
        self._explicit_args = dict(
            scheme=GRADIENT_SCHEMES[nm.terrain_gradient],
            numerics=arr,
            viscosity_law=visc if fx.temperature_viscosity else None,
            yield_law=yld if (fx.temperature_viscosity and fx.bingham) else None,
            cooling=cooling,
            crust=(
                np.array([lava.crust_cover, lava.crust_cover_decay], dtype=np.float64)
                if fx.crust
                else None
            ),
            heat_kappa=(
                lava.thermal_conductivity / (lava.density * lava.cooling_heat_capacity)
                if fx.heat_diffusion
                else None
            ),
            inertia=lava.gravity if fx.inertia else None,
        )
        return self._explicit_args

    def _advance_explicit(self, t_end, tol, min_cap, max_steps, max_travel=math.inf):
        """Euler or Heun steps in the compiled loop, until ``t_end`` (s) or ``max_steps``."""
        from .sph import explicit as ex

        a = self._explicit_constants()
        nm, lava, fx, em, ta = self.numerics, self.lava, self.effects, self.emitter, self.terrain
        cnt = self.counters
        ic = np.array([cnt.n_steps, cnt.particle_steps, cnt.n_advective_limited,
                       cnt.n_diffusive_limited, cnt.n_capped, cnt.extra.get("n_frozen", 0)],
                      dtype=np.int64)  # fmt: skip
        fc = np.zeros(ex.N_FLOAT_COUNTERS)
        fc[ex.FC_DT_MIN], fc[ex.FC_DT_MAX], fc[ex.FC_DT_LAST] = cnt.dt_min, cnt.dt_max, cnt.dt_last
        fc[ex.FC_EMITTED] = self.emitted_volume
        fc[ex.FC_OUTFLOW] = self.outflow_volume
        fc[ex.FC_SOLIDIFIED] = self.solidified_volume
        fc[ex.FC_RE_MAX] = self.reynolds["max"]
        fc[ex.FC_RE_SHARE_TIME] = self.reynolds["share_time"]
        fc[ex.FC_TRAVEL] = self.travelled
        info = np.zeros(8)
        times, rates, offsets = em.curves()
        geometry = em.geometry()
        steps0 = cnt.n_steps
        while True:
            c = self.cells
            if c is None or self.n == 0:
                c = build_cell_list(self.x, self.y, 1.0)
            res = ex.advance(
                self.x, self.y, self.volume, self.thickness, self.smoothing, self.ux, self.uy,
                self.temperature if fx.cooling else None,
                self.born if fx.crust else None,
                c.cell_start, c.x_min, c.y_min, c.cell_size, c.n_cx, c.n_cy, self.at_rest,
                ta.elevation, self.grad_x, self.grad_y, ta.closed, self.deposit, self.held_deposit,
                ta.x0, ta.y0, ta.dx, a["scheme"],
                times, rates, offsets, geometry, em.backlog, em.requested,
                em.candidates_x, em.candidates_y, em.candidates_next, em.candidates_filled,
                em.particle_volume, 2.0 * em.spacing, nm.particle_thickness, self.l0,
                lava.eruption_temperature,
                a["numerics"], nm.well_balanced, nm.gradient_correction,
                nm.gradient_form == "adjoint", nm.integrator == "heun",
                fx.rheology, lava.density, lava.gravity, self._mu, self._tau,
                a["viscosity_law"], a["yield_law"], a["cooling"], a["crust"], a["heat_kappa"],
                a["inertia"],
                self.t, t_end, tol, min_cap, max_steps - (int(ic[ex.IC_STEPS]) - steps0),
                max_travel, ic, fc, info,
            )  # fmt: skip
            (self.x, self.y, self.volume, self.thickness, self.smoothing, self.ux, self.uy,
             temperature, born, cells, self.t, status, self.at_rest) = res  # fmt: skip
            if fx.cooling:
                self.temperature = temperature
            if fx.crust:
                self.born = born
            self.cells = CellList(*cells)
            if status == ex.NEED_CANDIDATES:
                em.top_up(int(info[0]), int(info[1]))
                continue
            break
        cnt.n_steps, cnt.particle_steps = int(ic[ex.IC_STEPS]), int(ic[ex.IC_PARTICLE_STEPS])
        cnt.n_advective_limited = int(ic[ex.IC_ADVECTIVE])
        cnt.n_diffusive_limited = int(ic[ex.IC_DIFFUSIVE])
        cnt.n_capped = int(ic[ex.IC_CAPPED])
        if ic[ex.IC_FROZEN]:
            cnt.extra["n_frozen"] = int(ic[ex.IC_FROZEN])
        cnt.dt_min, cnt.dt_max, cnt.dt_last = fc[ex.FC_DT_MIN], fc[ex.FC_DT_MAX], fc[ex.FC_DT_LAST]
        self.emitted_volume = float(fc[ex.FC_EMITTED])
        self.outflow_volume = float(fc[ex.FC_OUTFLOW])
        self.solidified_volume = float(fc[ex.FC_SOLIDIFIED])
        self.travelled = float(fc[ex.FC_TRAVEL])
        r = self.reynolds
        if fc[ex.FC_RE_MAX] > r["max"]:
            r.update(
                max=float(fc[ex.FC_RE_MAX]), t=float(fc[ex.FC_RE_T]), x=float(fc[ex.FC_RE_X]),
                y=float(fc[ex.FC_RE_Y]), thickness=float(fc[ex.FC_RE_H]),
                speed=float(fc[ex.FC_RE_SPEED]),
            )  # fmt: skip
        r["share_time"] = float(fc[ex.FC_RE_SHARE_TIME])
        if status == ex.NON_FINITE:
            raise SolverError(non_finite_message(self.t, int(info[1]), int(info[0]), *info[2:5]))
        if status == ex.RUNAWAY:
            self._raise_runaway(*info[:5])
        if status == ex.DT_COLLAPSE:
            which = "diffusive" if info[1] else "advective"
            raise SolverError(
                f"time step collapsed to {info[0]:.3e} s (floor {self.dt_floor:.3e} s) "
                f"at t = {self.t:.6g} s: "
                f"the {which} limit at particle ({info[2]:.2f}, {info[3]:.2f}) m with thickness "
                f"{info[4]:.3g} m, speed {info[5]:.3g} m/s; "
                "raise the viscosity or the particle spacing, or set [numerics] min_dt"
            )

    def _raise_runaway(self, speed, bound, x, y, thickness):
        from .sph.explicit import RUNAWAY_FACTOR

        raise SolverError(
            f"a particle ran away at t = {self.t:.6g} s: {speed:.3g} m/s at "
            f"({x:.2f}, {y:.2f}) m (thickness {thickness:.3g} m), beyond "
            f"{RUNAWAY_FACTOR:g} times the scene's inviscid bound ({bound:.3g} m/s "
            "in all): the lubrication law or the step failed there; for a runny lava add "
            "'inertia' to [physics] effects, else lower [numerics] cfl or c_diff"
        )

    def _follow_supply(self, x, y, grid_last):
        """Move particles emitted during a grid implicit step as the supply they carry moved.

        Lava erupted at a time uniform in the step travelled for the rest of it: each new
        particle moves by a uniform random fraction of the step's displacement at its vent point.
        ``grid_last`` is what the step's solve left: the operator, the faces' volumes, the start
        and end heights, the kernel radius (m) the new particles follow with and the
        transport's keyword arguments (``floor``, ``min_substep``, ``subcell``).
        """
        from .lubrication_grid import transport

        op, moved, h_start, h_end, rad, paths = grid_last
        to_x, to_y = transport(op, x, y, np.full(x.size, rad), moved, h_start, h_end, **paths)
        f = self.emitter.rng.random(x.size)
        return x + f * (to_x - x), y + f * (to_y - y)

    def stop_reason(self) -> str | None:
        """Why the run can end early, or None.

        No lava left, or all of it at rest, and no vent erupting.
        """
        if self.emitter.active(self.t):
            return None
        if self.n == 0:
            return "no active lava left (all frozen or flowed out) and no vent erupting"
        if self.at_rest:
            return "all lava at rest (held by its yield strength) and no vent erupting"
        return None

    def stopped(self) -> bool:
        """True when the run can end early (see :meth:`stop_reason`)."""
        return self.stop_reason() is not None
