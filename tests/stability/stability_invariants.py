"""The invariants every hard case keeps, checked after every step, and the physical bounds.

A hard case runs its scene through :func:`lavahazard.simulate` inside a :class:`StepWatch`,
which wraps :meth:`lavahazard.solver.SPHSolver.step` for the length of the run (the solver
advancing one step at a time, :meth:`~lavahazard.solver.SPHSolver.advance_by_steps`) and checks,
after every step of every solver built meanwhile:

* **finite**: no NaN or inf in any particle array (positions, volumes, thickness, smoothing
  length, velocity); volumes, thickness and smoothing lengths are positive;
* **budget**: ``emitted = active + outflow (+ solidified)`` to 1e-12 relative, both as the
  solver reports it (``volume_error()``) and recomputed here from its volumes; the emitted
  and outflow volumes never decrease;
* **place**: no particle outside the raster, none whose nearest node is closed (nodata, sea);
* **speed**: the largest particle speed stays below the physical bound the test derives
  from its scene (see :func:`physical_speed_bound`);
* **thickness**: where the test derives a largest physical thickness, no particle is thicker;
* **time step**: ``0 < dt <= dt_cap``; for the explicit integrators (Euler, Heun),
  ``dt <= C_diff min_i l_i^2 / D_i`` over the particles of the step, ``D_i = M_i h_i`` with the
  documented mobility (``docs/physics.md``, ``M = rho g h^2 / (3 mu) cos^4(theta)``),
  recomputed here from the state before the step; and, for explicit Euler,
  ``dt max_i |u_i| <= C_adv max_i l_i`` (a necessary form of the advective limit
  ``dt <= C_adv l_i / |u_i|``). These are the explicit steps' stability limits; the implicit
  integrator's steps go past them by design (its accuracy controller picks them), so for it
  the physical bounds below are what the step must keep;
* **termination**: at most ``max_steps`` steps, so that a time step that collapses without
  an error fails the test instead of hanging it (each test also has a pytest timeout).

After the run, :func:`check_outputs` checks the dataset: every raster output finite (the
arrival time NaN exactly where lava never came) and the budget attribute within 1e-12.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

import lavahazard as lh
from lavahazard.solver import SPHSolver

BUDGET_TOLERANCE = 1e-12
DENSITY = 2500.0  # kg m-3, the scenario default
GRAVITY = 9.81  # m s-2

_PARTICLE_ARRAYS = ("x", "y", "volume", "thickness", "smoothing", "ux", "uy")


# ------------------------------------------------------------------------------------------
# Physical bounds
# ------------------------------------------------------------------------------------------


def lubrication_speed(thickness, sin_slope, viscosity, density=DENSITY, gravity=GRAVITY):
    """Lubrication (viscous terminal) speed ``rho g h^2 sin(theta) / (3 mu)`` (m s-1).

    The depth-averaged speed of a layer of thickness ``h`` sheared by gravity along a surface
    of angle ``theta`` (Huppert 1982; Griffiths 2000). With ``h`` the column's vertical
    thickness it bounds the along-surface speed (the thickness normal to the bed,
    ``h cos(theta)``, is smaller) and so the horizontal particle speed too. Inertia only
    delays reaching it: it bounds the speed with or without inertia.
    """
    return density * gravity * thickness**2 * sin_slope / (3.0 * viscosity)


def inviscid_speed(thickness, relief, gravity=GRAVITY):
    """Largest speed of an inviscid shallow flow, ``2 sqrt(g h) + sqrt(2 g relief)`` (m s-1).

    A column of thickness ``h`` released at rest spreads no faster than the front of Ritter's
    dam break, ``2 sqrt(g h)`` (the Riemann invariant ``u + 2 sqrt(g h)`` of the shallow-water
    equations; Ritter 1892, Whitham 1974 sec. 13.10), and a parcel gains at most the free-fall
    speed ``sqrt(2 g relief)`` falling through the bed's whole relief. Viscosity only slows the
    flow: this bounds the speed whatever the viscosity, with or without inertia. (The free fall
    from the highest free surface alone, ``sqrt(2 g (H + h))``, does not: a dam break's front
    outruns it.)
    """
    return 2.0 * math.sqrt(gravity * thickness) + math.sqrt(2.0 * gravity * relief)


def physical_speed_bound(thickness, viscosity, relief, density=DENSITY, gravity=GRAVITY):
    """The speed bound of a scene whose columns are at most ``thickness`` thick (m s-1).

    The smaller of the lubrication speed of the thickest column on the steepest possible free
    surface, a vertical one (:func:`lubrication_speed` with ``sin(theta) = 1``: fronts and
    released bodies' walls may be that steep), and :func:`inviscid_speed` over the bed's
    ``relief`` (highest minus lowest open node, m). Both are upper bounds of the physical speed,
    the first in the viscous regime, the second in any.
    """
    return min(
        lubrication_speed(thickness, 1.0, viscosity, density, gravity),
        inviscid_speed(thickness, relief, gravity),
    )


def vent_thickness(
    rate, viscosity, vent_radius, reach, bed_slope=0.0, density=DENSITY, gravity=GRAVITY
):
    """Thickness (m) over a vent of radius ``vent_radius`` feeding an axisymmetric viscous current.

    Steady lubrication flux through a circle of radius ``r``,
    ``Q(r) = 2 pi r (rho g h^3 / 3 mu) (-dh/dr)``, with ``Q(r) = Q r^2 / r_v^2`` inside the vent
    (lava appears uniformly over its disc) and ``Q`` outside, integrates from the front
    (``h = 0`` at ``r = reach``) to the vent's centre into

    ``h^4 = (3 mu Q / (pi rho g)) (1 + 2 ln(reach / r_v))``.

    On flat ground that is the thickest the lava gets; a slope drains it faster. On a bed of
    angle ``theta`` the law holds for the thickness normal to the bed (the solver's mobility
    carries ``cos^4(theta)``, :mod:`lavahazard.physics.rheology`), so a column's vertical
    thickness is up to ``1 / cos(theta)`` times more: ``bed_slope`` is the steepest
    ``tan(theta)`` under the lava (:func:`steepest_slope`). ``reach`` is the farthest the front
    can be (the raster's extent).
    """
    scale = 3.0 * viscosity * rate / (math.pi * density * gravity)
    flat = (scale * (1.0 + 2.0 * math.log(max(reach / vent_radius, 1.0)))) ** 0.25
    return flat * math.sqrt(1.0 + bed_slope**2)


def steepest_slope(grid):
    """Steepest bed slope ``tan(theta)`` of a grid as the solver sees it (centred differences).

    Nodata nodes take their nearest open node's elevation, as in
    :func:`lavahazard.terrain.terrain_arrays`.
    """
    ta = lh.terrain.terrain_arrays(grid)
    gy, gx = np.gradient(ta.elevation, ta.dx)
    return float(np.max(np.hypot(gx, gy)[~ta.closed]))


def viscosity_from_temperature(temperature, lava):
    """Viscosity (Pa s) of lava at ``temperature`` (K), the scenario's law written out in NumPy.

    Exponential: ``mu = mu_e exp(b (T_e - T))``, ``mu_e`` at the eruption temperature ``T_e``;
    VFT: ``log10 mu = A + B / (T - C)``, with ``T - C`` at least 1 K.
    """
    t = np.asarray(temperature, dtype=float)
    if lava.viscosity_law == "vft":
        return 10.0 ** (lava.vft_a + lava.vft_b / np.maximum(t - lava.vft_c, 1.0))
    return lava.viscosity * np.exp(lava.viscosity_b * (lava.eruption_temperature - t))


class InviscidFromThickestColumn:
    """Speed bound that follows the state: :func:`inviscid_speed` of the thickest column so far.

    For a flow whose thickness no lubrication argument bounds (with inertia, lava piles up at a
    vent until it has accelerated away): the bound uses the largest particle thickness the run
    has had up to this step. Pass an instance as the ``speed_bound`` of :class:`StepWatch`.
    """

    def __init__(self, relief, gravity=GRAVITY):
        self.relief = float(relief)
        self.gravity = gravity
        self.thickest = 0.0

    def __call__(self, solver):
        self.thickest = max(self.thickest, float(np.max(solver.thickness)))
        return inviscid_speed(self.thickest, self.relief, self.gravity)


def raster_relief(grid):
    """``(lowest, highest)`` open-node elevation of a Landlab grid (m)."""
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=float)
    open_ = np.isfinite(z) & (grid.status_at_node != grid.BC_NODE_IS_CLOSED)
    return float(z[open_].min()), float(z[open_].max())


def terrain_grid(scenario):
    """The Landlab grid of a scenario's synthetic terrain."""
    t = scenario.terrain
    grid, _ = lh.terrain.load_terrain(t.kind, shape=t.shape, spacing=t.spacing, **t.params)
    return grid


#: Every time integrator of ``[numerics] integrator``; each hard case runs with each of them.
#: ``"picard"`` is the implicit integrator with ``[numerics] implicit_step = "picard"`` (the
#: linearly implicit grid step; "implicit" runs the Newton step).
INTEGRATORS = ("euler", "heun", "implicit", "picard")

#: The ``[numerics]`` keys of each entry of :data:`INTEGRATORS`.
INTEGRATOR_KEYS = {
    "euler": {"integrator": "euler"},
    "heun": {"integrator": "heun"},
    "implicit": {"integrator": "implicit", "implicit_step": "newton"},
    "picard": {"integrator": "implicit", "implicit_step": "picard"},
}

#: Why the Newton grid step overshoots the vent-thickness bounds (the strict xfails of the
#: vent cases, ``INTEGRATOR_XFAIL`` in their modules), by 1-2 % on the cooling flow and the
#: fixed random scenes, 49 % on the first failing scene of the long random run.
VENT_PILE_UP = (
    "the Newton grid step puts its new particles where its solve carried the lava they erupted "
    "(lavahazard.erupted_lava); the heights the particles then draw exceed the bound near the "
    "vent at steps 12 to 22, where the step's error estimate, a share of the whole volume, "
    "accepts a local excess; not traced further"
)


#: Why two Picard hard cases miss a particle-scale bound (their modules' ``INTEGRATOR_XFAIL``).
SUBCELL_BUNCHING = (
    "the Picard step's particles bunch within cells: its transport moves the points of a cell "
    "with a velocity gathered over a cell, so it keeps the grid's heights cell by cell "
    "(lubrication_grid.loop_free_volumes) but not how the points lie inside a cell; the figure "
    "moves across the bound with small changes of the transport (with the corrector's own face "
    "volumes this case passes and another fails); not traced further"
)
#: Why the Picard grid step (``implicit_step = "picard"``) overshoots the vent-thickness
#: bounds (the strict xfails of its vent cases), measured on those cases: not at the second
#: step (its controller has no explicit-limit floor), but later, at the 11th to 122nd step,
#: by 0.6 to 17 % of the bound.
PICARD_VENT_PILE = (
    "a Picard step's supply lands on the vent's cells and its predictor, whose mobility is frozen "
    "at the step's start, spreads too little of it; the error estimate, a share of the whole "
    "volume, accepts a local excess on a few cells, and the particles born in the step pile up "
    "on the vent"
)


def scene(
    *,
    duration,
    integrator,
    terrain,
    lava=None,
    vents=(),
    initial=None,
    numerics=None,
    physics=None,
    output=None,
):
    """A validated scenario from its sections (SI units), run by ``integrator``; snapshots off."""
    data = {
        "run": {"duration": float(duration), "output_times": []},
        "terrain": dict(terrain),
        "lava": dict(lava or {}),
        "numerics": {**dict(numerics or {}), **INTEGRATOR_KEYS[integrator]},
        "output": dict(output or {}),
    }
    if vents:
        data["vents"] = [dict(v) for v in vents]
    if initial is not None:
        data["initial"] = dict(initial)
    if physics is not None:
        data["physics"] = dict(physics)
    return lh.Scenario.from_dict(data)


# ------------------------------------------------------------------------------------------
# The watch
# ------------------------------------------------------------------------------------------


def _bilinear(field_, terrain, x, y):
    """Bilinear samples of a node field at points (the solver's terrain sampling, in NumPy)."""
    n_rows, n_cols = field_.shape
    fx = np.clip((x - terrain.x0) / terrain.dx, 0.0, n_cols - 1.0)
    fy = np.clip((y - terrain.y0) / terrain.dx, 0.0, n_rows - 1.0)
    c = np.minimum(fx.astype(np.intp), n_cols - 2)
    r = np.minimum(fy.astype(np.intp), n_rows - 2)
    tx, ty = fx - c, fy - r
    return (
        (1 - tx) * (1 - ty) * field_[r, c]
        + tx * (1 - ty) * field_[r, c + 1]
        + (1 - tx) * ty * field_[r + 1, c]
        + tx * ty * field_[r + 1, c + 1]
    )


@dataclass
class StepWatch:
    """Wrap ``SPHSolver.step`` while active and check the invariants after every step.

    Parameters
    ----------
    speed_bound : float or callable
        Largest physical particle speed of the scene (m s-1), or a function of the solver
        that returns it after each step (a bound that follows the state, e.g.
        :class:`InviscidFromThickestColumn`).
    thickness_bound : float, optional
        Largest physical column thickness of the scene (m).
    max_steps : int
        More steps than this fail the run (a collapsed step that does not raise).
    check_every : int
        Check the time step against its limits (and measure the closest pair) on every
        ``check_every``-th step only, for long runs; the other invariants are checked every step.
    why : str
        Where the bounds come from, for the failure messages.
    """

    speed_bound: object
    thickness_bound: float | None = None
    max_steps: int = 50_000
    why: str = ""
    check_every: int = 1
    n_steps: int = 0
    max_speed: float = 0.0
    max_speed_at: tuple = ()
    max_thickness: float = 0.0
    max_volume_error: float = 0.0
    max_dt_over_diffusive_limit: float = 0.0
    last_bound: float = math.nan
    min_pair_distance: float = math.inf
    n_dt_checked: int = 0
    step_cpu: list = field(default_factory=list)  # the process's CPU time of each step (s)
    step_particles: list = field(default_factory=list)
    step_start: list = field(default_factory=list)
    step_dt: list = field(default_factory=list)
    solver: SPHSolver | None = None
    _original: object = None
    _original_advance: object = None

    def __enter__(self):
        self._original = SPHSolver.step
        watch = self
        original = self._original

        def step(solver, dt_cap):
            before = watch._before(solver)
            t0 = time.process_time()
            dt = original(solver, dt_cap)
            watch.step_cpu.append(time.process_time() - t0)
            watch.step_particles.append(solver.n)
            watch.step_start.append(before["t"])
            watch.step_dt.append(dt)
            watch._after(solver, dt, dt_cap, before)
            return dt

        SPHSolver.step = step
        # the compiled loop takes many steps per call: one at a time, each one checked
        self._original_advance = SPHSolver.advance
        SPHSolver.advance = SPHSolver.advance_by_steps
        return self

    def __exit__(self, *exc):
        SPHSolver.step = self._original
        SPHSolver.advance = self._original_advance
        return False

    # -- before and after a step ------------------------------------------------------------
    def _before(self, s):
        sampled = (self.n_steps + 1) % self.check_every == 0
        state = {
            "emitted": s.emitted_volume,
            "outflow": s.outflow_volume,
            "t": s.t,
        }
        if s.n and sampled:
            state.update(
                x=s.x.copy(),
                y=s.y.copy(),
                thickness=s.thickness.copy(),
                smoothing=s.smoothing.copy(),
            )
            fx = getattr(s, "effects", None)
            if fx is not None and fx.temperature_viscosity:
                state["temperature"] = s.temperature.copy()
        return state

    def _after(self, s, dt, dt_cap, before):
        self.solver = s
        self.n_steps += 1
        where = f"t = {s.t:.6g} s, step {self.n_steps}"
        assert self.n_steps <= self.max_steps, (
            f"the run did not finish within {self.max_steps} steps ({where}, last dt = {dt:.3e} s, "
            f"{s.n} particles): the step collapsed without an error"
        )
        # finite and positive
        assert math.isfinite(dt) and 0.0 < dt <= dt_cap * (1 + 1e-12), (
            f"dt = {dt!r} with cap {dt_cap!r} ({where})"
        )
        for name in _PARTICLE_ARRAYS:
            a = getattr(s, name)
            bad = ~np.isfinite(a)
            assert not bad.any(), (
                f"{int(bad.sum())} non-finite values in particle array {name!r} ({where})"
            )
        for name in ("volume", "thickness", "smoothing"):
            assert np.all(getattr(s, name) > 0.0), f"non-positive {name} ({where})"
        # the budget
        for name in ("emitted_volume", "outflow_volume", "active_volume"):
            assert math.isfinite(getattr(s, name)), f"{name} is not finite ({where})"
        assert s.emitted_volume >= before["emitted"], f"emitted volume decreased ({where})"
        assert s.outflow_volume >= before["outflow"], f"outflow volume decreased ({where})"
        err = s.volume_error()
        solid = float(getattr(s, "solidified_volume", 0.0))
        if s.emitted_volume > 0.0:
            mine = (
                abs(s.emitted_volume - float(np.sum(s.volume)) - s.outflow_volume - solid)
                / s.emitted_volume
            )
        else:
            mine = 0.0
        self.max_volume_error = max(self.max_volume_error, err, mine)
        assert err <= BUDGET_TOLERANCE and mine <= BUDGET_TOLERANCE, (
            f"volume budget off by {max(err, mine):.3e} relative ({where}): emitted "
            f"{s.emitted_volume!r}, active {float(np.sum(s.volume))!r}, outflow "
            f"{s.outflow_volume!r}, solidified {solid!r} m3"
        )
        if not s.n:
            return
        # place: inside the raster, nearest node open
        ta = s.terrain
        n_rows, n_cols = ta.closed.shape
        px, py = s.x - ta.x0, s.y - ta.y0
        inside = (
            (px >= 0.0) & (px <= (n_cols - 1) * ta.dx) & (py >= 0.0) & (py <= (n_rows - 1) * ta.dx)
        )
        assert inside.all(), (
            f"{int((~inside).sum())} particles outside the raster after the step ({where}), "
            "e.g. at "
            f"({s.x[~inside][0]:.2f}, {s.y[~inside][0]:.2f}) m"
        )
        c = np.floor(px / ta.dx + 0.5).astype(np.intp)
        r = np.floor(py / ta.dx + 0.5).astype(np.intp)
        on_closed = ta.closed[r, c]
        assert not on_closed.any(), (
            f"{int(on_closed.sum())} particles on closed (nodata) nodes after the step "
            f"({where}), e.g. at "
            f"({s.x[on_closed][0]:.2f}, {s.y[on_closed][0]:.2f}) m"
        )
        # speed and thickness against the physical bounds
        speed = np.hypot(s.ux, s.uy)
        bound = self.speed_bound(s) if callable(self.speed_bound) else self.speed_bound
        self.last_bound = bound
        i = int(np.argmax(speed))
        if speed[i] > self.max_speed:
            self.max_speed = float(speed[i])
            self.max_speed_at = (s.t, float(s.x[i]), float(s.y[i]), float(s.thickness[i]))
        assert speed[i] <= bound, (
            f"speed {speed[i]:.4g} m/s at ({s.x[i]:.2f}, {s.y[i]:.2f}) m, thickness "
            f"{s.thickness[i]:.3g} m "
            f"({where}) exceeds the physical bound {bound:.4g} m/s {self.why}"
        )
        h = float(s.thickness.max())
        self.max_thickness = max(self.max_thickness, h)
        if self.thickness_bound is not None:
            assert h <= self.thickness_bound, (
                f"thickness {h:.4g} m ({where}) exceeds the physical bound "
                f"{self.thickness_bound:.4g} m {self.why}"
            )
        if self.n_steps % (10 * self.check_every) == 0 and s.n > 1:  # asserted where needed
            d, _ = cKDTree(np.column_stack([s.x, s.y])).query(np.column_stack([s.x, s.y]), k=2)
            self.min_pair_distance = min(self.min_pair_distance, float(d[:, 1].min()))
        # the time step against its stability limits, from the state that chose it
        if "thickness" in before:
            self._check_dt(s, dt, dt_cap, before, speed, where)

    def _check_dt(self, s, dt, dt_cap, before, speed, where):
        fx = getattr(s, "effects", None)
        if fx is not None and fx.bingham:
            return  # the mobility is not the Newtonian one checked here
        nm, lava = s.numerics, s.lava
        if nm.integrator == "implicit":
            return  # its steps are not bounded by the explicit limits (module docstring)
        h, ell = before["thickness"], before["smoothing"]
        mu = lava.viscosity
        if "temperature" in before:  # each particle's viscosity at the step's start
            mu = viscosity_from_temperature(before["temperature"], lava)
        gx = _bilinear(s.grad_x, s.terrain, before["x"], before["y"])
        gy = _bilinear(s.grad_y, s.terrain, before["x"], before["y"])
        steep = 1.0 / (1.0 + gx * gx + gy * gy) ** 2
        diffusivity = lava.density * lava.gravity * h**3 / (3.0 * mu) * steep
        limit = nm.c_diff * float(np.min(ell * ell / diffusivity))
        self.n_dt_checked += 1
        if dt < dt_cap * (1 - 1e-12):  # a capped step may be shorter than every limit
            self.max_dt_over_diffusive_limit = max(self.max_dt_over_diffusive_limit, dt / limit)
        assert dt <= limit * (1 + 1e-9), (
            f"dt = {dt:.4e} s exceeds the diffusive stability limit C_diff min l^2/D = "
            f"{limit:.4e} s ({where})"
        )
        inertia = fx is not None and fx.inertia
        if nm.integrator == "euler" and not inertia:
            assert dt * float(speed.max()) <= nm.c_adv * float(ell.max()) * (1 + 1e-9), (
                f"dt = {dt:.4e} s moves a particle by {dt * float(speed.max()):.4g} m, more than "
                f"C_adv max l = {nm.c_adv * float(ell.max()):.4g} m ({where})"
            )

    def summary(self):
        """One line of what the run measured."""
        t, x, y, h = self.max_speed_at or (0.0, 0.0, 0.0, 0.0)
        return (
            f"{self.n_steps} steps; max speed {self.max_speed:.4g} m/s (bound "
            f"{self.last_bound:.4g}; at t = {t:.4g} s, "
            f"({x:.1f}, {y:.1f}) m, h = {h:.3g} m); max thickness {self.max_thickness:.4g} m"
            + (f" (bound {self.thickness_bound:.4g})" if self.thickness_bound is not None else "")
            + f"; budget error {self.max_volume_error:.2e}; dt/diffusive limit <= "
            f"{self.max_dt_over_diffusive_limit:.3f}"
            f" over {self.n_dt_checked} checked steps; closest pair {self.min_pair_distance:.2e} m"
        )


def check_outputs(ds, scenario):
    """Check a dataset: finite outputs, arrival NaN exactly where no lava came, the budget.

    Every floating-point variable and coordinate is finite, but for those that hold NaN by
    contract, which must hold no infinity: ``arrival_time`` (where lava never came),
    ``topographic__elevation`` (at nodata nodes) and, with cooling, ``lava_temperature``
    (exactly where the node holds no lava: at most 1e-3 of the thickness threshold) and
    ``max_surface_temperature`` (where no lava ever was); temperatures lie between the ambient
    and the eruption temperature.
    """
    nan_by_contract = (
        "arrival_time",
        "topographic__elevation",
        "lava_temperature",
        "max_surface_temperature",
    )
    for name, var in {**ds.coords, **ds.data_vars}.items():
        if not np.issubdtype(var.dtype, np.floating):
            continue
        v = var.values
        if name in nan_by_contract:
            assert not np.any(np.isinf(v)), f"infinite values in {name}"
        else:
            assert np.all(np.isfinite(v)), (
                f"{int((~np.isfinite(v)).sum())} non-finite values in {name}"
            )
    for name in ("lava_thickness", "max_lava_thickness"):
        assert np.all(ds[name].values >= 0.0), f"negative {name}"
    if "lava_temperature" in ds:
        lava = ds["lava_thickness"].values > 1e-3 * scenario.output.thickness_threshold
        temp = ds["lava_temperature"].values
        np.testing.assert_array_equal(np.isfinite(temp), lava)
        hot = ds["max_surface_temperature"].values
        assert np.all(ds["max_lava_thickness"].values[np.isfinite(hot)] > 0.0)
        lo, hi = scenario.lava.ambient_temperature, scenario.lava.eruption_temperature
        for name, t in (("lava_temperature", temp), ("max_surface_temperature", hot)):
            t = t[np.isfinite(t)]
            assert np.all((t >= lo - 1e-9) & (t <= hi + 1e-9)), f"{name} outside [{lo}, {hi}] K"
    arrival = ds["arrival_time"].values
    assert not np.any(np.isinf(arrival)), "infinite arrival time"
    reached = ds["max_lava_thickness"].values >= scenario.output.thickness_threshold
    np.testing.assert_array_equal(np.isfinite(arrival), reached)
    if reached.any():
        assert np.nanmin(arrival) >= 0.0 and np.nanmax(arrival) <= scenario.run.duration
    for key, value in ds.attrs.items():
        if isinstance(value, float | int | np.floating | np.integer) and not isinstance(
            value, bool
        ):
            assert math.isfinite(float(value)), f"attribute {key} = {value!r}"
    assert ds.attrs["volume_error"] <= BUDGET_TOLERANCE


def run_case(
    scenario,
    *,
    speed_bound,
    thickness_bound=None,
    grid=None,
    max_steps=50_000,
    why="",
    check_every=1,
):
    """Simulate a scenario under a :class:`StepWatch`, check its outputs; ``(dataset, watch)``."""
    with StepWatch(speed_bound, thickness_bound, max_steps, why, check_every) as watch:
        ds = lh.simulate(scenario, grid=grid)
    assert watch.n_steps > 0
    check_outputs(ds, scenario)
    return ds, watch
