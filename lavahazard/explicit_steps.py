"""The explicit integrators' steps (Euler and Heun) in one compiled loop.

``[numerics] integrator = "euler"`` or ``"heun"``: :meth:`ExplicitSteps.advance` hands the
solver's state to :func:`lavahazard.sph.explicit.advance`, which takes every step until the
time asked (or a step count, or a travelled distance) without returning to Python: the
removal of lava that left the raster, the cell list, the heights, the velocities, the effects,
the adaptive step and the vents' emission, as :mod:`lavahazard.solver` describes. It returns
when done, or to top up the vents' candidate positions, and this object writes the counters
and the solver's state back. It keeps only the loop's constant inputs, built once.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import SolverError, non_finite_message
from .lubrication_range import REYNOLDS_ADVISORY
from .sph.motion import KINEMATIC_WAVE_FACTOR
from .sph.neighbours import CELL_FRACTION, CellList, build_cell_list

__all__ = ["ExplicitSteps"]


class ExplicitSteps:
    """Euler or Heun steps of a solver's state in the compiled loop."""

    def __init__(self):
        self._constants = None

    def constants(self, s):
        """The compiled loop's inputs that do not change during a run (built once)."""
        if self._constants is not None:
            return self._constants
        from .physics.viscosity import EXPONENTIAL, VFT
        from .sph import explicit as ex
        from .sph.terrain_sampling import GRADIENT_SCHEMES

        nm, lava, fx = s.numerics, s.lava, s.effects
        arr = np.zeros(ex.N_NUMERICS)
        arr[ex.NM_C_ADV] = nm.c_adv
        arr[ex.NM_C_DIFF] = nm.c_diff
        arr[ex.NM_WAVE_FACTOR] = KINEMATIC_WAVE_FACTOR
        arr[ex.NM_MAX_DT] = nm.max_dt if nm.max_dt is not None else math.inf
        arr[ex.NM_DT_FLOOR] = s.dt_floor
        arr[ex.NM_MIN_SEPARATION] = nm.min_separation
        arr[ex.NM_REFERENCE_AREA] = nm.particle_spacing**2
        arr[ex.NM_VISCOSITY_SMOOTHING] = nm.viscosity_smoothing
        arr[ex.NM_ETA] = nm.smoothing_factor
        arr[ex.NM_L_MIN] = s.l_min
        arr[ex.NM_L_MAX] = s.l_max
        arr[ex.NM_CELL_MARGIN] = nm.cell_margin
        arr[ex.NM_CELL_FRACTION] = CELL_FRACTION
        arr[ex.NM_REYNOLDS] = REYNOLDS_ADVISORY
        arr[ex.NM_VARIABLE_SMOOTHING] = 1.0 if nm.variable_smoothing else 0.0
        z = s.terrain.elevation[np.isfinite(s.terrain.elevation)]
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
        self._constants = dict(
            scheme=GRADIENT_SCHEMES[nm.terrain_gradient],
            numerics=arr,
            viscosity_law=visc if fx.temperature_viscosity else None,
            yield_law=yld if (fx.temperature_viscosity and fx.bingham) else None,
            cooling=cooling,
            crust=lava.crust_constants if fx.crust else None,
            heat_kappa=(
                lava.thermal_conductivity / (lava.density * lava.cooling_heat_capacity)
                if fx.heat_diffusion
                else None
            ),
            inertia=lava.gravity if fx.inertia else None,
        )
        return self._constants

    def proposed_step(self, s):
        """None: an explicit step's length is known only once its velocities are (the step)."""
        return None

    def step(self, s, dt_cap: float) -> float:
        """One Euler or Heun step of the state ``s``, at most ``dt_cap`` (s); the step taken (s)."""
        t0 = s.t
        self.advance(s, t0 + dt_cap, 0.0, 0.0, 1)
        return s.t - t0

    def advance(self, s, t_end, tol, min_cap, max_steps, max_travel=math.inf):
        """Euler or Heun steps of the state ``s`` in the compiled loop.

        Until ``t_end`` (s) or ``max_steps`` (see :meth:`lavahazard.solver.SPHSolver.advance`).
        """
        from .sph import explicit as ex

        a = self.constants(s)
        nm, lava, fx, em, ta = s.numerics, s.lava, s.effects, s.emitter, s.terrain
        cnt = s.counters
        ic = np.array([cnt.n_steps, cnt.particle_steps, cnt.n_advective_limited,
                       cnt.n_diffusive_limited, cnt.n_capped, cnt.extra.get("n_frozen", 0)],
                      dtype=np.int64)  # fmt: skip
        fc = np.zeros(ex.N_FLOAT_COUNTERS)
        fc[ex.FC_DT_MIN], fc[ex.FC_DT_MAX], fc[ex.FC_DT_LAST] = cnt.dt_min, cnt.dt_max, cnt.dt_last
        fc[ex.FC_EMITTED] = s.emitted_volume
        fc[ex.FC_OUTFLOW] = s.outflow_volume
        fc[ex.FC_SOLIDIFIED] = s.solidified_volume
        fc[ex.FC_RE_MAX] = s.reynolds.max
        fc[ex.FC_RE_SHARE_TIME] = s.reynolds.share_time
        fc[ex.FC_TRAVEL] = s.travelled
        info = np.zeros(8)
        times, rates, offsets = em.curves()
        geometry = em.geometry()
        steps0 = cnt.n_steps
        while True:
            c = s.cells
            if c is None or s.n == 0:
                c = build_cell_list(s.x, s.y, 1.0)
            res = ex.advance(
                s.x, s.y, s.volume, s.thickness, s.smoothing, s.ux, s.uy,
                s.temperature if fx.cooling else None,
                s.born if fx.crust else None,
                c.cell_start, c.x_min, c.y_min, c.cell_size, c.n_cx, c.n_cy, s.at_rest,
                ta.elevation, s.grad_x, s.grad_y, ta.closed, s.deposit, s.held_deposit,
                ta.x0, ta.y0, ta.dx, a["scheme"],
                times, rates, offsets, geometry, em.backlog, em.requested,
                em.candidates_x, em.candidates_y, em.candidates_next, em.candidates_filled,
                em.particle_volume, 2.0 * em.spacing, nm.particle_thickness, s.l0,
                lava.eruption_temperature,
                a["numerics"], nm.well_balanced, nm.gradient_correction,
                nm.gradient_form == "adjoint", nm.integrator == "heun",
                fx.rheology, lava.density, lava.gravity, s.mu0, s.tau0,
                a["viscosity_law"], a["yield_law"], a["cooling"], a["crust"], a["heat_kappa"],
                a["inertia"],
                s.t, t_end, tol, min_cap, max_steps - (int(ic[ex.IC_STEPS]) - steps0),
                max_travel, ic, fc, info,
            )  # fmt: skip
            (s.x, s.y, s.volume, s.thickness, s.smoothing, s.ux, s.uy,
             temperature, born, cells, s.t, status, s.at_rest) = res  # fmt: skip
            if fx.cooling:
                s.temperature = temperature
            if fx.crust:
                s.born = born
            s.cells = CellList(*cells)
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
        s.emitted_volume = float(fc[ex.FC_EMITTED])
        s.outflow_volume = float(fc[ex.FC_OUTFLOW])
        s.solidified_volume = float(fc[ex.FC_SOLIDIFIED])
        s.travelled = float(fc[ex.FC_TRAVEL])
        s.reynolds.keep(*(fc[k] for k in (ex.FC_RE_MAX, ex.FC_RE_T, ex.FC_RE_X, ex.FC_RE_Y,
                                           ex.FC_RE_H, ex.FC_RE_SPEED)))  # fmt: skip
        s.reynolds.share_time = float(fc[ex.FC_RE_SHARE_TIME])
        if status == ex.NON_FINITE:
            raise SolverError(non_finite_message(s.t, int(info[1]), int(info[0]), *info[2:5]))
        if status == ex.RUNAWAY:
            _raise_runaway(s.t, *info[:5])
        if status == ex.DT_COLLAPSE:
            which = "diffusive" if info[1] else "advective"
            raise SolverError(
                f"time step collapsed to {info[0]:.3e} s (floor {s.dt_floor:.3e} s) "
                f"at t = {s.t:.6g} s: "
                f"the {which} limit at particle ({info[2]:.2f}, {info[3]:.2f}) m with thickness "
                f"{info[4]:.3g} m, speed {info[5]:.3g} m/s; "
                "raise the viscosity or the particle spacing, or set [numerics] min_dt"
            )


def _raise_runaway(t, speed, bound, x, y, thickness):
    from .sph.explicit import RUNAWAY_FACTOR

    raise SolverError(
        f"a particle ran away at t = {t:.6g} s: {speed:.3g} m/s at "
        f"({x:.2f}, {y:.2f}) m (thickness {thickness:.3g} m), beyond "
        f"{RUNAWAY_FACTOR:g} times the scene's inviscid bound ({bound:.3g} m/s "
        "in all): the lubrication law or the step failed there; for a runny lava add "
        "'inertia' to [physics] effects, else lower [numerics] cfl or c_diff"
    )
