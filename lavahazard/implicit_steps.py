"""The implicit integrator's steps, one at a time: the grid step, and its result applied.

``[numerics] integrator = "implicit"``: each step, :class:`lavahazard.grid_step.GridStep`
solves the lava's heights on a background grid and returns what the step produced
(:class:`lavahazard.grid_step.GridStepResult`); :meth:`ImplicitSteps.step` applies it to the
solver's state, in the order of an explicit step (:mod:`lavahazard.solver`): the lubrication
law's range, the ``inertia`` relaxation, heat, freezing, the moves and the separation push,
then the vents' new particles, placed by the lava the solve erupted. The explicit
integrators do the same inside their compiled loop (:mod:`lavahazard.explicit_steps`).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import helper_thread
from .errors import SolverError, non_finite_message
from .grid_step import GridStep
from .sph.motion import inertial_velocity

__all__ = ["ImplicitSteps"]


class ImplicitSteps:
    """The implicit integrator's steps of a solver's state.

    Attributes
    ----------
    grid : lavahazard.grid_step.GridStep
        The step on the background grid, with its step controller (what a checkpoint keeps).
    """

    def __init__(self):
        self.grid = GridStep()

    def proposed_step(self, s):
        """The length (s) the next step of ``s`` tries first, or None before the controller has one.

        A rejected try makes the step shorter, never longer; the driver uses it to record the
        maps before a step that would pass the next record time rather than shorten that step
        (:meth:`lavahazard.solver.SPHSolver.advance`).
        """
        if not s.n:
            return _emission_limit(s)
        return self.grid.proposed_step(s)

    def step(self, s, dt_cap: float) -> float:
        """Advance the solver ``s`` by one implicit step no longer than ``dt_cap`` (s).

        Returns the step taken (s). The state must be prepared at the current positions
        (:meth:`lavahazard.solver.SPHSolver.prepare`); it is prepared again at the new ones.
        """
        fx = s.effects
        dt = min(dt_cap, _emission_limit(s))
        res = None
        if s.n:
            # a non-finite particle would reach the sparse solve, which fails without saying where
            _check_finite(s, s.x, s.y, s.volume, s.thickness, "volume or thickness")
            res = self.grid.step(s, dt_cap)
            ux, uy, mob, dt = res.ux, res.uy, res.mob, res.dt
            _check_finite(s, s.x, s.y, ux, uy)
            if fx.inertia:
                ux, uy = inertial_velocity(
                    *res.gradient, mob, s.ux, s.uy, dt, s.lava.gravity,
                    np.empty(s.n), np.empty(s.n),
                )  # fmt: skip
            else:  # the lubrication law's range (the advisory)
                s.reynolds.track(s, *res.flow_velocity, mob, dt)
            s.at_rest = fx.bingham and not np.any(mob > 0.0)
            if fx.cooling:
                _heat(s, dt, ux, uy, res.thickness)
            px, py = res.push
            if fx.solidification:
                ux, uy, mob, px, py = _freeze(s, mob, (ux, uy, mob, px, py))
            _count(s.counters, s.n, dt)
            x_old, y_old = s.x, s.y
            if s.n:
                s.ux, s.uy = ux, uy
                s.x = s.x + dt * ux + px
                s.y = s.y + dt * uy + py
                s.travelled += dt * math.sqrt(float(np.max(ux * ux + uy * uy)))
                s.travelled += math.sqrt(float(np.max(px * px + py * py)))
            # a non-finite position would be counted as outflow by the next removal
            _check_finite(s, x_old, y_old, s.x, s.y)
        else:
            s.counters.n_steps += 1
        if res is None:  # no lava yet: the vents' particles go on the vents
            new_x, new_y = s.emitter.emit(s.t, s.t + dt, s.x, s.y)
        else:  # the grid solve carried their lava through the step
            new_x, new_y = self.grid.new_particles(s, s.t, s.t + dt, res.supply)
        if new_x.size:
            s.add_particles(new_x, new_y, np.full(new_x.size, s.emitter.particle_volume), s.t + dt)
            s.emitted_volume += new_x.size * s.emitter.particle_volume
            s.at_rest = False
        s.t += dt
        s.prepare()
        return dt


def _emission_limit(s):
    """Longest step (s) that emits at most about one particle per vent (inf with lava)."""
    if s.n:
        # the grid solve feeds the vents' supply in and new particles follow it
        return math.inf
    # The grid solve's first step, with no lava yet to solve for, emits one particle per vent
    # as the explicit integrators do: the particles of a step with no solve stay where they are
    # born, and 64 of them piled 7.4 m of lava on a 5 m vent (the cliff hard case,
    # tests/stability) where its steady current is 4.7 m thick. The step is the time the curve
    # takes to erupt them, not their volume over the rate at its start, which is unbounded on a
    # curve that opens at zero rate (the whole stretch to the next record in one step, all its
    # lava born on the vent).
    volume = s.emitter.particle_volume
    return min((v.time_to_volume(s.t, volume) for v in s.emitter.vents), default=math.inf)


def _check_finite(s, x, y, a, b, what="velocity"):
    """Raise :class:`lavahazard.SolverError` at the first particle whose ``a`` or ``b`` is NaN/inf.

    ``x, y`` (m) are the positions the message gives; ``what`` names the quantity.
    """
    bad = np.flatnonzero(~(np.isfinite(a) & np.isfinite(b)))
    if bad.size:
        i = int(bad[0])
        raise SolverError(non_finite_message(s.t, i, s.n, x[i], y[i], s.thickness[i], what))


def _count(c, n, dt):
    """Count one step of ``dt`` (s) over ``n`` particles in the counters ``c``."""
    c.n_steps += 1
    c.particle_steps += n
    c.dt_min = min(c.dt_min, dt)
    c.dt_max = max(c.dt_max, dt)
    c.dt_last = dt


def _heat(s, dt, ux, uy, thickness):
    """Heat exchange between neighbours, then surface and basal losses, over ``dt`` (s).

    ``ux, uy`` (m s-1) is the step's velocity, which opens the crust (effect ``crust``); the
    surface and basal losses see the columns' ``thickness`` (m).
    """
    fx, lava = s.effects, s.lava
    if fx.heat_diffusion:
        from .sph.conduction import conduct

        kappa = lava.thermal_conductivity / (lava.density * lava.cooling_heat_capacity)
        s.temperature = conduct(
            s.x, s.y, s.volume, s.thickness, s.smoothing, s.temperature, s.cells, dt, kappa
        )
    from .physics.thermal import cool

    constants = (
        lava.density, lava.cooling_heat_capacity, lava.ambient_temperature, lava.emissivity,
        lava.convective_coefficient, lava.ground_conductivity / lava.ground_layer,
    )  # fmt: skip
    # per particle: thickness, temperature, the output (in place), and the crust's age and speed
    columns = [thickness, s.temperature, s.temperature]
    crust = ()
    if fx.crust:
        columns += [s.t - s.born, np.hypot(ux, uy)]
        crust = (lava.crust_constants,)

    def run(part):
        th, t, out, *age_speed = (c[part] for c in columns)
        cool(th, t, dt, *constants, out, *age_speed, *crust)

    # each particle cools on its own: half of them on the helper thread, the same arithmetic
    helper = helper_thread() if s.n >= SPLIT_COOLING else None
    if helper is None:
        run(slice(None))
        return
    half = s.n // 2
    later = helper.submit(run, slice(half, None))
    run(slice(0, half))
    later.result()


#: From this many particles :func:`_heat` cools half of them on the helper thread.
SPLIT_COOLING = 1000


def _freeze(s, mob, extra):
    """Freeze into the terrain the particles colder than the solidus or held by their yield.

    A particle is held when its mobility ``mob`` is 0 (effect ``bingham``). Returns ``extra``
    (a tuple of arrays per particle) for the particles left.
    """
    fx = s.effects
    frozen = np.zeros(s.n, dtype=np.bool_)
    if fx.cooling:
        frozen |= s.temperature < s.lava.solidus_temperature
    if fx.bingham:
        frozen |= mob <= 0.0
    if not frozen.any():
        return extra
    from .sph.deposition import deposit_particles, freeze_into_terrain
    from .sph.terrain_sampling import GRADIENT_SCHEMES

    ta = s.terrain
    freeze_into_terrain(
        s.x[frozen], s.y[frozen], s.volume[frozen], s.smoothing[frozen],
        ta.elevation, s.grad_x, s.grad_y, ta.closed, s.deposit, ta.x0, ta.y0, ta.dx,
        GRADIENT_SCHEMES[s.numerics.terrain_gradient],
    )  # fmt: skip
    s.solidified_volume += float(s.volume[frozen].sum())
    if s.held_deposit is not None:
        # the part of the deposit the yield strength froze above the solidus (stopping.py)
        held = frozen & (mob <= 0.0)
        if fx.cooling:
            held &= s.temperature >= s.lava.solidus_temperature
        if held.any():
            deposit_particles(
                s.x[held], s.y[held], s.volume[held], s.smoothing[held],
                ta.closed, ta.x0, ta.y0, ta.dx, s.held_deposit,
            )  # fmt: skip
    s.counters.extra["n_frozen"] = s.counters.extra.get("n_frozen", 0) + int(frozen.sum())
    return s.keep(~frozen, extra)
