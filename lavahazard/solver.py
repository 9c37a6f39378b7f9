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
for many steps through :class:`lavahazard.explicit_steps.ExplicitSteps`; the implicit
integrator takes them one at a time (:class:`lavahazard.implicit_steps.ImplicitSteps`): its
grid step (:class:`lavahazard.grid_step.GridStep`) reads the state and returns what the step
produced, and the step object applies it (heat, freezing, the moves, the new particles). The
solver holds the state, one integrator object (:attr:`SPHSolver.steps`) and the lubrication
law's range (:class:`lavahazard.lubrication_range.LubricationRange`). Each loop over
particles or cells is a Numba kernel of :mod:`lavahazard.sph`, :mod:`lavahazard.physics` or
:mod:`lavahazard.lubrication_grid`.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ._jit import threads_for
from .effects import Effects
from .explicit_steps import ExplicitSteps
from .implicit_steps import ImplicitSteps
from .lubrication_range import LubricationRange
from .scenario import parameters
from .sph.density import column_thickness
from .sph.motion import surface_gradient
from .sph.neighbours import CELL_FRACTION, build_cell_list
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

    @property
    def crust_constants(self) -> np.ndarray:
        """The crust cover's ``f_c`` and ``a`` (s m-1), ``crust_cover`` and ``crust_cover_decay``.

        What :func:`lavahazard.physics.thermal.cool` takes with the ``crust`` effect
        (:mod:`lavahazard.physics.crust`).
        """
        return np.array([self.crust_cover, self.crust_cover_decay], dtype=np.float64)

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
#: (:meth:`lavahazard.grid_step.GridStep._push`). At 0.45, the first 2.5 days of the crusted
#: ten-day scene (Picard step) crowded 24 particles within 2 m at the cone's foot (SPH
#: thickness 113 m, the grid's 10 m cells 33 m); at 0.9 the thickest particle was 20 m and the
#: thickest cell 16 m.
MIN_SEPARATION_GRID_IMPLICIT = 0.9


#: A record time counts as reached within this share of the stretch's end time (s per s): the
#: round-off of a sum of steps, not a time a user would see.
RECORD_TOLERANCE = 1e-12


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


_BASE_FIELDS = ("x", "y", "volume", "thickness", "smoothing", "ux", "uy")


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
        self.reynolds = LubricationRange()
        self.cells = None
        # the integrator: the implicit steps (lavahazard.implicit_steps) or the explicit loop
        # (lavahazard.explicit_steps)
        implicit = numerics.integrator == "implicit"
        self.steps = ImplicitSteps() if implicit else ExplicitSteps()
        # the viscosity (Pa s) and yield strength (Pa) at the eruption temperature
        self.mu0 = np.array([lava.viscosity], dtype=np.float64)
        self.tau0 = np.array([lava.yield_strength if fx.bingham else 0.0], dtype=np.float64)
        for name in self._fields:
            setattr(self, name, np.empty(0))
        if initial is not None and len(initial[0]):
            ix, iy, iv = (np.asarray(a, dtype=np.float64) for a in initial)
            self.add_particles(ix, iy, iv)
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

    def add_particles(self, px, py, pv, born=0.0):
        """Append particles at rest at the eruption temperature, surfaces born at ``born`` (s).

        ``px, py`` (m) and ``pv`` (m3) are their positions and volumes; call :meth:`prepare`
        before the next step.
        """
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

    def add_body(self, px, py, pv):
        """Place a body of lava at rest now: particles at ``px, py`` (m) of volumes ``pv`` (m3).

        Counted as erupted (and initial) volume; the state is prepared for the next step.
        """
        self.add_particles(px, py, pv, self.t)
        volume = float(np.sum(pv))
        self.initial_volume += volume
        self.emitted_volume += volume
        self.at_rest = False  # new lava may move
        self.prepare()

    def set_terrain(self, terrain: TerrainArrays):
        """Flow on new terrain arrays from now on (another component changed the topography).

        Lava held by its yield strength may move on the new slopes; lava now on closed nodes
        leaves as outflow.
        """
        self.terrain = terrain
        self.grad_x, self.grad_y = terrain_gradient(
            terrain.elevation, terrain.dx, self.numerics.terrain_gradient
        )
        if isinstance(self.steps, ExplicitSteps):
            self.steps = ExplicitSteps()  # its cached constants include the terrain's relief
        self.at_rest = False
        self.prepare()

    def keep(self, mask, extra=()):
        """Keep the particles where ``mask`` is true; return ``extra`` (arrays) masked alike."""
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
            self.keep(~out)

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

    def terrain_at(self, x, y):
        """Terrain elevation (m) and gradient (1) at points ``(x, y)`` (m): ``(z, gx, gy)``."""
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

    def rheology_arrays(self):
        """Viscosity and yield strength, per particle when they follow temperature."""
        fx, lava = self.effects, self.lava
        if not fx.temperature_viscosity:
            return self.mu0, self.tau0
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
        tau = self.tau0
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

    def surface_mobility(self, terrain):
        """The particles' mobility (m s-1) on their SPH free surface (the cell list current).

        ``terrain`` is ``(z, gx, gy)`` at the particles (:meth:`terrain_at`). For laws whose
        mobility depends on the slope (Bingham).
        """
        nm = self.numerics
        lava = self.lava
        n = self.n
        tz, tgx, tgy = terrain
        gx, gy, mob = np.empty(n), np.empty(n), np.empty(n)
        px, py = np.empty(n), np.empty(n)
        mu, tau = self.rheology_arrays()
        surface_gradient(
            self.x, self.y, self.volume, self.thickness, self.smoothing, tz, tgx, tgy,
            *self._cell_args(), nm.well_balanced, nm.gradient_correction,
            nm.gradient_form == "adjoint", gx, gy, self.effects.rheology, lava.density,
            lava.gravity, mu, tau, mob, 0.0, nm.particle_spacing**2, px, py,
        )  # fmt: skip
        return mob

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
            dt = self.steps.step(self, dt_cap)
        self.counters.wall_time_s += _time.perf_counter() - t_wall
        return dt

    def advance(self, t_end: float, *, tol: float = 0.0, min_cap: float = 0.0,
                max_steps: int = 1 << 62, max_travel: float = math.inf,
                record_by: float | None = None) -> bool:  # fmt: skip
        """Step until ``t_end`` (s), within ``tol`` (s), ``max_steps`` steps at most.

        Each step is capped at ``max(t_end - t, min_cap)``; the run also stops when nothing is
        left to move (:meth:`stop_reason`), and after the step at which :attr:`travelled` (the
        sum of each step's largest particle displacement since the caller reset it, m) reaches
        ``max_travel``. The explicit integrators take these steps in one compiled loop
        (:func:`lavahazard.sph.explicit.advance`); the implicit one step by step.
        :meth:`prepare` must have been called at the current positions.

        ``record_by`` (s), the time by which the caller must record the state: the call
        returns True once a record is due, at a state no later than ``record_by``. A step whose
        length is known before it is taken (the implicit integrator's,
        ``steps.proposed_step``) and would pass ``record_by`` is left for the next call, so
        that the record falls on the step end before it rather than the step being shortened
        to land on ``record_by``; the first step of a call that would pass it, and a step of
        unknown length (the explicit integrators', a fraction of a second), end on it.
        """
        if record_by is not None and record_by >= t_end:
            record_by = None
        if self.numerics.integrator == "implicit":
            return self.advance_by_steps(
                t_end, tol=tol, min_cap=min_cap, max_steps=max_steps, max_travel=max_travel,
                record_by=record_by,
            )  # fmt: skip
        t_wall = _time.perf_counter()
        if record_by is not None:  # the compiled loop ends on the record time
            t_end, tol = record_by, RECORD_TOLERANCE * t_end
            min_cap = tol
        with threads_for(self.n):
            self.steps.advance(self, t_end, tol, min_cap, max_steps, max_travel)
        self.counters.wall_time_s += _time.perf_counter() - t_wall
        return record_by is not None and self.t >= t_end - tol

    def advance_by_steps(
        self, t_end: float, *, tol: float = 0.0, min_cap: float = 0.0, max_steps: int = 1 << 62,
        max_travel: float = math.inf, record_by: float | None = None,
    ) -> bool:  # fmt: skip
        """:meth:`advance`, one :meth:`step` at a time (the implicit integrator's way).

        The explicit integrators give the same steps either way; tests that check the state
        after every step (``tests/stability``) run them so.
        """
        taken = 0
        tol_record = RECORD_TOLERANCE * t_end
        while (
            self.t < t_end - tol
            and taken < max_steps
            and self.travelled < max_travel
            and not self.stopped()
        ):
            cap = max(t_end - self.t, min_cap)
            if record_by is not None:
                if self.t >= record_by - tol_record:
                    return True
                proposed = self.steps.proposed_step(self)
                if taken and proposed is not None and self.t + proposed > record_by:
                    return True  # record here, before the step that would pass record_by
                cap = min(cap, max(record_by - self.t, tol_record))
            self.step(cap)
            taken += 1
        return record_by is not None and self.t >= record_by - tol_record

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
