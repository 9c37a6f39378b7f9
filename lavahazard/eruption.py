"""One eruption: :class:`Eruption` owns the solver, the recorders, the loop and the dataset.

:func:`lavahazard.simulate` builds one from a scenario (:meth:`Eruption.from_scenario`) and runs
it to the end of the scenario; the Landlab component :class:`lavahazard.component.LavaFlowSPH`
holds one and advances it by each ``run_one_step``; an ensemble member (through ``simulate``)
and :func:`lavahazard.animate.animate` (through the component) drive the same object. The
recording loop, the stop at an early end and the result dataset are so written once, for
every entry point.

:func:`build_solver` turns a scenario into its terrain and its solver, with the checks that
need the terrain (sources on it, particle sizes for its cell).
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
import xarray as xr

from .budget import VolumeBudget, raster_volume_error, solver_quadrature
from .budget import tolerance as budget_tolerance
from .effects import Effects
from .errors import ScenarioError, SolverError, TerrainError
from .fields import variable_attrs
from .maps import build_dataset
from .recording import GridRecorder, advance_between_records
from .scenario import inputs_for
from .solver import LavaProperties, Numerics, SPHSolver
from .stopping import STOP_CAUSES, front_stop, stop_cause_map, supply_end
from .terrain import load_terrain, terrain_arrays
from .vents import Vent, lattice_in_box, lattice_in_cylinder

__all__ = [
    "Eruption",
    "build_solver",
    "check_finite_maps",
    "check_particles",
    "off_terrain",
    "reference_thickness",
]


def _peak_rate(vent: Vent) -> float:
    return float(np.max(vent.rates)) if vent.rates.size else 0.0


def reference_thickness(lava, vents, particle_thickness=None, body_thickness=None) -> float:
    """Reference particle thickness ``h_ref`` (m): ``particle_thickness`` when it is given.

    Else the initial body's thickness when there is one; otherwise the lubrication thickness
    scale of the strongest vent, ``(3 mu Q / (rho g))^(1/4)``, the thickness near a vent of
    rate ``Q`` (Huppert 1982), at least 0.1 m.

    Parameters
    ----------
    lava : lavahazard.solver.LavaProperties
    vents : sequence of lavahazard.vents.Vent
    particle_thickness, body_thickness : float, optional
        ``[numerics] particle_thickness``, and the thickness of the initial body (m).

    Returns
    -------
    float
    """
    if particle_thickness is not None:
        return float(particle_thickness)
    if body_thickness is not None:
        return float(body_thickness)
    q = max((_peak_rate(v) for v in vents), default=0.0)
    h = (3.0 * lava.viscosity * q / (lava.density * lava.gravity)) ** 0.25
    return max(h, 0.1)


def _initial_particles(initial, spacing):
    if initial is None:
        return None
    if initial.shape == "cylinder":
        px, py = lattice_in_cylinder(initial.x, initial.y, initial.radius, spacing)
    else:
        px, py = lattice_in_box(initial.x_min, initial.x_max, initial.y_min, initial.y_max, spacing)
    # equal volumes that add up to the body's exact volume
    return px, py, np.full(px.size, initial.volume / px.size)


def off_terrain(ta, x, y) -> str | None:
    """Why lava cannot start at ``(x, y)`` (m) on the terrain arrays ``ta``, or None if it can.

    Returns
    -------
    str or None
        ``"lies outside the terrain, which spans ..."`` or ``"lies on a nodata (closed) node
        of the terrain"``, to follow the point in a message.
    """
    n_rows, n_cols = ta.closed.shape
    x_max = ta.x0 + (n_cols - 1) * ta.dx
    y_max = ta.y0 + (n_rows - 1) * ta.dx
    if not (ta.x0 <= x <= x_max and ta.y0 <= y <= y_max):
        return (
            f"lies outside the terrain, which spans x {ta.x0:.2f} .. {x_max:.2f} m and "
            f"y {ta.y0:.2f} .. {y_max:.2f} m"
        )
    if ta.closed[int(round((y - ta.y0) / ta.dx)), int(round((x - ta.x0) / ta.dx))]:
        return "lies on a nodata (closed) node of the terrain"
    return None


def _check_sources_on_terrain(scenario, ta, source):
    for k, v in enumerate(scenario.vents):
        points = [("x, y", v.x, v.y)] + ([("x2, y2", v.x2, v.y2)] if v.is_fissure else [])
        for names, x, y in points:
            problem = off_terrain(ta, x, y)
            if problem is not None:
                raise ScenarioError(f"{source}: [[vents]] #{k} ({names}) = ({x}, {y}) m {problem}")


#: The terrain cell (m) the solver accepts: a DEM's or a synthetic terrain's node spacing.
CELL_RANGE = (1.0e-3, 1.0e5)
#: Finest particle spacing, in terrain cells (a finer one samples the terrain no better).
MIN_PARTICLE_SPACING_CELLS = 0.01
#: The thickness (m) a particle may carry (``[numerics] particle_thickness``, the initial
#: body's, or the vents' thickness scale): within it the particle volume, the diffusivity
#: ``rho g h^3 / (3 mu)`` and the step floor stay normal floating-point numbers.
PARTICLE_THICKNESS_RANGE = (1.0e-6, 1.0e6)


def check_particles(ta, spacing, thickness, source, *, cell, origin, sections=True) -> None:
    """Raise ScenarioError unless the terrain cell, particle spacing and thickness are usable.

    Parameters
    ----------
    ta : lavahazard.terrain.TerrainArrays
    spacing, thickness : float
        The particle spacing and reference thickness (m).
    source : str
        What the messages start with (the scenario file, or the component).
    cell : str
        How the messages name the terrain's cell size.
    origin : str
        How they name where the thickness came from.
    sections : bool
        Name the spacing as a scenario key (``[numerics] particle_spacing``), else as a keyword.
    """
    lo, hi = CELL_RANGE
    if not lo <= ta.dx <= hi:
        raise ScenarioError(
            f"{source}: {cell} = {ta.dx:g} m is out of range: must be in [{lo:g}, {hi:g}] m"
        )
    n_rows, n_cols = ta.closed.shape
    lo = MIN_PARTICLE_SPACING_CELLS * ta.dx
    hi = min(n_rows - 1, n_cols - 1) * ta.dx
    if not lo <= spacing <= hi:
        key = "[numerics] particle_spacing" if sections else "particle_spacing"
        raise ScenarioError(
            f"{source}: {key} = {spacing:g} m is out of range for this "
            f"terrain: must be in [{lo:g}, {hi:g}] m (a hundredth of its {ta.dx:g} m cell to "
            "its shorter side)"
        )
    lo, hi = PARTICLE_THICKNESS_RANGE
    if not lo <= thickness <= hi:
        raise ScenarioError(
            f"{source}: {origin} = {thickness:g} m is out of range for a particle's thickness: "
            f"must be in [{lo:g}, {hi:g}] m"
        )


def _check_particles(scenario, ta, spacing, thickness, source):
    t = scenario.terrain
    cell = f"the DEM file {t.path}'s cell size" if t.kind == "file" else "[terrain] spacing"
    if scenario.numerics.particle_thickness is not None:
        origin = "[numerics] particle_thickness"
    elif scenario.initial is not None:
        origin = "[initial] thickness"
    else:
        origin = (
            "the vents' thickness scale (3 mu Q / (rho g))^(1/4), from [lava] viscosity, "
            "density, [physics] gravity and the largest effusion rate; set [numerics] "
            "particle_thickness instead"
        )
    check_particles(ta, spacing, thickness, source, cell=cell, origin=origin)


def _check_initial_body(initial, spacing, source):
    """Raise ScenarioError when the initial body is narrower than one particle spacing."""
    if initial is None:
        return
    if initial.shape == "cylinder":
        sizes = (("[initial] radius", initial.radius),)
    else:
        sizes = (
            ("[initial] x_max - x_min", initial.x_max - initial.x_min),
            ("[initial] y_max - y_min", initial.y_max - initial.y_min),
        )
    for what, size in sizes:
        if not size >= spacing:
            raise ScenarioError(
                f"{source}: {what} = {size:g} m is smaller than [numerics] particle_spacing = "
                f"{spacing:g} m: the body must span at least one particle spacing (make it "
                "larger or the particle spacing smaller)"
            )


def _check_something_erupts(scenario, solver, source):
    """Raise ScenarioError when the run would emit no particle at all (an empty result)."""
    if scenario.initial is not None:
        return
    duration = float(scenario.run.duration)
    erupted = sum(v.volume_between(0.0, duration) for v in solver.emitter.vents)
    particle = solver.emitter.particle_volume
    if erupted < particle:
        raise ScenarioError(
            f"{source}: the vents erupt {erupted:.6g} m3 in the {duration:g} s of [run] "
            f"duration, less than one particle ({particle:.6g} m3 = particle_spacing^2 x "
            "particle thickness), so nothing would flow: lengthen [run] duration, raise the "
            "effusion rate, or lower [numerics] particle_spacing or particle_thickness"
        )


def build_solver(scenario, grid=None):
    """Build the terrain and the solver a scenario describes.

    Parameters
    ----------
    scenario : lavahazard.Scenario
    grid : landlab.RasterModelGrid, optional
        Use this grid instead of the scenario's terrain.

    Returns
    -------
    solver : SPHSolver
    grid : landlab.RasterModelGrid
    crs : str or None
    """
    t = scenario.terrain
    crs = t.crs
    source = str(scenario.path) if scenario.path is not None else scenario.source
    if grid is None:
        try:
            grid, crs = load_terrain(
                t.kind, shape=t.shape, spacing=t.spacing, path=t.path, crs=t.crs,
                nodata_value=t.nodata_value, **t.params,
            )  # fmt: skip
        except TerrainError as exc:
            if t.kind == "file":
                raise  # its message names the DEM file
            # a synthetic terrain's parameter out of the terrain function's range
            raise ScenarioError(f'{source}: [terrain] kind = "{t.kind}": {exc}') from None
    ta = terrain_arrays(grid)
    _check_sources_on_terrain(scenario, ta, source)
    nm = scenario.numerics
    spacing = nm.particle_spacing if nm.particle_spacing is not None else 0.5 * ta.dx
    lava = LavaProperties(**inputs_for("LavaProperties", scenario))
    vents = [Vent.from_section(v) for v in scenario.vents]
    body = scenario.initial.thickness if scenario.initial is not None else None
    thickness = reference_thickness(lava, vents, nm.particle_thickness, body)
    _check_particles(scenario, ta, spacing, thickness, source)
    _check_initial_body(scenario.initial, spacing, source)
    automatic = {"particle_spacing": spacing, "particle_thickness": thickness}
    numerics = Numerics(**{**inputs_for("Numerics", scenario), **automatic})
    solver = SPHSolver(
        ta, lava, numerics, vents=vents,
        initial=_initial_particles(scenario.initial, spacing), seed=scenario.run.seed,
        effects=Effects.from_names(scenario.physics.effects),
    )  # fmt: skip
    return solver, grid, crs


class Eruption:
    """One eruption: its solver, recorders, stepping loop and result dataset.

    The recorders keep the maps and the budget; the loop steps the solver from record to
    record (:meth:`advance`); :meth:`dataset` gives the results so far.

    The solver may come later than the eruption (:meth:`attach`): the Landlab component makes
    its eruption with the grid and builds the solver when lava first appears.

    Parameters
    ----------
    grid : landlab.RasterModelGrid
        The terrain; the dataset's ``topographic__elevation`` is its elevation then.
    effects : lavahazard.effects.Effects
        The physical effects (the temperature and deposit maps follow them).
    terrain : lavahazard.terrain.TerrainArrays, optional
        The grid's arrays, when they are made already (the solver's).
    name : str
        ``[run] name``, in the dataset's title.
    output_times : sequence of float
        ``[run] output_times``: snapshot times (s), at which the loop lands exactly.
    thickness_threshold : float
        ``[output] thickness_threshold`` (m).
    reconstruction : {"columns", "kernel"}
        ``[output] reconstruction``.
    record_interval : float
        ``[output] record_interval`` (s): the maps are recorded at most ``record_interval``
        seconds apart (the ``record_by`` of :meth:`lavahazard.solver.SPHSolver.advance`),
        or, when 0, whenever a particle may have moved ``record_travel`` raster spacings
        since the last record (every step if that is 0); and at each output time and at the
        end of each :meth:`advance`.
    record_travel : float
        ``[output] record_travel`` (raster spacings).
    crs : str, optional
        The terrain's coordinate reference system, for the dataset.
    scenario_text : str, optional
        The scenario's TOML, stored in the dataset.
    history : str
        What drives the eruption, for the dataset's ``history``.

    Attributes
    ----------
    solver : lavahazard.solver.SPHSolver or None
    recorder : lavahazard.recording.GridRecorder
    budget : lavahazard.budget.VolumeBudget
    stop_reason : str or None
        Why the run ended early (:meth:`lavahazard.solver.SPHSolver.stop_reason`), once it has.
    last_record : float
        Time (s) of the last record.
    bodies : list of (float, float)
        Centres (m) of the bodies of lava placed at rest, where the lava comes from when there
        is no vent (:func:`lavahazard.stopping.front_stop`).
    t_start : float
        ``time.perf_counter()`` at the start of the run, for ``wall_time_s``.
    """

    def __init__(
        self, grid, effects: Effects, *, terrain=None, name="eruption", output_times=(),
        thickness_threshold=0.1, reconstruction="columns", record_interval=0.0,
        record_travel=0.5, crs=None, scenario_text=None, history="lavahazard.simulate",
    ):  # fmt: skip
        self.t_start = _time.perf_counter()
        self.grid = grid
        self.effects = effects
        self.name = name
        terrain = terrain_arrays(grid) if terrain is None else terrain
        self.recorder = GridRecorder(
            terrain, thickness_threshold, output_times, temperature=effects.cooling,
            reconstruction=reconstruction,
        )  # fmt: skip
        self.budget = VolumeBudget(
            output_times, terrain.elevation.shape, effects.solidification, reconstruction
        )
        self.output_times = tuple(sorted(set(output_times)))
        self.record_interval = float(record_interval)
        self.record_travel = float(record_travel)
        self.crs, self.scenario_text, self.history = crs, scenario_text, history
        self.solver = None
        self.stop_reason = None
        self.last_record = 0.0
        self.bodies: list[tuple[float, float]] = []

    @classmethod
    def from_scenario(
        cls, scenario, grid=None, *, history="lavahazard.simulate", record=True
    ) -> Eruption:
        """Build the terrain, the solver and the recorders a scenario describes.

        Parameters
        ----------
        scenario : lavahazard.Scenario
        grid : landlab.RasterModelGrid, optional
            Terrain to use instead of the scenario's.
        history : str
            What drives the eruption, for the dataset's ``history``.
        record : bool
            Record the state at the onset (not for a run whose records a checkpoint restores).

        Returns
        -------
        Eruption
            With its solver attached.

        Raises
        ------
        ScenarioError
            When the terrain, the sources or the particle sizes do not suit each other, or
            the vents erupt less than one particle during the run.
        """
        t_start = _time.perf_counter()
        solver, grid, crs = build_solver(scenario, grid)
        source = str(scenario.path) if scenario.path is not None else scenario.source
        _check_something_erupts(scenario, solver, source)
        out = scenario.output
        eruption = cls(
            grid, solver.effects, terrain=solver.terrain, name=scenario.run.name,
            output_times=scenario.run.output_times,
            thickness_threshold=out.thickness_threshold, reconstruction=out.reconstruction,
            record_interval=out.record_interval, record_travel=out.record_travel, crs=crs,
            scenario_text=scenario.text, history=history,
        )  # fmt: skip
        eruption.t_start = t_start
        eruption.bodies = _body_centres(scenario.initial)
        eruption.attach(solver, record=record)
        return eruption

    # -- the run ---------------------------------------------------------------------------
    def attach(self, solver, *, record=True) -> None:
        """Take the solver that moves the lava, and record its state now.

        ``record=False`` for a run restored from a checkpoint, whose records are restored too.
        """
        self.solver = solver
        if record:
            self.record()

    def record(self) -> None:
        """Sample the particles at the nodes now, for the maps and the budget."""
        s = self.solver
        self.recorder.record(s.t, s)
        self.budget.record(s.t, s)
        s.travelled = 0.0
        self.last_record = s.t

    def advance(self, t_end, *, bar=None, check_interrupt=None, on_boundary=None):
        """Step the solver to ``t_end`` (s) through the output times, recording as it goes.

        Parameters
        ----------
        t_end : float
            Where to stop; the solver lands on it (and on each output time before it) exactly.
        bar : progress bar, optional
            Updated after each stretch of steps (:func:`lavahazard.progress.progress_meter`).
        check_interrupt : callable, optional
            Called after each stretch of steps (it raises to stop the run).
        on_boundary : callable, optional
            ``on_boundary(stop_index, last_record)`` at each record boundary the run goes on
            from, where a checkpoint may be taken; ``stop_index`` counts the output times
            (and ``t_end``) already passed.

        Returns
        -------
        str or None
            Why the run ended early, or None when it reached ``t_end``.
        """
        solver, recorder = self.solver, self.recorder
        interval = self.record_interval
        # recorded as the lava moves, or on time only
        record_travel = self.record_travel * recorder.terrain.dx if interval == 0.0 else math.inf
        stops = [t for t in self.output_times if t < t_end] + [t_end]
        stop_reason = None
        for i_stop, stop in enumerate(stops):
            tol_stop = 1e-9 * max(stop, 1.0)
            while solver.t < stop - tol_stop:
                # to the output time, or until a record is due: the solver's steps in one call
                record_by = self.last_record + interval if interval > 0.0 else None
                due = advance_between_records(
                    solver, stop, record_travel, tol=tol_stop, record_by=record_by
                )
                if check_interrupt is not None:
                    check_interrupt()
                at_stop = solver.t >= stop - tol_stop
                if at_stop:
                    solver.t = stop  # land exactly on the output time
                if due or at_stop:
                    self.record()
                if bar is not None:
                    bar.update(solver.t - bar.n)
                    bar.set_postfix(
                        particles=solver.n, dt=f"{solver.counters.dt_last:.3g}", refresh=False
                    )
                stop_reason = solver.stop_reason()
                if stop_reason is not None:
                    break
                if on_boundary is not None:
                    on_boundary(i_stop, self.last_record)
            if stop_reason is not None:
                self.record()
                # nothing moves any more: later snapshots are the state now
                recorder.snapshots[recorder.snapshot_times > solver.t] = recorder.thickness
                self.budget.fill_after(solver.t, solver)
                self.stop_reason = stop_reason
                break
        return stop_reason

    # -- the result ------------------------------------------------------------------------
    def sources(self) -> np.ndarray:
        """Where the lava comes from (m), shape (k, 2): the vents, else the bodies placed.

        A fissure counts by its two ends and its middle.
        """
        points = []
        for v in self.solver.emitter.vents if self.solver is not None else ():
            points.append((v.x, v.y))
            if v.x2 is not None:
                points += [(v.x2, v.y2), (0.5 * (v.x + v.x2), 0.5 * (v.y + v.y2))]
        if not points:
            points = list(self.bodies)
        return np.array(points, dtype=float).reshape(-1, 2)

    def dataset(self, vents=None, crs=None) -> xr.Dataset:
        """The CF dataset of the run so far.

        Parameters
        ----------
        vents : sequence of lavahazard.vents.Vent, optional
            The vents for ``vent_x``/``vent_y`` (default: the solver's).
        crs : str, optional
            Coordinate reference system, instead of the eruption's.

        Returns
        -------
        xarray.Dataset
            See :func:`lavahazard.simulate`.
        """
        solver, recorder = self.solver, self.recorder
        crs = self.crs if crs is None else crs
        ta = recorder.terrain
        n_rows, n_cols = ta.elevation.shape
        x = ta.x0 + ta.dx * np.arange(n_cols)
        y = ta.y0 + ta.dx * np.arange(n_rows)
        elevation = (
            np.asarray(self.grid.at_node["topographic__elevation"], dtype=float)
            .reshape(n_rows, n_cols)
            .copy()
        )
        elevation[ta.closed] = np.nan
        if vents is None:
            vents = solver.emitter.vents if solver is not None else ()
        data_vars = {
            "topographic__elevation": elevation,
            **recorder.map_variables(),
            "vent_x": (("vent",), np.array([v.x for v in vents], dtype=float)),
            "vent_y": (("vent",), np.array([v.y for v in vents], dtype=float)),
        }
        if solver is None:
            attrs = {"history": self.history, "simulated_time_s": 0.0}
            return build_dataset(x=x, y=y, data_vars=data_vars, crs=crs, attrs=attrs)
        if solver.deposit is not None:
            deposit = solver.deposit.copy()
            deposit[ta.closed] = 0.0
            data_vars["deposit_thickness"] = deposit
        time = None
        if len(recorder.snapshot_times):
            data_vars["lava_thickness_snapshots"] = recorder.snapshots
            data_vars.update(self.budget.variables())
            if "deposit_thickness_snapshots" in data_vars:
                data_vars["deposit_thickness_snapshots"][:, ta.closed] = 0.0
            time = recorder.snapshot_times
        check_finite_maps(data_vars, x, y, solver.t)

        # the classes' lava drawn as the thickness maps are, with the particles' kernels once
        kernels = recorder.kernels(solver) if solver.n else None

        def draw(weights):
            return recorder.interpolate(solver, kernels=kernels, values=weights)

        cause = stop_cause_map(solver, recorder.max_thickness, recorder.threshold, draw)
        data_vars["stop_cause"] = cause
        front = front_stop(
            cause, recorder.arrival_time, x, y, self.sources(),
            supply_end(solver.emitter.vents), solver.t, ta.dx, recorder.arrival_resolution,
            solver.n > 0,
        )  # fmt: skip
        ds = build_dataset(
            x=x, y=y, data_vars=data_vars, time=time, crs=crs, attrs=self._attrs(front),
            scenario_text=self.scenario_text,
        )  # fmt: skip
        ds["stop_cause"].attrs["flag_values"] = np.arange(len(STOP_CAUSES), dtype=np.int8)
        return _with_raster_budget(ds, solver, recorder.reconstruction)

    def _attrs(self, front) -> dict:
        solver, recorder = self.solver, self.recorder
        c = solver.counters
        interval = self.record_interval
        attrs = {
            "title": f"lavahazard simulation: {self.name}",
            "history": self.history,
            "eruption_onset": "time = 0 s is the eruption onset",
            "simulated_time_s": solver.t,
            "wall_time_s": _time.perf_counter() - self.t_start,
            "solver_wall_time_s": c.wall_time_s,
            "n_steps": c.n_steps,
            "particle_steps": c.particle_steps,
            "n_steps_diffusive_limit": c.n_diffusive_limited,
            "n_steps_advective_limit": c.n_advective_limited,
            "n_steps_capped": c.n_capped,
            "dt_min_s": c.dt_min if math.isfinite(c.dt_min) else 0.0,
            "dt_max_s": c.dt_max,
            "n_records": recorder.n_records,
            "record_interval_s": interval,
            "record_travel_m": self.record_travel * recorder.terrain.dx if interval == 0.0 else 0.0,
            "arrival_time_resolution_s": recorder.arrival_resolution,
            "thickness_threshold_m": recorder.threshold,
            "reconstruction": recorder.reconstruction,
            "particle_spacing_m": solver.numerics.particle_spacing,
            "particle_volume_m3": solver.numerics.particle_volume,
            "n_particles_final": solver.n,
            "initial_volume_m3": solver.initial_volume,
            "emitted_volume_m3": solver.emitted_volume,
            "active_volume_m3": solver.active_volume,
            "outflow_volume_m3": solver.outflow_volume,
            "solidified_volume_m3": solver.solidified_volume,
            "effects": ", ".join(solver.effects.names),
            "stop_reason": self.stop_reason or "end of run",
            **front,
            "volume_error": solver.volume_error(),
            "vent_backlog_m3": float(solver.emitter.backlog.sum()),
            **solver.reynolds.attrs(solver.t, solver.effects.inertia),
        }
        extra = c.extra
        if "implicit_steps" in extra:
            ratios = extra.get("dt_over_explicit_uncapped") or [0.0]
            attrs.update(
                implicit_step=solver.numerics.implicit_step,
                implicit_solve_iterations=extra.get("solve_iterations", 0),
                implicit_solve_iterations_per_step=extra.get("solve_iterations", 0)
                / max(extra["implicit_steps"], 1),
                implicit_solve_factorisations=extra.get("solve_factorisations", 0),
                implicit_solve_max_residual=extra.get("solve_max_residual", 0.0),
                implicit_backward_euler_steps=extra.get("backward_euler_steps", 0),
                implicit_rejected_steps=extra.get("rejected_steps", 0),
                implicit_dt_over_explicit_limit_median=float(np.median(ratios)),
                implicit_dt_over_explicit_limit_max=float(np.max(ratios)),
                implicit_dt_over_explicit_limit_min=extra.get("dt_over_explicit_min", 0.0),
            )
        return attrs


def _body_centres(initial):
    """The centre of the ``[initial]`` body (m), as a list of one point, or no point."""
    if initial is None:
        return []
    if initial.shape == "cylinder":
        return [(initial.x, initial.y)]
    return [(0.5 * (initial.x_min + initial.x_max), 0.5 * (initial.y_min + initial.y_max))]


def _with_raster_budget(ds, solver, reconstruction):
    """Add the maps' own volume budget (:mod:`lavahazard.budget`), computed from ``ds`` alone.

    ``raster_volume_error(time)`` with the snapshots; the attributes
    ``final_raster_volume_error``, ``final_raster_volume_tolerance`` and
    ``max_raster_volume_error_ratio`` (the largest ``|error| / tolerance`` over the snapshots
    and the end: above 1, the maps hold less, or more, lava than was erupted).
    """
    per, final = raster_volume_error(ds)
    tol_final = float(
        budget_tolerance(*solver_quadrature(solver, reconstruction), solver.emitted_volume)
    )
    ratios = [abs(final) / tol_final]
    if "time" in ds.dims:
        ds["raster_volume_error"] = xr.DataArray(
            per, dims=("time",), attrs=variable_attrs("raster_volume_error")
        )
        ratios.extend(np.abs(per) / ds["raster_volume_tolerance"].values)
    ds.attrs["final_raster_volume_error"] = final
    ds.attrs["final_raster_volume_tolerance"] = tol_final
    ds.attrs["max_raster_volume_error_ratio"] = float(max(ratios))
    return ds


#: The maps that hold a number at every node (NaN in the others means "no lava" or "no data").
FINITE_MAPS = (
    "lava_thickness", "max_lava_thickness", "deposit_thickness", "lava_thickness_snapshots",
)  # fmt: skip


def check_finite_maps(data_vars, x, y, t):
    """Raise :class:`~lavahazard.errors.SolverError` if a thickness map holds a non-finite value.

    The solver stops itself on a non-finite velocity; this is the last guard before maps are
    handed on as results, naming the map, the first bad node's position and the time.
    """
    for name in FINITE_MAPS:
        if name not in data_vars:
            continue
        a = np.asarray(data_vars[name])
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            r, c = bad[0][-2:]
            raise SolverError(
                f"the map {name} is not finite at node ({x[c]:.2f}, {y[r]:.2f}) m "
                f"({len(bad)} values) at t = {t:.6g} s: the solver's state went non-finite; "
                "no maps are written"
            )
