"""The SPH lava solver as a Landlab component: :class:`LavaFlowSPH`.

The component follows Landlab's component contract (``_name``, ``_unit_agnostic``,
``_cite_as``, ``_info`` with ``dtype, intent, optional, units, mapping, doc`` for every
field; output fields created before ``Component.__init__``; ``run_one_step(dt)``
sub-stepping internally), with Landlab's ``OverlandFlow`` as the model. It is a thin
driver of a :class:`lavahazard.eruption.Eruption` (the solver, the recorders, the stepping
loop and the dataset), the object :func:`lavahazard.simulate` drives, so a component run and
a scenario run of the same setup take the same steps and return the same dataset.

Choices made here
-----------------
Clock
    Times are seconds since the component was created (``current_time``); the arrival
    time field counts from there too. An effusion curve given to :meth:`LavaFlowSPH.add_vent`
    is counted from the moment the vent is added, so a vent added between two
    ``run_one_step`` calls opens "now".
Particles
    The solver is built when lava first appears: at the first :meth:`LavaFlowSPH.add_lava`,
    or at the first :meth:`LavaFlowSPH.run_one_step` after a vent was added. The particle
    volume ``s^2 h_ref`` is then fixed from what is known (``h_ref``: ``particle_thickness``,
    else the body's thickness, else the vents' lubrication scale, as
    :func:`lavahazard.eruption.reference_thickness` chooses it); vents and bodies added
    later use that same volume.
Topography
    ``topographic__elevation`` (and which nodes are closed) is compared with the copy the
    solver holds at every ``run_one_step``; when another component changed it, the
    terrain arrays and their gradient are rebuilt before the lava moves. With the
    ``solidification`` effect the component writes the frozen lava back into
    ``topographic__elevation`` at the end of each ``run_one_step`` (hence its intent
    ``inout``), so the other components of a model see the new ground.
Optional fields
    ``lava__temperature`` exists only with the ``cooling`` effect (NaN where there is no
    lava), ``lava__deposit_thickness`` only with ``solidification``.
Recording
    The node thickness is sampled by the eruption's loop, as :func:`lavahazard.simulate`
    samples it: at most ``record_interval`` seconds apart, or (0, the default) whenever the fastest
    particle may have travelled ``record_travel`` raster spacings since the last sample (half
    of one by default; 0 for every internal step), and at the end of each ``run_one_step``,
    so the arrival time is late by at most the gap between two samples.
"""

from __future__ import annotations

import inspect
import math
import textwrap

import numpy as np
from landlab import Component, RasterModelGrid

from .effects import Effects
from .errors import ScenarioError, TerrainError
from .eruption import Eruption, check_particles, off_terrain, reference_thickness
from .fields import LANDLAB_FIELDS
from .scenario import SCHEMA, VentSection, check_keywords, check_vent, inputs_for, type_words
from .solver import LavaProperties, Numerics, SPHSolver
from .terrain import terrain_arrays
from .vents import Vent, lattice_in_cylinder

__all__ = ["LavaFlowSPH"]

_ELEVATION = "topographic__elevation"
_THICKNESS = "lava__thickness"
_ARRIVAL = "lava__arrival_time"
_TEMPERATURE = "lava__temperature"
_DEPOSIT = "lava__deposit_thickness"

#: The scenario keys that are keywords of the component, by section: every key of the
#: sections that describe the lava, its physics, the numerics and the maps, and the seed.
_KEYWORD_SECTIONS = {
    **{s: tuple(SCHEMA[s]) for s in ("physics", "lava", "numerics", "output")},
    "run": ("seed",),
}

#: Landlab's own wording for a field Landlab components already share (its
#: ``test_consistent_doc_names`` wants one doc string per field name across components).
_LANDLAB_DOCS = {_ELEVATION: "Land surface topographic elevation"}

#: The ``history`` of the component's datasets.
_HISTORY = "lavahazard.component.LavaFlowSPH"


def _field_info(name: str, intent: str, *, optional: bool = False) -> dict:
    units, doc = LANDLAB_FIELDS[name]
    return {
        "dtype": float,
        "intent": intent,
        "optional": optional,
        "units": units,
        "mapping": "node",
        "doc": _LANDLAB_DOCS.get(name, doc),
    }


class LavaFlowSPH(Component):
    """Lava flow over a Landlab raster, by the lavahazard SPH shallow-layer solver.

    Lava appears at vents (:meth:`add_vent`) or as an initial body (:meth:`add_lava`) and
    spreads as SPH columns under gravity with a Newtonian lubrication law; the thickness
    interpolated at the nodes is written to ``lava__thickness`` and the first time it
    reached ``thickness_threshold`` to ``lava__arrival_time`` (NaN where lava never
    came). Lava that leaves the grid or reaches a closed node is removed and counted as
    outflow. The physics is that of ``docs/physics.md``.

    Parameters
    ----------
    grid : landlab.RasterModelGrid
        Raster with square cells and ``topographic__elevation`` (m) at nodes; closed nodes
        (and NaN elevations) are nodata, where lava leaves the domain.

    Raises
    ------
    lavahazard.ScenarioError
        If a keyword is of the wrong type or outside its allowed range (the message names
        it, its value and the range), an effect is unknown or lacks the effect it needs, or
        ``min_dt > max_dt``.
    TypeError
        For a keyword that is not one of the component's (with the nearest name).
    lavahazard.TerrainError
        If the grid is not a ``RasterModelGrid`` (hexagonal, network and other grids are not
        supported), has no usable ``topographic__elevation``, or its cells are not square.

    References
    ----------
    Huppert, H. E. (1982). The propagation of two-dimensional and axisymmetric viscous
    gravity currents over a rigid horizontal surface. J. Fluid Mech. 121, 43-58.
    https://doi.org/10.1017/S0022112082001797

    Rodriguez-Paz, M., & Bonet, J. (2005). A corrected smooth particle hydrodynamics
    formulation of the shallow-water equations. Computers & Structures 83, 1396-1410.
    https://doi.org/10.1016/j.compstruc.2004.11.025


    Notes
    -----
    The keywords are the keys of the scenario's ``[physics]``, ``[lava]``, ``[numerics]``
    and ``[output]`` tables and ``[run] seed``, made from the one table that declares them
    (:data:`lavahazard.scenario.SCHEMA`), with the same meaning, defaults, allowed ranges and
    messages; ``None`` for a key stands for its default (an automatic value), and the
    ``accuracy`` preset fills in the ``[numerics]`` keywords not given, as in a scenario.
    ``particle_spacing`` defaults to half the grid spacing; ``particle_thickness`` to the
    thickness of the first body added with :meth:`add_lava`, else the lubrication scale
    ``(3 mu Q / (rho g))^(1/4)`` of the strongest vent, at least 0.1 m. ``effects`` always
    includes ``"viscous"``. :meth:`from_scenario` builds the component from a scenario.

    Examples
    --------
    >>> import numpy as np
    >>> from lavahazard.terrain import plane
    >>> from lavahazard.component import LavaFlowSPH
    >>> grid = plane(shape=(21, 41), spacing=5.0, slope_deg=10.0)
    >>> lava = LavaFlowSPH(grid, viscosity=1e4, particle_spacing=2.5)
    >>> lava.add_vent(30.0, 50.0, radius=5.0, effusion_rate=2.0)
    >>> for _ in range(3):
    ...     lava.run_one_step(20.0)
    >>> lava.current_time
    60.0
    >>> volume = grid.at_node["lava__thickness"].sum() * grid.dx**2
    >>> bool(abs(volume - lava.active_volume) < 0.02 * lava.active_volume)
    True
    """

    _name = "LavaFlowSPH"

    _unit_agnostic = False

    _cite_as = """@article{huppert1982propagation,
    author = {Huppert, Herbert E.},
    title = {The propagation of two-dimensional and axisymmetric viscous gravity
        currents over a rigid horizontal surface},
    journal = {Journal of Fluid Mechanics},
    volume = {121},
    pages = {43--58},
    year = {1982},
    doi = {10.1017/S0022112082001797}
    }
    @article{rodriguezpaz2005corrected,
    author = {Rodr{\\'i}guez-Paz, M. and Bonet, J.},
    title = {A corrected smooth particle hydrodynamics formulation of the
        shallow-water equations},
    journal = {Computers \\& Structures},
    volume = {83},
    number = {17},
    pages = {1396--1410},
    year = {2005},
    doi = {10.1016/j.compstruc.2004.11.025}
    }"""

    _info = {
        _ARRIVAL: _field_info(_ARRIVAL, "out"),
        _DEPOSIT: _field_info(_DEPOSIT, "out", optional=True),
        _THICKNESS: _field_info(_THICKNESS, "out"),
        _TEMPERATURE: _field_info(_TEMPERATURE, "out", optional=True),
        _ELEVATION: _field_info(_ELEVATION, "inout"),
    }

    def __init__(self, grid, **keywords):
        if not isinstance(grid, RasterModelGrid):
            # the kernels sample the terrain on a regular raster of square cells
            raise TerrainError(
                f"{self._name} runs on a landlab.RasterModelGrid with square cells only, got "
                f"a {type(grid).__name__}; build the terrain as a RasterModelGrid (e.g. "
                "lavahazard.terrain.read_dem, or RasterModelGrid(shape, xy_spacing=dx))"
            )
        if isinstance(keywords.get("effects"), str):
            keywords["effects"] = (keywords["effects"],)
        values = check_keywords(self._name, keywords, _KEYWORD_SECTIONS)
        self._effects = Effects.from_names(values["physics"]["effects"])
        # Output fields first, as Landlab's contract asks; the optional ones only with the
        # effect that makes them.
        for name, wanted in (
            (_THICKNESS, True),
            (_ARRIVAL, True),
            (_TEMPERATURE, self._effects.cooling),
            (_DEPOSIT, self._effects.solidification),
        ):
            if wanted and name not in grid.at_node:
                grid.add_empty(name, at="node", units=self._info[name]["units"])

        super().__init__(grid)

        self._lava = LavaProperties(**inputs_for("LavaProperties", values))
        if self._lava.yield_strength > 0.0 and not self._effects.bingham:
            raise ScenarioError(
                f"{self._name}: yield_strength = {self._lava.yield_strength!r} Pa acts only "
                "with the 'bingham' effect: add it, e.g. effects=('viscous', 'bingham')"
            )
        self._seed = values["run"]["seed"]
        numerics = inputs_for("Numerics", values)
        self._particle_thickness = numerics.pop("particle_thickness")
        if numerics["particle_spacing"] is None:
            numerics["particle_spacing"] = 0.5 * grid.dx
        # the solver's numerics but for h_ref, known when the solver is built
        self._numerics_inputs = numerics

        self._terrain = terrain_arrays(grid)
        self._elevation_seen = np.array(grid.at_node[_ELEVATION], dtype=np.float64)
        self._closed_seen = self._closed_at_node()
        self._solver = None
        output = values["output"]
        self._eruption = Eruption(
            grid, self._effects, terrain=self._terrain, name=self._name,
            thickness_threshold=output["thickness_threshold"],
            reconstruction=output["reconstruction"], record_interval=output["record_interval"],
            record_travel=output["record_travel"], history=_HISTORY,
        )  # fmt: skip
        self._deposit_written = np.zeros(self._terrain.elevation.shape)
        self._vents: list[Vent] = []
        self._current_time = 0.0
        grid.at_node[_THICKNESS].fill(0.0)
        grid.at_node[_ARRIVAL].fill(np.nan)
        if self._effects.cooling:
            grid.at_node[_TEMPERATURE].fill(np.nan)
        if self._effects.solidification:
            grid.at_node[_DEPOSIT].fill(0.0)

    @classmethod
    def _check(cls, section, name, value):
        """Validate one value against the scenario key ``[section] name``; return it."""
        if value is None:
            raise ScenarioError(f"{cls._name}: {name} = None: give a value")
        return check_keywords(cls._name, {name: value}, {section: (name,)})[section][name]

    # -- building from a scenario ---------------------------------------------------------
    @classmethod
    def from_scenario(cls, scenario, grid=None):
        """Build the component, its grid, vents and initial body from a scenario.

        Its eruption is the one :func:`lavahazard.simulate` runs
        (:meth:`lavahazard.eruption.Eruption.from_scenario`: the same solver, snapshot times
        and recording), so ``run_one_step(duration)`` takes the same steps as ``simulate``
        and :meth:`to_dataset` then returns the same dataset.

        Parameters
        ----------
        scenario : lavahazard.Scenario
        grid : landlab.RasterModelGrid, optional
            Terrain to use instead of the scenario's.

        Returns
        -------
        LavaFlowSPH
            The component; its grid is ``component.grid``.
        """
        eruption = Eruption.from_scenario(scenario, grid, history=_HISTORY, record=False)
        solver = eruption.solver
        keywords = {
            key: getattr(getattr(scenario, section), key)
            for section, keys in _KEYWORD_SECTIONS.items()
            for key in keys
        }
        keywords["particle_spacing"] = solver.numerics.particle_spacing
        keywords["particle_thickness"] = solver.numerics.particle_thickness
        if not solver.effects.bingham:
            keywords["yield_strength"] = 0.0  # a scenario may set it; it only acts with bingham
        comp = cls(eruption.grid, **keywords)
        comp._eruption = eruption
        comp._vents = list(solver.emitter.vents)
        comp._attach(solver)
        return comp

    # -- sources ---------------------------------------------------------------------------
    def add_vent(
        self,
        x,
        y,
        *,
        radius=5.0,
        effusion_rate=None,
        effusion_curve=None,
        effusion_decay=None,
        x2=None,
        y2=None,
    ):
        """Open a point vent at ``(x, y)``, or a fissure from ``(x, y)`` to ``(x2, y2)``.

        Parameters
        ----------
        x, y : float
            Vent centre, or first end of a fissure (m), on an open node of the grid.
        radius : float, optional
            Radius of the vent, or half-width of the fissure (m).
        effusion_rate : float, optional
            Constant effusion rate (m3 s-1) from now on.
        effusion_curve : sequence of (float, float), optional
            Effusion rate through time, ``[(t, Q), ...]``: ``t`` in s counted from now
            (from this call), strictly increasing; ``Q`` in m3 s-1; linear between points,
            zero before the first and after the last. Give this or ``effusion_rate``.
        effusion_decay : float, optional
            With ``effusion_rate``: e-folding time (s) of a rate that wanes from it,
            ``effusion_rate exp(-t / effusion_decay)``, ``t`` counted from now (the scenario's
            ``[[vents]] effusion_decay``).
        x2, y2 : float, optional
            Far end of a fissure (m); give both or neither.

        Raises
        ------
        lavahazard.ScenarioError
            If a value is out of range, the vent lies outside the grid or on a closed node,
            or neither or both of ``effusion_rate`` and ``effusion_curve`` are given.
        """
        given = {
            "x": x, "y": y, "radius": radius, "effusion_rate": effusion_rate,
            "effusion_curve": effusion_curve, "effusion_decay": effusion_decay,
            "x2": x2, "y2": y2,
        }  # fmt: skip
        v = check_vent(self._name, given, "add_vent")
        points = [(v["x"], v["y"])] + ([] if v["x2"] is None else [(v["x2"], v["y2"])])
        for px, py in points:
            self._check_on_grid("add_vent", px, py)
        vent = Vent.from_section(VentSection(**v), self._current_time)
        self._vents.append(vent)
        if self._solver is not None:
            self._solver.emitter.add_vent(vent)

    def add_lava(self, x, y, thickness, radius):
        """Place a cylinder of lava at rest, centred on ``(x, y)`` (m).

        The body is a square lattice of particles at the particle spacing sharing its
        exact volume ``pi radius^2 thickness`` (m3); the part on closed nodes or off the
        grid is removed as outflow at once.

        Parameters
        ----------
        x, y : float
            Centre of the body (m), on the grid.
        thickness : float
            Thickness of the body (m), > 0.
        radius : float
            Radius of the body (m), > 0.

        Raises
        ------
        lavahazard.ScenarioError
            If ``thickness`` or ``radius`` is not positive, or the centre is off the grid.
        """
        thickness = self._check("initial", "thickness", thickness)
        radius = self._check("initial", "radius", radius)
        x, y = self._check("initial", "x", x), self._check("initial", "y", y)
        self._check_on_grid("add_lava", x, y)
        spacing = self._numerics_inputs["particle_spacing"]
        px, py = lattice_in_cylinder(float(x), float(y), radius, spacing)
        pv = np.full(px.size, math.pi * radius**2 * thickness / px.size)
        self._eruption.bodies.append((float(x), float(y)))
        if self._solver is None:
            # the first body fixes the particle volume (its thickness is h_ref)
            self._build_solver(initial=(px, py, pv), thickness=thickness)
            return
        self._solver.add_body(px, py, pv)
        self._eruption.record()
        self._publish()

    def _check_on_grid(self, what, x, y):
        problem = off_terrain(self._terrain, x, y)
        if problem is not None:
            raise ScenarioError(f"{self._name}: {what} ({x}, {y}) m {problem}")

    # -- the solver ------------------------------------------------------------------------
    def _build_solver(self, initial=None, thickness=None):
        h_ref = reference_thickness(self._lava, self._vents, self._particle_thickness, thickness)
        if self._particle_thickness is not None:
            origin = "particle_thickness"
        elif thickness is not None:
            origin = "add_lava thickness"
        else:
            origin = (
                "the vents' thickness scale (3 mu Q / (rho g))^(1/4), from viscosity, density, "
                "gravity and the largest effusion rate; give particle_thickness instead"
            )
        spacing = self._numerics_inputs["particle_spacing"]
        check_particles(
            self._terrain, spacing, h_ref, self._name, cell="the grid's spacing", origin=origin,
            sections=False,
        )  # fmt: skip
        numerics = Numerics(**self._numerics_inputs, particle_thickness=h_ref)
        solver = SPHSolver(
            self._terrain, self._lava, numerics, vents=self._vents, initial=initial,
            seed=self._seed, effects=self._effects,
        )  # fmt: skip
        self._attach(solver)

    def _attach(self, solver):
        solver.t = self._current_time
        self._solver = solver
        self._lava = solver.lava
        self._terrain = solver.terrain
        solver.prepare()
        self._eruption.attach(solver)
        self._publish()

    def _closed_at_node(self):
        grid = self._grid
        return np.asarray(grid.status_at_node == grid.BC_NODE_IS_CLOSED)

    def _refresh_terrain(self):
        """Rebuild the terrain arrays and gradient if the topography or closed nodes changed."""
        z = self._grid.at_node[_ELEVATION]
        closed = self._closed_at_node()
        if np.array_equal(z, self._elevation_seen, equal_nan=True) and np.array_equal(
            closed, self._closed_seen
        ):
            return False
        ta = terrain_arrays(self._grid)
        self._terrain = ta
        self._eruption.recorder.terrain = ta
        if self._solver is not None:
            self._solver.set_terrain(ta)
        self._elevation_seen = np.array(z, dtype=np.float64)
        self._closed_seen = closed
        return True

    def _publish(self):
        """Copy the recorded fields into the grid; add newly solidified lava to the topography."""
        rec, at_node = self._eruption.recorder, self._grid.at_node
        at_node[_THICKNESS][:] = rec.thickness.ravel()
        at_node[_ARRIVAL][:] = rec.arrival_time.ravel()
        if rec.temperature is not None:
            at_node[_TEMPERATURE][:] = rec.temperature.ravel()
        deposit = None if self._solver is None else self._solver.deposit
        if deposit is not None:
            open_nodes = ~self._terrain.closed
            added = np.where(open_nodes, deposit - self._deposit_written, 0.0)
            if added.any():
                at_node[_ELEVATION] += added.ravel()
                self._elevation_seen = np.array(at_node[_ELEVATION], dtype=np.float64)
                self._deposit_written = np.where(open_nodes, deposit, self._deposit_written)
            at_node[_DEPOSIT][:] = self._deposit_written.ravel()

    def run_one_step(self, dt):
        """Advance the lava by ``dt`` (s), in as many internal steps as stability asks.

        The topography is re-read first (another component may have changed it). The
        internal steps are adaptive (advective, diffusive and emission limits); the last
        one lands exactly at ``current_time + dt``. ``lava__thickness`` holds the
        thickness at the end; ``lava__arrival_time`` is updated as the lava moves
        (``record_travel``) and at the end.

        Parameters
        ----------
        dt : float
            Duration to simulate (s), >= 0.

        Raises
        ------
        ValueError
            If ``dt`` is negative or not finite.
        lavahazard.SolverError
            If the internal step collapses (the message names the particle and why).
        """
        dt = float(dt)
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"{self._name}.run_one_step: dt must be finite and >= 0 s, got {dt}")
        self._refresh_terrain()
        stop = self._current_time + dt
        if self._solver is None and self._vents:
            self._build_solver()
        s = self._solver
        if s is not None and dt > 0.0:
            self._eruption.advance(stop)
            s.t = stop  # a run that ended early waits at rest until the end of the call
            self._publish()
        self._current_time = stop

    # -- state -----------------------------------------------------------------------------
    @property
    def current_time(self):
        """Time since the component was created (s)."""
        return self._current_time

    @property
    def eruption(self):
        """The :class:`lavahazard.eruption.Eruption` the component advances."""
        return self._eruption

    @property
    def solver(self):
        """The :class:`lavahazard.solver.SPHSolver` (None until there is lava to move)."""
        return self._solver

    @property
    def max_thickness(self):
        """Largest thickness each node has had (m), ndarray of float, shape (n_nodes,)."""
        return self._eruption.recorder.max_thickness.ravel().copy()

    @property
    def particles(self):
        """The SPH particles, as :func:`lavahazard.render.hazard_map` takes them.

        Returns
        -------
        dict of str to ndarray of float, shape (n_particles,)
            Copies of ``x``, ``y`` (m), ``volume`` (m3), ``smoothing_length`` (m),
            ``thickness`` (m), and ``temperature`` (K) with the ``cooling`` effect.
        """
        s = self._solver
        names = ["x", "y", "volume", "smoothing_length", "thickness"]
        if self._effects.cooling:
            names.append("temperature")
        if s is None:
            return {k: np.empty(0) for k in names}
        own = {"smoothing_length": "smoothing"}
        return {k: getattr(s, own.get(k, k)).copy() for k in names}

    @property
    def emitted_volume(self):
        """Volume erupted by the vents and placed as bodies so far (m3)."""
        return 0.0 if self._solver is None else self._solver.emitted_volume

    @property
    def active_volume(self):
        """Volume of the lava on the grid (m3)."""
        return 0.0 if self._solver is None else self._solver.active_volume

    @property
    def outflow_volume(self):
        """Volume that left the grid or reached closed nodes (m3)."""
        return 0.0 if self._solver is None else self._solver.outflow_volume

    @property
    def solidified_volume(self):
        """Volume frozen into the terrain (effect ``solidification``) (m3)."""
        return 0.0 if self._solver is None else self._solver.solidified_volume

    @property
    def effects(self):
        """The physical effects that are on, by name (``"viscous"`` first)."""
        return self._effects.names

    @property
    def vents(self):
        """The vents, as :class:`lavahazard.vents.Vent` (times on the component clock)."""
        return list(self._vents)

    def to_dataset(self, crs=None):
        """Return the current state as a result dataset, the one :func:`lavahazard.simulate` makes.

        Parameters
        ----------
        crs : str, optional
            Coordinate reference system of the grid (WKT or authority code); default the
            scenario's, for a component made by :meth:`from_scenario`.

        Returns
        -------
        xarray.Dataset
            :meth:`lavahazard.eruption.Eruption.dataset`: the maps, the vents, the stop
            causes and the run's attributes (``n_steps``, the ``implicit_*`` ones, the
            budget's), as :func:`lavahazard.simulate` returns them; ``topographic__elevation``
            is the grid's now (solidified lava included; NaN at closed nodes). Ready for
            :func:`lavahazard.render.hazard_map`.
        """
        return self._eruption.dataset(vents=self._vents, crs=crs)


def _keyword_docs() -> str:
    """The ``Parameters`` lines of the keywords, from the scenario keys they are."""
    out = []
    for section, keys in _KEYWORD_SECTIONS.items():
        for key in keys:
            meta = SCHEMA[section][key]
            unit = f" ({meta.unit})" if meta.unit else ""
            text = f"{meta.doc}{unit} ``[{section}] {key}``."
            body = textwrap.fill(text, 88, initial_indent=" " * 8, subsequent_indent=" " * 8)
            out.append(f"    {key} : {type_words(meta)}, optional\n{body}")
    return "\n".join(out) + "\n"


def _keyword_signature() -> inspect.Signature:
    first = [
        inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD)
        for name in ("self", "grid")
    ]
    keywords = [
        inspect.Parameter(key, inspect.Parameter.KEYWORD_ONLY, default=SCHEMA[section][key].default)
        for section, keys in _KEYWORD_SECTIONS.items()
        for key in keys
    ]
    return inspect.Signature(first + keywords)


# the keywords' lines close the Parameters section, which the class docstring opens with grid
LavaFlowSPH.__doc__ = LavaFlowSPH.__doc__.replace(
    "\n\n    Raises\n", "\n" + _keyword_docs() + "\n    Raises\n", 1
)
LavaFlowSPH.__init__.__signature__ = _keyword_signature()
