"""Scenario files: TOML in, a validated and frozen :class:`Scenario` out.

A scenario says everything a run needs: how long it lasts, the terrain, the lava, where it
erupts and how fast, the physics and the numerics. Every key, with its type, default, unit
and allowed range, is declared once in :data:`SCHEMA`; validation and the scenario reference
(:func:`schema_markdown`) are both driven from that table, so they cannot drift apart.

Everything a user can get wrong is caught when the file is loaded, before anything runs, and
raised as :class:`~lavahazard.errors.ScenarioError` whose message starts with the file and
names the ``[section] key``, the value and the allowed range with its unit::

    scenarios/x.toml: [lava] viscosity = -5.0 is out of range: must be in [0.001, 1e+15] Pa s

Sections and keys
-----------------
``[run]``, ``[terrain]``, ``[lava]``, ``[[vents]]`` (an array of tables, one per vent),
``[initial]`` (an optional body of lava present at the start), ``[physics]``, ``[numerics]``
and ``[output]``. ``lavahazard scenario reference`` prints the full table.

Overrides
---------
``section.key=value`` strings (the command line's ``--set``) change a scenario before it is
validated. The value is read as a TOML value (``1e5``, ``[600.0, 1800.0]``, ``true``,
``"text"``); what is not valid TOML is taken as a string, so ``--set terrain.crs=EPSG:32740``
works unquoted. ``vents.KEY=value`` sets ``KEY`` on every vent, ``vents.N.KEY=value`` on vent
``N`` (numbered from 0; ``N`` equal to the number of vents appends a new one), and an empty
value (``section.key=``) removes the key, which brings back its default.
"""

from __future__ import annotations

import copy
import dataclasses
import datetime
import difflib
import inspect
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ScenarioError, ScenarioProblems

__all__ = [
    "KNOWN_EFFECTS",
    "SCHEMA",
    "PRESETS",
    "Key",
    "Scenario",
    "RunSection",
    "TerrainSection",
    "LavaSection",
    "VentSection",
    "InitialSection",
    "PhysicsSection",
    "NumericsSection",
    "OutputSection",
    "schema_markdown",
]

#: Physical effects the solver knows, by the name used in ``[physics] effects``.
KNOWN_EFFECTS: frozenset[str] = frozenset(
    {
        "viscous",
        "bingham",
        "cooling",
        "crust",
        "heat_diffusion",
        "temperature_viscosity",
        "solidification",
        "inertia",
    }
)

#: Effects that need another one: effect -> (required effects, any of which will do).
EFFECT_REQUIRES: dict[str, tuple[str, ...]] = {
    "crust": ("cooling",),
    "heat_diffusion": ("cooling",),
    "temperature_viscosity": ("cooling",),
    "solidification": ("cooling", "bingham"),
}

#: The scenario shipped with the package, run by ``lavahazard run`` without a scenario file.
DEFAULT_SCENARIO: Path = Path(__file__).with_name("scenarios") / "synthetic_stratovolcano.toml"

_MAX_DURATION = 3.2e7  # s, about a year
_MAX_EFFUSION_RATE = 1.0e5  # m3 s-1, well above the largest historical basaltic rates
#: Most hazard-map updates a run may ask for: a non-zero ``[output] record_interval`` is at
#: least ``duration / MAX_RECORDS`` (a shorter one, below the resolution of the time itself,
#: never let a run advance).
MAX_RECORDS = 1.0e6
_SYNTHETIC_KINDS = ("flat", "plane", "cone", "bowl", "step", "channel")


# --------------------------------------------------------------------------------------------
# The schema
# --------------------------------------------------------------------------------------------

#: What each value type accepts, in words (for messages and the reference).
_TYPE_WORDS = {
    "float": "a number",
    "int": "an integer",
    "bool": "true or false",
    "str": "a string",
    "path": "a string (a file path)",
    "shape": "an array of two integers [rows, cols]",
    "floats": "an array of numbers",
    "strs": "an array of strings",
    "curve": "an array of [t, Q] pairs of numbers",
}


#: The Python type of each value type, for the classes made from the table.
_TYPE_ANNOTATIONS = {
    "float": "float",
    "int": "int",
    "bool": "bool",
    "str": "str",
    "path": "Path",
    "shape": "tuple[int, int]",
    "floats": "tuple[float, ...]",
    "strs": "tuple[str, ...]",
    "curve": "tuple[tuple[float, float], ...]",
}


@dataclass(frozen=True)
class Key:
    """Metadata of one scenario key: what it means and what it accepts.

    Attributes
    ----------
    type : str
        One of ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"path"``, ``"shape"`` (two
        integers), ``"floats"`` (array of numbers), ``"strs"`` (array of strings) or
        ``"curve"`` (array of ``[t, Q]`` pairs).
    default : object
        Value used when the key is absent (``None``: absent means "not set" or "automatic").
    unit : str
        Unit of the value (of each element, for arrays), ``""`` if dimensionless.
    lo, hi : float or None
        Bounds of the value (of each element, for arrays); ``None`` for unbounded.
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    choices : tuple of str or None
        The allowed strings (of each element, for arrays of strings).
    required : bool
        Whether the section must give the key.
    doc : str
        What the key means, for the reference and for messages.
    default_doc : str or None
        How to describe the default when it is not a plain value (e.g. "the file stem").
    to : str
        Where the value goes: ``"Class"`` for the field of the key's name of that class
        (``"LavaProperties"``, ``"Numerics"``), ``"Class.name"`` for a field or argument of
        another name (``"Numerics.c_adv"``, ``"GridRecorder.threshold"``), or the function that
        reads it (``"load_terrain"``). The classes that hold parameters are made from the keys
        that go to them (:func:`parameters`).
    """

    type: str
    default: Any = None
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    required: bool = False
    doc: str = ""
    default_doc: str | None = None
    to: str = ""

    @property
    def destination(self) -> tuple[str, str | None]:
        """``(class or function, field name or None)`` of :attr:`to`."""
        owner, _, name = self.to.partition(".")
        return owner, name or None

    def annotation(self) -> str:
        """The Python type of the key's value, as a dataclass annotation."""
        kind = _TYPE_ANNOTATIONS[self.type]
        return f"{kind} | None" if self.default is None and not self.required else kind

    def allowed(self) -> str:
        """Describe the allowed range or choices, without the unit.

        Returns
        -------
        str
            For example ``"> 0"``, ``"in (0, 1]"``, ``"one of 'euler', 'heun'"``, or ``""``
            when any value of the right type is accepted.
        """
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.lo is not None and self.hi is not None:
            left = "(" if self.lo_open else "["
            right = ")" if self.hi_open else "]"
            return f"in {left}{_num(self.lo)}, {_num(self.hi)}{right}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {_num(self.lo)}"
        if self.hi is not None:
            return f"{'<' if self.hi_open else '<='} {_num(self.hi)}"
        return ""

    def contains(self, number: float) -> bool:
        """Tell whether a number lies in the allowed range.

        Parameters
        ----------
        number : float
            Value to test, in the key's unit.

        Returns
        -------
        bool
        """
        if self.lo is not None and (number < self.lo or (self.lo_open and number == self.lo)):
            return False
        if self.hi is not None and (number > self.hi or (self.hi_open and number == self.hi)):
            return False
        return True


#: One line of help per section: (how it is written in TOML, what it holds).
SECTION_DOCS: dict[str, tuple[str, str]] = {
    "run": ("[run]", "How long to simulate and when to take snapshots."),
    "terrain": (
        "[terrain]",
        "The ground the lava flows on: a synthetic shape or a DEM file. Any other key is a "
        "parameter of the synthetic terrain function for `kind` (see the table below).",
    ),
    "lava": ("[lava]", "Material properties of the lava."),
    "vents": (
        "[[vents]]",
        "Where lava erupts and how fast; one `[[vents]]` table per vent (numbered from 0).",
    ),
    "initial": ("[initial]", "Optional body of lava present at the start of the run."),
    "physics": ("[physics]", "Which physical effects act on the lava."),
    "numerics": ("[numerics]", "Particles, time step and discretisation choices (SPH)."),
    "output": ("[output]", "What the hazard maps record."),
}

#: Every key of every section, with type, default, unit, range and meaning.
SCHEMA: dict[str, dict[str, Key]] = {
    "run": {
        "duration": Key(
            "float",
            to="simulate",
            unit="s",
            lo=0.0,
            lo_open=True,
            hi=_MAX_DURATION,
            required=True,
            doc="Simulated time after the eruption onset (t = 0).",
        ),
        "output_times": Key(
            "floats",
            to="Eruption.output_times",
            default=(),
            unit="s",
            lo=0.0,
            lo_open=True,
            doc="Times after onset at which lava-thickness snapshots are kept; strictly "
            "increasing, each at most `duration`.",
        ),
        "seed": Key(
            "int", to="SPHSolver.seed", default=1, lo=0, doc="Seed of the random number generator."
        ),
        "name": Key(
            "str",
            to="Eruption.name",
            doc="Name of the run, carried into the outputs.",
            default_doc="the scenario file name without `.toml`",
        ),
    },
    "terrain": {
        "kind": Key(
            "str",
            to="load_terrain",
            choices=(*_SYNTHETIC_KINDS, "file"),
            required=True,
            doc="A synthetic terrain, or `file` for a DEM read from `path`.",
        ),
        "shape": Key(
            "shape",
            to="load_terrain",
            unit="nodes",
            lo=3,
            hi=20000,
            doc="Synthetic terrains only: number of node rows and columns [rows, cols].",
            default_doc="the terrain function's default",
        ),
        "spacing": Key(
            "float",
            to="load_terrain",
            unit="m",
            lo=0.0,
            lo_open=True,
            doc="Synthetic terrains only: node spacing; node (0, 0) is at x = 0, y = 0.",
            default_doc="the terrain function's default",
        ),
        "path": Key(
            "path",
            to="load_terrain",
            doc="DEM file (`.asc` with its `.prj`, `.nc`, `.tif`); required when kind = "
            '"file". A relative path is read from the scenario file\'s folder.',
        ),
        "crs": Key(
            "str",
            to="load_terrain",
            doc="Coordinate reference system (WKT or an authority code such as `EPSG:32740`); "
            "for a file it replaces the CRS the file declares.",
            default_doc="the file's own CRS (none for synthetic terrains)",
        ),
        "nodata_value": Key(
            "float",
            to="load_terrain",
            unit="m",
            doc="DEM files only: elevation that marks missing data (e.g. the sea).",
            default_doc="the value the file declares",
        ),
        "description": Key(
            "str",
            to="Scenario",
            doc="What the terrain is and where to get it; quoted in the message when the DEM "
            "file is missing.",
        ),
    },
    "lava": {
        "density": Key(
            "float",
            to="LavaProperties",
            default=2500.0,
            unit="kg m-3",
            lo=500.0,
            hi=5000.0,
            doc="Bulk density of the lava.",
        ),
        "viscosity": Key(
            "float",
            to="LavaProperties",
            default=1.0e4,
            unit="Pa s",
            lo=1.0e-3,
            hi=1.0e15,
            doc="Dynamic (Newtonian) viscosity of the lava; with `temperature_viscosity`, the "
            "viscosity at `eruption_temperature`.",
        ),
        "yield_strength": Key(
            "float",
            to="LavaProperties",
            default=0.0,
            unit="Pa",
            lo=0.0,
            hi=1.0e7,
            doc="Bingham yield strength tau_y (effect `bingham`); with `temperature_viscosity`, "
            "its value at `eruption_temperature`.",
        ),
        "eruption_temperature": Key(
            "float",
            to="LavaProperties",
            default=1423.15,
            unit="K",
            lo=500.0,
            hi=2000.0,
            doc="Temperature of lava leaving the vent (effect `cooling`).",
        ),
        "ambient_temperature": Key(
            "float",
            to="LavaProperties",
            default=293.15,
            unit="K",
            lo=150.0,
            hi=500.0,
            doc="Temperature of the air and ground the lava loses heat to.",
        ),
        "solidus_temperature": Key(
            "float",
            to="LavaProperties",
            default=1253.15,
            unit="K",
            lo=500.0,
            hi=2000.0,
            doc="Below this temperature a particle freezes into the terrain (effect "
            "`solidification`).",
        ),
        "emissivity": Key(
            "float",
            to="LavaProperties",
            default=0.95,
            lo=0.0,
            hi=1.0,
            doc="Emissivity of the lava surface.",
        ),
        "heat_capacity": Key(
            "float",
            to="LavaProperties",
            default=1150.0,
            unit="J kg-1 K-1",
            lo=100.0,
            hi=5000.0,
            doc="Specific heat capacity of the lava.",
        ),
        "latent_heat": Key(
            "float",
            to="LavaProperties",
            default=3.5e5,
            unit="J kg-1",
            lo=0.0,
            hi=2.0e6,
            doc="Latent heat of crystallisation, released as the lava crystallises between "
            "`eruption_temperature` and `solidus_temperature` (effect `cooling`, with "
            "`crystals_grown`; Harris & Rowland 2001: 3.5e5 for basalt).",
        ),
        "crystals_grown": Key(
            "float",
            to="LavaProperties",
            default=0.0,
            lo=0.0,
            hi=1.0,
            doc="Volume fraction of crystals the lava grows as it cools from "
            "`eruption_temperature` to `solidus_temperature` (effect `cooling`): its latent "
            "heat slows the core's cooling (FLOWGO's basic crystallisation, Harris & Rowland "
            "2001: 0.45 for Mauna Loa 1984; 0.89 in DOWNFLOWGO's Piton de la Fournaise "
            "template). 0: no latent heat.",
        ),
        "convective_coefficient": Key(
            "float",
            to="LavaProperties",
            default=10.0,
            unit="W m-2 K-1",
            lo=0.0,
            hi=1000.0,
            doc="Heat transfer coefficient of forced/free convection at the surface.",
        ),
        "ground_conductivity": Key(
            "float",
            to="LavaProperties",
            default=0.0,
            unit="W m-1 K-1",
            lo=0.0,
            hi=100.0,
            doc="Thermal conductivity for conduction into the ground through a boundary layer "
            "of `ground_layer` thickness (0: no basal loss).",
        ),
        "ground_layer": Key(
            "float",
            to="LavaProperties",
            default=1.0,
            unit="m",
            lo=0.0,
            lo_open=True,
            hi=100.0,
            doc="Thickness of the thermal boundary layer for conduction into the ground.",
        ),
        "thermal_conductivity": Key(
            "float",
            to="LavaProperties",
            default=2.0,
            unit="W m-1 K-1",
            lo=0.0,
            hi=100.0,
            doc="Thermal conductivity of the lava, for heat exchange between neighbouring "
            "particles (effect `heat_diffusion`).",
        ),
        "viscosity_law": Key(
            "str",
            to="LavaProperties",
            default="exponential",
            choices=("exponential", "vft"),
            doc="Viscosity-temperature law (effect `temperature_viscosity`): `exponential`, "
            "mu = viscosity * exp(viscosity_b (T_erupt - T)) (Dragoni 1989), or `vft`, "
            "log10 mu = vft_a + vft_b / (T - vft_c) (Giordano et al. 2008).",
        ),
        "viscosity_b": Key(
            "float",
            to="LavaProperties",
            default=0.04,
            unit="K-1",
            lo=0.0,
            hi=1.0,
            doc="Rate of the exponential viscosity law.",
        ),
        "vft_a": Key(
            "float",
            to="LavaProperties",
            default=-4.86,
            lo=-20.0,
            hi=20.0,
            doc="VFT constant A (log10 Pa s); the defaults are the anhydrous andesite melt of "
            "Vetere et al. (2006, Chem. Geol. 228, 233-245).",
        ),
        "vft_b": Key(
            "float",
            to="LavaProperties",
            default=8198.0,
            unit="K",
            lo=0.0,
            hi=1.0e5,
            doc="VFT constant B (K).",
        ),
        "vft_c": Key(
            "float",
            to="LavaProperties",
            default=530.0,
            unit="K",
            lo=0.0,
            hi=1500.0,
            doc="VFT constant C (K).",
        ),
        "yield_b": Key(
            "float",
            to="LavaProperties",
            default=0.01,
            unit="Pa",
            lo=0.0,
            hi=1.0e6,
            doc="Yield strength rise with cooling, tau_y = yield_strength + yield_b "
            "(exp(yield_c (T_erupt - T)) - 1) (Dragoni 1989), with `temperature_viscosity` "
            "and `bingham`.",
        ),
        "yield_c": Key(
            "float",
            to="LavaProperties",
            default=0.08,
            unit="K-1",
            lo=0.0,
            hi=1.0,
            doc="Rate of the yield-strength law.",
        ),
        "crust_cover": Key(
            "float",
            to="LavaProperties",
            default=0.9,
            lo=0.0,
            hi=1.0,
            doc="Crust cover of a still surface, f_c in f = f_c exp(-crust_cover_decay |u|) "
            "(effect `crust`; Harris & Rowland 2001: 0.9 for a poorly insulated basalt channel, "
            "1 for a heavily crusted one).",
        ),
        "crust_cover_decay": Key(
            "float",
            to="LavaProperties",
            default=0.16,
            unit="s m-1",
            lo=0.0,
            hi=100.0,
            doc="How fast the crust cover opens with the flow's speed (effect `crust`; Harris & "
            "Rowland 2001: 0.16 poorly insulated, 0.00756 heavily crusted).",
        ),
    },
    "vents": {
        "x": Key("float", to="Vent", unit="m", required=True, doc="Easting of the vent centre."),
        "y": Key("float", to="Vent", unit="m", required=True, doc="Northing of the vent centre."),
        "radius": Key(
            "float",
            to="Vent",
            default=5.0,
            unit="m",
            lo=0.0,
            lo_open=True,
            doc="Radius of the vent (of the band around a fissure) over which lava appears.",
        ),
        "effusion_rate": Key(
            "float",
            to="Vent",
            unit="m3 s-1",
            lo=0.0,
            hi=_MAX_EFFUSION_RATE,
            doc="Constant effusion rate from the onset to the end of the run (give this or "
            "`effusion_curve`).",
        ),
        "effusion_decay": Key(
            "float",
            to="Vent",
            unit="s",
            lo=0.0,
            lo_open=True,
            hi=1.0e9,
            doc="With `effusion_rate`: the rate wanes exponentially from it, Q(t) = "
            "effusion_rate exp(-t / effusion_decay), the waning of an eruption that drains a "
            "pressurised reservoir (Wadge 1981); the e-folding time. Sampled as a piecewise-"
            "linear curve of 16 points per e-folding time over 40 of them (its volume within "
            "0.05 % of the exponential's).",
        ),
        "effusion_curve": Key(
            "curve",
            to="Vent",
            unit="s, m3 s-1",
            lo=0.0,
            doc="Effusion rate through time as [[t, Q], ...] (t in s after onset, strictly "
            "increasing; Q in m3 s-1), linear between points and zero before the first "
            "and after the last point; at least 2 points (give this or `effusion_rate`).",
        ),
        "x2": Key(
            "float",
            to="Vent",
            unit="m",
            doc="Easting of the far end of a fissure vent (give `x2` and `y2` together).",
        ),
        "y2": Key(
            "float",
            to="Vent",
            unit="m",
            doc="Northing of the far end of a fissure vent (give `x2` and `y2` together).",
        ),
    },
    "initial": {
        "shape": Key(
            "str",
            to="build_solver",
            choices=("cylinder", "box"),
            required=True,
            doc="Form of the initial body: a cylinder (`x`, `y`, `radius`) or a box "
            "(`x_min`, `x_max`, `y_min`, `y_max`).",
        ),
        "x": Key("float", to="build_solver", unit="m", doc="Cylinder only: easting of the centre."),
        "y": Key(
            "float", to="build_solver", unit="m", doc="Cylinder only: northing of the centre."
        ),
        "radius": Key(
            "float",
            to="build_solver",
            unit="m",
            lo=0.0,
            lo_open=True,
            doc="Cylinder only: radius.",
        ),
        "x_min": Key("float", to="build_solver", unit="m", doc="Box only: west edge."),
        "x_max": Key("float", to="build_solver", unit="m", doc="Box only: east edge."),
        "y_min": Key("float", to="build_solver", unit="m", doc="Box only: south edge."),
        "y_max": Key("float", to="build_solver", unit="m", doc="Box only: north edge."),
        "thickness": Key(
            "float",
            to="build_solver",
            unit="m",
            lo=0.0,
            lo_open=True,
            required=True,
            doc="Uniform thickness of the body.",
        ),
    },
    "physics": {
        "effects": Key(
            "strs",
            to="Effects",
            default=("viscous",),
            choices=tuple(sorted(KNOWN_EFFECTS)),
            doc="Physical effects acting on the lava, by name.",
        ),
        "gravity": Key(
            "float",
            to="LavaProperties",
            default=9.81,
            unit="m s-2",
            lo=0.1,
            hi=30.0,
            doc="Acceleration of gravity.",
        ),
    },
    "numerics": {
        "accuracy": Key(
            "str",
            to="PRESETS",
            default="balanced",
            choices=("fast", "balanced", "accurate"),
            doc="Preset of the numerical choices (lavahazard.scenario.PRESETS): it fills in "
            "the [numerics] keys the scenario does not set; a key the scenario sets wins. "
            "'fast' takes 4 times longer Euler steps (c_diff 0.4); 'accurate' Heun's "
            "second-order steps (c_diff 0.2) with a wider kernel (smoothing_factor 2.5); "
            "'balanced' is the other keys' defaults. The particle spacing is not part of a "
            "preset. docs/accuracy.md gives each preset's measured error and cost.",
        ),
        "particle_spacing": Key(
            "float",
            to="Numerics",
            unit="m",
            lo=0.0,
            lo_open=True,
            doc="Initial distance between SPH particles.",
            default_doc="half the terrain spacing",
        ),
        "particle_thickness": Key(
            "float",
            to="Numerics",
            unit="m",
            lo=0.0,
            lo_open=True,
            doc="Lava thickness one particle carries when it is emitted.",
            default_doc="automatic",
        ),
        "cfl": Key(
            "float",
            to="Numerics.c_adv",
            default=0.25,
            lo=0.0,
            lo_open=True,
            hi=1.0,
            doc="Advective time-step factor C_adv (dt <= cfl * h / wave speed).",
        ),
        "c_diff": Key(
            "float",
            to="Numerics",
            default=0.1,
            lo=0.0,
            lo_open=True,
            hi=1.0,
            doc="Diffusive (viscous) time-step factor (dt <= c_diff * h^2 / diffusivity).",
        ),
        "integrator": Key(
            "str",
            to="Numerics",
            default="euler",
            choices=("euler", "heun", "implicit"),
            doc="Time integrator: explicit Euler, Heun (second order), or implicit (the "
            "surface at the new time level; steps not bounded by the diffusive limit).",
        ),
        "smoothing_factor": Key(
            "float",
            to="Numerics",
            default=2.0,
            lo=1.75,
            hi=4.0,
            doc="Kernel support radius divided by the particle spacing (below 1.75 particles clump "
            "and the step collapses: measured at 1.5).",
        ),
        "variable_smoothing": Key(
            "bool",
            to="Numerics",
            default=True,
            doc="Let each particle's smoothing length follow the local particle density.",
        ),
        "max_smoothing_ratio": Key(
            "float",
            to="Numerics",
            default=4.0,
            lo=1.0,
            hi=20.0,
            doc="Largest ratio of a particle's smoothing length to its initial one.",
        ),
        "terrain_gradient": Key(
            "str",
            to="Numerics",
            default="central",
            choices=("forward", "central", "sobel"),
            doc="Finite-difference stencil for the terrain slope.",
        ),
        "well_balanced": Key(
            "bool",
            to="Numerics",
            default=True,
            doc="Balance the surface gradient so that lava at rest stays at rest.",
        ),
        "gradient_correction": Key(
            "bool",
            to="Numerics",
            default=True,
            doc="Correct SPH gradients for incomplete kernel support.",
        ),
        "gradient_form": Key(
            "str",
            to="Numerics",
            default="adjoint",
            choices=("adjoint", "spiky"),
            doc="Pair weighting of the surface gradient: 'adjoint' (the transpose of the "
            "height summation; a lake comes to rest with a variable smoothing length) or "
            "'spiky' (the seed's spiky kernel and particle areas).",
        ),
        "viscosity_smoothing": Key(
            "float",
            to="Numerics",
            default=0.0,
            lo=0.0,
            hi=1.0,
            doc="Weight of the neighbour average in the smoothed viscous mobility.",
        ),
        "min_separation": Key(
            "float",
            to="Numerics",
            lo=0.0,
            hi=0.9,
            doc="Particles closer than this many local spacings are pushed apart (0: off); "
            "the spacing follows the particles' SPH thickness, or with the implicit "
            "integrator's grid solve the grid's thickness under each particle at the step's "
            "end.",
            default_doc="0.6; 0.9 with the implicit integrator's grid solve",
        ),
        "min_dt": Key(
            "float",
            to="Numerics",
            unit="s",
            lo=0.0,
            lo_open=True,
            doc="Smallest time step allowed; below it the run stops with an error.",
            default_doc="no limit",
        ),
        "max_dt": Key(
            "float",
            to="Numerics",
            unit="s",
            lo=0.0,
            lo_open=True,
            doc="Largest time step allowed.",
            default_doc="no limit",
        ),
        "solver_tolerance": Key(
            "float",
            to="Numerics",
            default=1.0e-8,
            lo=0.0,
            lo_open=True,
            hi=0.1,
            doc="Implicit integrator, Newton step: relative residual at which each stage's "
            "Newton solve stops.",
        ),
        "implicit_step": Key(
            "str",
            to="Numerics",
            default="newton",
            choices=("newton", "picard"),
            doc="Implicit integrator, grid solve: the step. 'newton': two-stage L-stable "
            "SDIRK, each stage solved by semismooth Newton on the full nonlinearity; "
            "'picard': linearly implicit backward Euler with the face mobilities frozen, a "
            "predictor at the step's start and a corrector at the larger of each cell's start "
            "and predicted heights (three sparse solves of M-matrices, positive and "
            "conservative; 5-25 times cheaper, but at the default tolerance 10-14 % short of "
            "explicit Euler on the default scene's hour, docs/validation.md).",
        ),
        "implicit_tolerance": Key(
            "float",
            to="Numerics",
            default=0.1,
            lo=0.0,
            lo_open=True,
            hi=1.0,
            doc="Implicit integrator, grid solve: largest local error of a step, as a share of "
            "the lava's volume (the accuracy controller that picks the step; 0.1 keeps the "
            "Huppert fronts within 1 %, docs/performance.md).",
        ),
        "cell_margin": Key(
            "float",
            to="Numerics",
            default=0.1,
            lo=0.0,
            lo_open=True,
            hi=1.0,
            doc="Largest growth of a particle's smoothing length in one step, as a share of "
            "the largest smoothing length (it sizes the neighbour search's cells).",
        ),
    },
    "output": {
        "thickness_threshold": Key(
            "float",
            to="GridRecorder.threshold",
            default=0.1,
            unit="m",
            lo=0.0,
            lo_open=True,
            hi=1000.0,
            doc="Thickness above which a node counts as reached by lava (arrival time, footprint).",
        ),
        "record_interval": Key(
            "float",
            to="Eruption.record_interval",
            default=0.0,
            unit="s",
            lo=0.0,
            doc="Longest time between updates of the hazard maps, at least duration / 1e6; 0 "
            "updates them as the lava moves (see record_travel). The implicit integrator "
            "updates them at the start of a step that would pass the next update time rather "
            "than shorten that step.",
        ),
        "record_travel": Key(
            "float",
            to="Eruption.record_travel",
            default=0.5,
            unit="1",
            lo=0.0,
            hi=10.0,
            doc="With record_interval = 0: the maps are updated whenever a particle may have "
            "moved this many raster spacings since the last update (the arrival times are "
            "then late by at most the time the lava takes to move that far); 0 updates them "
            "every step.",
        ),
        "reconstruction": Key(
            "str",
            to="GridRecorder.reconstruction",
            default="columns",
            choices=("columns", "kernel"),
            doc="How the particles are drawn on the maps: 'columns' puts each particle's SPH "
            "kernel on the nodes the particles' columns cover only (within 0.9 sqrt(V/h) of a "
            "particle), with its whole volume; 'kernel' the whole kernel, whose tails put the "
            "footprint's edge 5-11 % of a Huppert current's radius outward (docs/validation.md).",
        ),
    },
}

#: The ``[numerics] accuracy`` presets: the values a preset gives the ``[numerics]`` keys a
#: scenario leaves out (measured in docs/accuracy.md; "balanced" is the keys' defaults).
PRESETS: dict[str, dict[str, Any]] = {
    "fast": {"integrator": "euler", "c_diff": 0.4, "smoothing_factor": 2.0},
    "balanced": {
        key: SCHEMA["numerics"][key].default for key in ("integrator", "c_diff", "smoothing_factor")
    },
    "accurate": {"integrator": "heun", "c_diff": 0.2, "smoothing_factor": 2.5},
}


def type_words(meta: Key) -> str:
    """The type of a key's value as a numpydoc docstring writes it, e.g. ``{'euler', 'heun'}``."""
    if meta.choices is not None and meta.type == "str":
        return "{" + ", ".join(repr(c) for c in meta.choices) + "}"
    words = {"floats": "tuple of float", "strs": "tuple of str", "shape": "tuple of int"}
    return words.get(meta.type, _TYPE_ANNOTATIONS[meta.type])


def keys_to(owner: str) -> dict[str, tuple[str, str, Key]]:
    """The keys whose value goes to ``owner`` (:attr:`Key.to`), in the table's order.

    Parameters
    ----------
    owner : str
        A class or function named in :attr:`Key.to`, e.g. ``"Numerics"``.

    Returns
    -------
    dict of str to (str, str, Key)
        ``{name at owner: (section, key, Key)}``.
    """
    out = {}
    for section, keys in SCHEMA.items():
        for key, meta in keys.items():
            where, name = meta.destination
            if where == owner:
                out[name or key] = (section, key, meta)
    return out


def _field_doc(section: str, key: str, meta: Key) -> str:
    unit = f" ({meta.unit})" if meta.unit else ""
    return f"{meta.doc}{unit} ``[{section}] {key}``."


def parameters(owner: str, *, required: Iterable[str] = ()):
    """Make a class a frozen, keyword-only dataclass of the keys that go to ``owner``.

    Each key of :data:`SCHEMA` whose :attr:`Key.to` names ``owner`` becomes a field, with the
    key's type and default (none for a required key), and a line of the class docstring's
    ``Attributes`` with its meaning and unit; fields the class declares itself follow them.
    The table is so the only place a parameter is written.

    Parameters
    ----------
    owner : str
        The name the keys give in :attr:`Key.to` (usually the class's own name).
    required : iterable of str
        Fields to leave without a default although their key has one (a value the scenario
        leaves automatic, which the class's builder always works out).

    Returns
    -------
    callable
        The class decorator.
    """
    return lambda cls: _declared(cls, keys_to(owner), frozenset(required))


def _section(name: str):
    """Make a class the frozen, keyword-only dataclass of the keys of ``SCHEMA[name]``."""
    items = {key: (name, key, meta) for key, meta in SCHEMA[name].items()}
    return lambda cls: _declared(cls, items, frozenset())


def _declared(cls, items: Mapping[str, tuple[str, str, Key]], required: frozenset):
    own = dict(cls.__dict__.get("__annotations__", {}))
    annotations, lines = {}, []
    for name, (section, key, meta) in items.items():
        annotations[name] = meta.annotation()
        if not (meta.required or name in required):
            setattr(cls, name, meta.default)
        lines.append(f"{name} : {meta.annotation()}\n    {_field_doc(section, key, meta)}")
    cls.__annotations__ = {**annotations, **own}
    doc = inspect.cleandoc(cls.__doc__ or "")
    cls.__doc__ = doc + "\n\nAttributes\n----------\n" + "\n".join(lines)
    return dataclass(frozen=True, kw_only=True)(cls)


def _apply_preset(numerics: dict, given: Mapping) -> None:
    """Fill the ``[numerics]`` keys not in ``given`` from the ``accuracy`` preset, in place."""
    for key, value in PRESETS.get(numerics["accuracy"], {}).items():
        if key not in given:
            numerics[key] = value


# --------------------------------------------------------------------------------------------
# The sections
# --------------------------------------------------------------------------------------------


@_section("run")
class RunSection:
    """``[run]``: duration, snapshot times, seed and name."""


@_section("terrain")
class TerrainSection:
    """``[terrain]``: a synthetic terrain or a DEM file.

    ``path`` is absolute (checked to exist); ``params`` holds every other key of
    ``[terrain]``, passed as keywords to ``lavahazard.terrain.SYNTHETIC_TERRAINS[kind]``.
    """

    params: dict = field(default_factory=dict, hash=False)

    @property
    def is_synthetic(self) -> bool:
        """bool: True unless the terrain is read from a file."""
        return self.kind != "file"


@_section("lava")
class LavaSection:
    """``[lava]``: material properties (``docs/physics.md`` gives the laws)."""


@_section("vents")
class VentSection:
    """One ``[[vents]]`` table: a point or fissure vent and its eruption rate.

    Exactly one of ``effusion_rate`` and ``effusion_curve`` is set (``effusion_decay`` wanes
    an ``effusion_rate``); ``x2`` and ``y2`` are both set (a fissure, whose rate is the total,
    not per unit length) or both ``None``.
    """

    @property
    def curve(self) -> tuple[tuple[float, float], ...] | None:
        """The piecewise-linear ``(t, Q)`` curve the vent erupts, or None for a constant rate.

        ``effusion_curve`` as given; with ``effusion_decay`` ``tau``, the exponential
        ``effusion_rate exp(-t / tau)`` sampled every ``tau / DECAY_POINTS_PER_EFOLD`` up to
        ``DECAY_EFOLDS tau``: the chord of each segment overestimates its volume by
        ``(h / tau)^2 / 12``, 0.03 % (at most 0.05 % of the volume up to a time inside a
        segment), and the rate is zero after the last point (below ``e^-40`` of the start).
        """
        if self.effusion_curve is not None or self.effusion_decay is None:
            return self.effusion_curve
        return decay_curve(self.effusion_rate, self.effusion_decay)

    @property
    def is_fissure(self) -> bool:
        """bool: True for a fissure (``x2`` and ``y2`` given)."""
        return self.x2 is not None

    def effusion_at(self, t):
        """Effusion rate at times after onset.

        A constant ``effusion_rate`` holds from the onset (``t >= 0``) on, for ever. An
        ``effusion_curve`` is interpolated linearly between its points, and the rate is
        **zero before its first point and after its last** (it is never extrapolated): to keep
        lava coming until the end of the run, end the curve at or after ``[run] duration``.

        Parameters
        ----------
        t : float or array_like of float
            Time after the eruption onset (s).

        Returns
        -------
        float or ndarray of float
            Effusion rate (m3 s-1), of the shape of ``t``.
        """
        t_arr = np.asarray(t, dtype=np.float64)
        curve = self.curve
        if curve is None:
            rate = np.where(t_arr >= 0.0, self.effusion_rate, 0.0)
        else:
            times, rates = np.asarray(curve, dtype=np.float64).T
            rate = np.interp(t_arr, times, rates, left=0.0, right=0.0)
        return float(rate) if rate.ndim == 0 else rate

    def erupted_volume(self, t0: float, t1: float) -> float:
        """Volume erupted between two times: the exact integral of :meth:`effusion_at`.

        Parameters
        ----------
        t0, t1 : float
            Start and end of the interval (s after onset); ``t1 < t0`` gives the negative of
            the volume from ``t1`` to ``t0``.

        Returns
        -------
        float
            Erupted volume (m3).
        """
        if t1 < t0:
            return -self.erupted_volume(t1, t0)
        curve = self.curve
        if curve is None:
            return float(self.effusion_rate) * (max(t1, 0.0) - max(t0, 0.0))
        from .vents import curve_volume

        times, rates = np.asarray(curve, dtype=np.float64).T
        return curve_volume(times, rates, t0, t1)


#: Sampling of an exponentially waning rate (``effusion_decay``): points per e-folding time,
#: and e-folding times covered.
DECAY_POINTS_PER_EFOLD = 16
DECAY_EFOLDS = 40


def decay_curve(rate: float, decay: float) -> tuple[tuple[float, float], ...]:
    """``(t, Q)`` points of ``rate exp(-t / decay)`` (m3 s-1), the curve of ``effusion_decay``."""
    n = DECAY_POINTS_PER_EFOLD * DECAY_EFOLDS
    t = np.linspace(0.0, DECAY_EFOLDS * decay, n + 1)
    return tuple((float(a), float(rate * math.exp(-a / decay))) for a in t)


@_section("initial")
class InitialSection:
    """``[initial]``: a body of lava present at the start.

    A cylinder uses ``x``, ``y``, ``radius``, a box ``x_min``, ``x_max``, ``y_min``,
    ``y_max``; the fields of the other shape are ``None``.
    """

    @property
    def volume(self) -> float:
        """float: Volume of the body (m3)."""
        if self.shape == "cylinder":
            return math.pi * self.radius**2 * self.thickness
        return (self.x_max - self.x_min) * (self.y_max - self.y_min) * self.thickness

    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding box of the body.

        Returns
        -------
        tuple of float
            ``(x_min, x_max, y_min, y_max)`` (m).
        """
        if self.shape == "cylinder":
            return (
                self.x - self.radius,
                self.x + self.radius,
                self.y - self.radius,
                self.y + self.radius,
            )
        return (self.x_min, self.x_max, self.y_min, self.y_max)


@_section("physics")
class PhysicsSection:
    """``[physics]``: effects and constants."""


@_section("numerics")
class NumericsSection:
    """``[numerics]``: particles, time step and discretisation.

    ``accuracy`` names the :data:`PRESETS` entry that filled in the keys the scenario did
    not set; a ``None`` is worked out when the solver is built
    (:func:`lavahazard.eruption.build_solver`).
    """


@_section("output")
class OutputSection:
    """``[output]``: what the hazard maps record."""


_SECTION_CLASSES = {
    "run": RunSection,
    "terrain": TerrainSection,
    "lava": LavaSection,
    "vents": VentSection,
    "initial": InitialSection,
    "physics": PhysicsSection,
    "numerics": NumericsSection,
    "output": OutputSection,
}


# --------------------------------------------------------------------------------------------
# The scenario
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: one attribute per section.

    Build it with :meth:`from_toml`, :meth:`from_dict` or :meth:`default`; every value has
    been checked against :data:`SCHEMA`. Two scenarios are equal when their sections are,
    wherever they came from.

    Attributes
    ----------
    run, terrain, lava, physics, numerics, output
        The sections (see :class:`RunSection` and the others).
    vents : tuple of VentSection
        The ``[[vents]]``, possibly empty when there is an ``[initial]`` body.
    initial : InitialSection or None
        The ``[initial]`` body, if any.
    text : str
        TOML source of the scenario, with the overrides applied.
    path : pathlib.Path or None
        Absolute path of the scenario file, ``None`` for one built from a dict.
    source : str
        Where the scenario came from, as messages name it (the path as given).
    ensemble : dict or None
        The raw ``[ensemble]`` table, validated by :mod:`lavahazard.ensemble`.

    Examples
    --------
    >>> from lavahazard.scenario import Scenario
    >>> s = Scenario.default().with_overrides(["lava.viscosity=1e6"])
    >>> s.lava.viscosity
    1000000.0
    """

    run: RunSection
    terrain: TerrainSection
    lava: LavaSection
    vents: tuple[VentSection, ...]
    initial: InitialSection | None
    physics: PhysicsSection
    numerics: NumericsSection
    output: OutputSection
    ensemble: dict | None = field(default=None, compare=False, repr=False)
    text: str = field(default="", compare=False, repr=False)
    path: Path | None = field(default=None, compare=False)
    source: str = field(default="<dict>", compare=False, repr=False)
    _base_dir: Path = field(default=Path("."), compare=False, repr=False)

    # -- construction ---------------------------------------------------------------------

    @classmethod
    def from_toml(cls, path, overrides: Iterable[str] | Mapping[str, Any] = ()) -> Scenario:
        """Load, override and validate a TOML scenario file.

        Parameters
        ----------
        path : str or os.PathLike
            The scenario file. Relative paths inside it are read from its folder.
        overrides : iterable of str, or mapping
            ``"section.key=value"`` strings (see the module docstring), or a mapping from
            ``"section.key"`` to a Python value.

        Returns
        -------
        Scenario

        Raises
        ------
        ScenarioError
            If the file cannot be read, is not valid TOML, or any value is invalid.
        """
        source = os.fspath(path)
        file = Path(path).expanduser()
        try:
            text = file.read_bytes().decode("utf-8")
        except FileNotFoundError:
            raise ScenarioError(
                f"{source}: scenario file not found (tried {file.absolute()})"
            ) from None
        except IsADirectoryError:
            raise ScenarioError(f"{source}: is a folder, not a scenario file") from None
        except UnicodeDecodeError as exc:
            raise ScenarioError(f"{source}: not UTF-8 text, as TOML must be ({exc})") from None
        except OSError as exc:
            raise ScenarioError(f"{source}: cannot read the scenario file ({exc})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{source}: malformed TOML: {exc}") from None
        return cls._build(
            data,
            text=text,
            overrides=overrides,
            source=source,
            path=file.absolute(),
            base_dir=file.absolute().parent,
        )

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, base_dir=None, source: str = "<dict>"
    ) -> Scenario:
        """Validate a scenario given as a dict of sections (as ``tomllib`` returns it).

        Parameters
        ----------
        data : mapping
            ``{"run": {...}, "terrain": {...}, "vents": [{...}, ...], ...}``.
        base_dir : str or os.PathLike, optional
            Folder against which a relative ``[terrain] path`` is read (default: the
            current folder).
        source : str, optional
            Name of the scenario in error messages.

        Returns
        -------
        Scenario
        """
        if not isinstance(data, Mapping):
            raise ScenarioError(
                f"{source}: a scenario is a table of sections, got {type(data).__name__}"
            )
        base = Path(base_dir if base_dir is not None else ".").expanduser().absolute()
        return cls._build(
            _plain_data(data), text=None, overrides=(), source=source, path=None, base_dir=base
        )

    @classmethod
    def default(cls) -> Scenario:
        """Load the scenario shipped with the package (a synthetic stratovolcano).

        Returns
        -------
        Scenario
        """
        return cls.from_toml(DEFAULT_SCENARIO)

    def with_overrides(self, overrides: Iterable[str] | Mapping[str, Any]) -> Scenario:
        """Return a new, validated scenario with some values changed.

        Parameters
        ----------
        overrides : iterable of str, or mapping
            ``"section.key=value"`` strings, or a mapping from ``"section.key"`` to a value.

        Returns
        -------
        Scenario
        """
        data = tomllib.loads(self.text) if self.text else self.to_dict()
        return type(self)._build(
            data,
            text=self.text,
            overrides=overrides,
            source=self.source,
            path=self.path,
            base_dir=self._base_dir,
        )

    @classmethod
    def _build(cls, data, *, text, overrides, source, path, base_dir) -> Scenario:
        applied = _apply_overrides(data, overrides, source)
        if applied:
            data = applied[0]
        default_name = path.stem if path is not None else "scenario"
        sections = _validate(data, source=source, base_dir=base_dir, default_name=default_name)
        if applied or text is None:
            done = []  # overrides already in the text, when it was re-serialised before
            first = text.partition("\n")[0] if text else ""
            if first.startswith(f"# {source} with overrides: "):
                done = [first.removeprefix(f"# {source} with overrides: ")]
            header = ""
            if applied:
                header = f"# {source} with overrides: {', '.join(done + applied[1])}\n"
            text = header + _dumps(data)
        return cls(**sections, text=text, path=path, source=source, _base_dir=base_dir)

    # -- export ---------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Every value of the scenario, defaults included, as plain TOML types.

        Keys whose value is ``None`` (not set, automatic) are left out, as TOML has no null;
        ``[terrain] path`` is absolute. ``Scenario.from_dict(s.to_dict()) == s``.

        Returns
        -------
        dict
        """
        out: dict[str, Any] = {}
        for name in ("run", "terrain", "lava", "initial", "physics", "numerics", "output"):
            section = getattr(self, name)
            if section is not None:
                out[name] = _section_to_dict(section)
        out["vents"] = [_section_to_dict(v) for v in self.vents]
        if self.ensemble is not None:
            out["ensemble"] = copy.deepcopy(self.ensemble)
        return out

    def to_toml(self) -> str:
        """Every value of the scenario, defaults included, as TOML text.

        Returns
        -------
        str
        """
        return _dumps(self.to_dict())

    # -- derived quantities ---------------------------------------------------------------

    def erupted_volume(self, t0: float = 0.0, t1: float | None = None) -> float:
        """Volume all vents erupt between two times (the initial body not included).

        Parameters
        ----------
        t0 : float, optional
            Start (s after onset), default 0.
        t1 : float, optional
            End (s after onset), default ``[run] duration``.

        Returns
        -------
        float
            Volume (m3).
        """
        t1 = self.run.duration if t1 is None else t1
        return float(sum(v.erupted_volume(t0, t1) for v in self.vents))

    def summary(self) -> str:
        """Say in a few lines what the scenario does, for people.

        Returns
        -------
        str
        """
        run, ter = self.run, self.terrain
        lines = [f"scenario {run.name!r} ({self.source})"]
        snap = ", ".join(_num(t) for t in run.output_times) or "none"
        lines.append(f"  run       {_num(run.duration)} s; snapshots at {snap} s; seed {run.seed}")
        if ter.is_synthetic:
            shape, spacing = _synthetic_grid(ter)
            what = f"synthetic {ter.kind!r}"
            if shape is not None and spacing is not None:
                what += (
                    f", {shape[0]} x {shape[1]} nodes at {_num(spacing)} m "
                    f"({_num((shape[1] - 1) * spacing)} m x "
                    f"{_num((shape[0] - 1) * spacing)} m)"
                )
            if ter.params:
                what += "; " + ", ".join(f"{k} = {_show(v)}" for k, v in ter.params.items())
        else:
            what = f"DEM {ter.path}"
        if ter.crs:
            what += f"; CRS {ter.crs}"
        lines.append(f"  terrain   {what}")
        lines.append(
            f"  lava      density {_num(self.lava.density)} kg m-3, "
            f"viscosity {_num(self.lava.viscosity)} Pa s"
        )
        for i, vent in enumerate(self.vents):
            where = f"({_num(vent.x)}, {_num(vent.y)})"
            if vent.is_fissure:
                where = f"fissure {where} to ({_num(vent.x2)}, {_num(vent.y2)})"
            if vent.effusion_curve is not None:
                rate = f"curve of {len(vent.effusion_curve)} points"
            elif vent.effusion_decay is not None:
                rate = (
                    f"{_num(vent.effusion_rate)} m3 s-1 waning with e-folding time "
                    f"{_num(vent.effusion_decay)} s"
                )
            else:
                rate = f"{_num(vent.effusion_rate)} m3 s-1"
            vol = vent.erupted_volume(0.0, run.duration)
            lines.append(
                f"  vent {i:<4} {where} m, radius {_num(vent.radius)} m, {rate}; "
                f"{vol:.4g} m3 over the run"
            )
        if self.initial is not None:
            ini = self.initial
            if ini.shape == "cylinder":
                form = f"cylinder at ({_num(ini.x)}, {_num(ini.y)}) m, radius {_num(ini.radius)} m"
            else:
                form = (
                    f"box x in [{_num(ini.x_min)}, {_num(ini.x_max)}] m, "
                    f"y in [{_num(ini.y_min)}, {_num(ini.y_max)}] m"
                )
            lines.append(f"  initial   {form}, {_num(ini.thickness)} m thick; {ini.volume:.4g} m3")
        total = self.erupted_volume() + (self.initial.volume if self.initial else 0.0)
        lines.append(f"  volume    {total:.4g} m3 of lava in all by the end of the run")
        num = self.numerics
        spacing = (
            "half the terrain spacing"
            if num.particle_spacing is None
            else f"{_num(num.particle_spacing)} m"
        )
        lines.append(
            f"  physics   {', '.join(self.physics.effects)}; g = {_num(self.physics.gravity)} m s-2"
        )
        lines.append(
            f"  numerics  particle spacing {spacing}; {num.integrator}, "
            f"cfl {_num(num.cfl)}, c_diff {_num(num.c_diff)}"
        )
        return "\n".join(lines)


def _section_to_dict(section) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if f.name == "params":
            out.update(copy.deepcopy(value))
        elif value is not None:
            out[f.name] = _plain(value)
    return out


def _plain(value):
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def _plain_data(value):
    """Python values (NumPy scalars and arrays, tuples, paths) as plain TOML-like values.

    ``None`` in a table means "key absent" and is dropped.
    """
    if isinstance(value, Mapping):
        return {str(k): _plain_data(v) for k, v in value.items() if v is not None}
    if isinstance(value, np.ndarray):
        return _plain_data(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, list | tuple):
        return [_plain_data(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


# --------------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------------

_DELETE = object()


def _parse_override(text: str, source: str) -> tuple[str, str]:
    if not isinstance(text, str) or "=" not in text:
        raise ScenarioError(
            f"{source}: --set {text!r}: expected section.key=value, e.g. lava.viscosity=1e5"
        )
    dotted, _, value = text.partition("=")
    return dotted.strip(), value.strip()


def _override_value(raw: str, meta: Key | None):
    """Read the text of an override as a TOML value (strings may go unquoted)."""
    if raw == "":
        return _DELETE
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    if meta is None:
        return value
    if meta.type in ("str", "path") and not isinstance(value, str):
        return raw  # e.g. --set run.name=2024 is the name "2024"
    if meta.type == "strs" and isinstance(value, str):
        return [item.strip() for item in value.split(",") if item.strip()]
    if meta.type == "floats" and isinstance(value, str):
        try:
            return tomllib.loads(f"v = [{raw}]")["v"]  # --set run.output_times=600,1800
        except tomllib.TOMLDecodeError:
            return value
    return value


def _set(table: dict, key: str, value) -> None:
    if value is _DELETE:
        table.pop(key, None)
    else:
        table[key] = copy.deepcopy(value)


def _apply_overrides(data, overrides, source):
    """Apply overrides to a copy of ``data``; return ``(data, descriptions)``, or ``None``."""
    if isinstance(overrides, str):
        overrides = [overrides]
    if isinstance(overrides, Mapping):
        items = []
        for k, v in overrides.items():
            v = _plain_data(v)
            items.append((str(k), _DELETE if v is None else v, f"{k}={_show(v)}"))
    else:
        items = []
        for text in overrides:
            dotted, raw = _parse_override(text, source)
            parts = dotted.split(".")
            meta = SCHEMA.get(parts[0], {}).get(parts[-1])
            items.append((dotted, _override_value(raw, meta), f"{dotted}={raw}"))
    if not items:
        return None
    data = copy.deepcopy(dict(data))
    for dotted, value, described in items:
        parts = dotted.split(".")
        bad = ScenarioError(
            f"{source}: --set {described}: expected section.key=value, vents.key=value or "
            "vents.N.key=value"
        )
        if any(not p for p in parts):
            raise bad
        if parts[0] == "vents":
            vents = data.setdefault("vents", [])
            if not isinstance(vents, list) or not all(isinstance(v, dict) for v in vents):
                raise ScenarioError(f"{source}: vents must be an array of tables ([[vents]])")
            if len(parts) == 1:
                if value is _DELETE:
                    data.pop("vents")
                else:
                    data["vents"] = copy.deepcopy(value)
            elif len(parts) == 2:
                if not vents:
                    raise ScenarioError(
                        f"{source}: --set {described}: the scenario has no [[vents]]; add "
                        f"one with vents.0.x=..., vents.0.y=..., vents.0.effusion_rate=..."
                    )
                for vent in vents:
                    _set(vent, parts[1], value)
            elif len(parts) == 3 and parts[1].isdigit():
                n = int(parts[1])
                if n > len(vents):
                    raise ScenarioError(
                        f"{source}: --set {described}: vent {n} does not exist; the scenario "
                        f"has {len(vents)} vent(s), numbered from 0 (vent {len(vents)} "
                        "appends a new one)"
                    )
                if n == len(vents):
                    vents.append({})
                _set(vents[n], parts[2], value)
            else:
                raise bad
        elif len(parts) == 2:
            section = data.setdefault(parts[0], {})
            if not isinstance(section, dict):
                raise ScenarioError(
                    f"{source}: --set {described}: [{parts[0]}] is not a table in the scenario"
                )
            _set(section, parts[1], value)
            if not section and parts[0] not in SCHEMA:
                data.pop(parts[0])
        else:
            raise bad
    return data, [d for _, _, d in items]


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------

_INVALID = object()


def _num(x) -> str:
    """Format a number for people: ``3600``, ``0.25``, ``1e+15``."""
    if isinstance(x, bool) or not isinstance(x, int | float | np.integer | np.floating):
        return str(x)
    if isinstance(x, int | np.integer):
        return str(x)
    short = f"{x:g}"
    if not math.isfinite(x) or float(short) == x:
        return short
    full = repr(float(x))  # shortest exact form, e.g. 7647049.0 or 369059.9
    return full[:-2] if full.endswith(".0") else full


def _suggest(word: str, candidates: Iterable[str]) -> str | None:
    close = difflib.get_close_matches(word, list(candidates), n=1, cutoff=0.6)
    return close[0] if close else None


def _unit(meta: Key) -> str:
    return f" {meta.unit}" if meta.unit else ""


def _expected(meta: Key) -> str:
    words = _TYPE_WORDS[meta.type]
    if meta.unit and meta.type in ("float", "floats", "shape"):
        words += f" ({meta.unit})"
    return words


class _WrongType(Exception):
    pass


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _as_float(v) -> float:
    if not _is_number(v):
        raise _WrongType
    return float(v)


def _as_int(v) -> int:
    if not isinstance(v, int) or isinstance(v, bool):
        raise _WrongType
    return v


def _as_bool(v) -> bool:
    if not isinstance(v, bool):
        raise _WrongType
    return v


def _as_str(v) -> str:
    if not isinstance(v, str):
        raise _WrongType
    return v


def _as_list(v) -> list:
    if not isinstance(v, list | tuple):
        raise _WrongType
    return list(v)


def _as_shape(v) -> tuple[int, int]:
    items = _as_list(v)
    if len(items) != 2:
        raise _WrongType
    return tuple(_as_int(i) for i in items)


def _as_curve(v) -> tuple[tuple[float, float], ...]:
    points = []
    for point in _as_list(v):
        pair = _as_list(point)
        if len(pair) != 2:
            raise _WrongType
        points.append((_as_float(pair[0]), _as_float(pair[1])))
    return tuple(points)


_COERCE: dict[str, Callable[[Any], Any]] = {
    "float": _as_float,
    "int": _as_int,
    "bool": _as_bool,
    "str": _as_str,
    "path": lambda v: Path(_as_str(v)).expanduser(),
    "shape": _as_shape,
    "floats": lambda v: tuple(_as_float(i) for i in _as_list(v)),
    "strs": lambda v: tuple(_as_str(i) for i in _as_list(v)),
    "curve": _as_curve,
}


def _check_value(meta: Key, raw, where: str, problems: ScenarioProblems):
    """Coerce ``raw`` to the key's type and check its range; ``_INVALID`` on failure."""
    try:
        value = _COERCE[meta.type](raw)
    except _WrongType:
        problems.add(f"{where} = {_show(raw)}: expected {_expected(meta)}")
        return _INVALID
    if meta.type in ("str", "path") and not str(value).strip():
        problems.add(f"{where} = {_show(raw)}: must not be empty")
        return _INVALID
    # (label, checked value, value as written) for each number or string to check
    if meta.type == "curve":
        labelled = [
            (f"{where}[{i}][{j}]", x, raw[i][j])
            for i, point in enumerate(value)
            for j, x in enumerate(point)
        ]
    elif meta.type in ("floats", "strs", "shape"):
        labelled = [(f"{where}[{i}]", x, raw[i]) for i, x in enumerate(value)]
    else:
        labelled = [(where, value, raw)]
    ok = True
    for label, item, written in labelled:
        if meta.choices is not None:
            if item not in meta.choices:
                hint = _suggest(item, meta.choices)
                hint = f"; did you mean {hint!r}?" if hint else ""
                problems.add(f"{label} = {_show(written)}: must be {meta.allowed()}{hint}")
                ok = False
        elif isinstance(item, float) and not math.isfinite(item):
            problems.add(f"{label} = {_show(written)}: must be a finite number")
            ok = False
        elif _is_number(item) and not meta.contains(item):
            problems.add(
                f"{label} = {_show(written)} is out of range: must be {meta.allowed()}{_unit(meta)}"
            )
            ok = False
    return value if ok else _INVALID


def _unknown_key(section: str, key: str, where: str, allowed: Iterable[str]) -> str:
    allowed = list(allowed)
    hint = _suggest(key, allowed)
    if hint:
        return f"{where} {key}: unknown key; did you mean {hint!r}?"
    elsewhere = [s for s, keys in SCHEMA.items() if key in keys and s != section]
    if elsewhere:
        return f"{where} {key}: unknown key; it belongs in {SECTION_DOCS[elsewhere[0]][0]}"
    return f"{where} {key}: unknown key; the keys of {where} are: {', '.join(allowed)}"


def _read_table(section: str, table, where: str, problems: ScenarioProblems, *, extra_ok=False):
    """Check one table against its schema; return (values with defaults, extra keys)."""
    schema = SCHEMA[section]
    values: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    for key, raw in table.items():
        meta = schema.get(key)
        if meta is None:
            if extra_ok:
                extra[key] = raw
            else:
                problems.add(_unknown_key(section, key, where, schema))
            continue
        values[key] = _check_value(meta, raw, f"{where} {key}", problems)
    for key, meta in schema.items():
        if key not in values:
            if meta.required:
                unit = f", {meta.unit}" if meta.unit else ""
                allowed = f", {meta.allowed()}" if meta.allowed() else ""
                problems.add(
                    f"{where} {key}: missing required key ({meta.doc.rstrip('.')}{unit}{allowed})"
                )
                values[key] = _INVALID
            else:
                values[key] = meta.default
    return values, extra


def _synthetic_function(kind: str):
    from .terrain import SYNTHETIC_TERRAINS

    return SYNTHETIC_TERRAINS[kind]


def _synthetic_grid(terrain: TerrainSection):
    """Shape and spacing a synthetic terrain will have (the function's defaults if not given)."""
    sig = inspect.signature(_synthetic_function(terrain.kind))

    def default(name):
        p = sig.parameters.get(name)
        return None if p is None or p.default is inspect.Parameter.empty else p.default

    shape = terrain.shape if terrain.shape is not None else default("shape")
    spacing = terrain.spacing if terrain.spacing is not None else default("spacing")
    return (
        tuple(shape) if shape is not None else None,
        float(spacing) if spacing is not None else None,
    )


def _check_terrain_params(kind: str, extra: dict, where: str, problems: ScenarioProblems) -> dict:
    """Check the extra [terrain] keys against the synthetic function's signature."""
    file_keys = [k for k in SCHEMA["terrain"] if k not in ("shape", "spacing")]
    if kind == "file":
        for key in extra:
            problems.add(
                _unknown_key("terrain", key, where, file_keys)
                + ' (kind = "file" takes no terrain-function parameters)'
            )
        return {}
    try:
        func = _synthetic_function(kind)
    except KeyError:
        problems.add(
            f'{where} kind = "{kind}": no such synthetic terrain in '
            "lavahazard.terrain.SYNTHETIC_TERRAINS"
        )
        return {}
    sig = inspect.signature(func)
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.parameters.values())
    accepted = {
        name: p
        for name, p in sig.parameters.items()
        if name not in ("shape", "spacing")
        and p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    }
    params: dict[str, Any] = {}
    for key, raw in extra.items():
        p = accepted.get(key)
        if p is None and not takes_any:
            hint = _suggest(key, accepted)
            keys = ", ".join(["kind", "shape", "spacing", "crs", *accepted])
            msg = f'{where} {key}: unknown key for kind = "{kind}"'
            msg += f"; did you mean {hint!r}?" if hint else ""
            problems.add(f"{msg} (the keys of [terrain] for {kind!r} are: {keys})")
            continue
        default = p.default if p is not None else inspect.Parameter.empty
        value = raw
        if isinstance(default, bool):
            if not isinstance(raw, bool):
                problems.add(f"{where} {key} = {_show(raw)}: expected true or false")
                continue
        elif isinstance(default, int):
            if not isinstance(raw, int) or isinstance(raw, bool):
                problems.add(f"{where} {key} = {_show(raw)}: expected an integer")
                continue
        elif isinstance(default, float):
            if not _is_number(raw):
                problems.add(f"{where} {key} = {_show(raw)}: expected a number")
                continue
            value = float(raw)
            if not math.isfinite(value):
                problems.add(f"{where} {key} = {_show(raw)}: must be a finite number")
                continue
        elif isinstance(default, str) and not isinstance(raw, str):
            problems.add(f"{where} {key} = {_show(raw)}: expected a string")
            continue
        params[key] = value
    for name, p in accepted.items():
        if p.default is inspect.Parameter.empty and name not in params:
            problems.add(f'{where} {name}: missing required key for kind = "{kind}"')
    return params


def _inside(x: float, y: float, extent) -> bool:
    width, height = extent
    return 0.0 <= x <= width and 0.0 <= y <= height


def _validate(data: Mapping, *, source: str, base_dir: Path, default_name: str) -> dict:
    """Check a scenario dict; return the keyword arguments of :class:`Scenario`."""
    problems = ScenarioProblems(source)

    # -- sections ---------------------------------------------------------------------
    tables: dict[str, Any] = {}
    for name, value in data.items():
        if name not in SCHEMA and name != "ensemble":
            hint = _suggest(name, SCHEMA)
            owners = [s for s, keys in SCHEMA.items() if name in keys]
            if hint:
                problems.add(f"[{name}]: unknown section; did you mean {SECTION_DOCS[hint][0]}?")
            elif owners and not isinstance(value, dict | list):
                problems.add(
                    f"{name}: a key outside any section; it belongs in {SECTION_DOCS[owners[0]][0]}"
                )
            else:
                problems.add(
                    f"[{name}]: unknown section; the sections are: "
                    + ", ".join(SECTION_DOCS[s][0] for s in SCHEMA)
                )
        elif name == "ensemble":
            # validated by lavahazard.ensemble, which owns its keys
            if not isinstance(value, dict):
                problems.add(f"[ensemble]: expected a table of keys, got {_show(value)}")
            else:
                tables[name] = value
        elif name == "vents":
            if isinstance(value, dict):
                problems.add(
                    "[vents]: write each vent as an [[vents]] table (an array of "
                    "tables), not [vents]"
                )
            elif not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                problems.add("vents: expected [[vents]] tables, one per vent")
            else:
                tables[name] = value
        elif not isinstance(value, dict):
            problems.add(f"{SECTION_DOCS[name][0]}: expected a table of keys, got {_show(value)}")
        else:
            tables[name] = value
    for name in ("run", "terrain"):
        if name not in data:
            problems.add(f"[{name}]: missing required section ({SECTION_DOCS[name][1]})")
    problems.raise_if_any()

    # -- keys, one by one ----------------------------------------------------------------
    run, _ = _read_table("run", tables["run"], "[run]", problems)
    ter, extra = _read_table("terrain", tables["terrain"], "[terrain]", problems, extra_ok=True)
    lava, _ = _read_table("lava", tables.get("lava", {}), "[lava]", problems)
    vents = [
        _read_table("vents", v, f"[vents.{i}]", problems)[0]
        for i, v in enumerate(tables.get("vents", []))
    ]
    initial = None
    if "initial" in tables:
        initial, _ = _read_table("initial", tables["initial"], "[initial]", problems)
    physics, _ = _read_table("physics", tables.get("physics", {}), "[physics]", problems)
    numerics, _ = _read_table("numerics", tables.get("numerics", {}), "[numerics]", problems)
    _apply_preset(numerics, tables.get("numerics", {}))
    output, _ = _read_table("output", tables.get("output", {}), "[output]", problems)
    params: dict[str, Any] = {}
    if ter["kind"] is not _INVALID:
        params = _check_terrain_params(ter["kind"], extra, "[terrain]", problems)
    problems.raise_if_any()

    # -- keys against each other ---------------------------------------------------------
    if run["name"] is None:
        run["name"] = default_name
    times = run["output_times"]
    for i, t in enumerate(times):
        if t > run["duration"]:
            problems.add(
                f"[run] output_times[{i}] = {_num(t)} is after the end of the run: "
                f"must be <= duration = {_num(run['duration'])} s"
            )
        if i and t <= times[i - 1]:
            problems.add(
                f"[run] output_times = {_show(list(times))}: must be strictly "
                f"increasing (item {i} = {_num(t)} s follows {_num(times[i - 1])} s)"
            )

    interval, duration = output["record_interval"], run["duration"]
    if interval is not _INVALID and duration is not _INVALID:
        shortest = duration / MAX_RECORDS
        if 0.0 < interval < shortest:
            problems.add(
                f"[output] record_interval = {_num(interval)} s is out of range: must be 0 "
                f"(every step) or at least duration / {MAX_RECORDS:.0e} = {_num(shortest)} s"
            )

    _check_terrain_keys(ter, base_dir, problems)
    ter["params"] = params

    for i, vent in enumerate(vents):
        _check_vent(vent, f"[vents.{i}]", problems)

    if initial is not None:
        _check_initial(initial, problems)

    _check_together(physics, numerics, problems, "[physics] ", "[numerics] ")
    problems.raise_if_any()

    # -- the scenario as a whole ---------------------------------------------------------
    vent_objs = tuple(VentSection(**v) for v in vents)
    initial_obj = InitialSection(**initial) if initial is not None else None
    terrain_obj = TerrainSection(**ter)
    if initial_obj is None and sum(v.erupted_volume(0.0, run["duration"]) for v in vent_objs) <= 0:
        problems.add(
            "nothing erupts: add a [[vents]] table with an effusion_rate or effusion_curve "
            "that is non-zero during the run, or an [initial] body of lava"
        )
    if terrain_obj.is_synthetic:
        _check_extent(terrain_obj, vent_objs, initial_obj, problems)
    problems.raise_if_any()

    return dict(
        run=RunSection(**run),
        terrain=terrain_obj,
        lava=LavaSection(**lava),
        vents=vent_objs,
        initial=initial_obj,
        physics=PhysicsSection(**physics),
        numerics=NumericsSection(**numerics),
        output=OutputSection(**output),
        ensemble=copy.deepcopy(tables.get("ensemble")),
    )


def _check_together(
    physics: dict, numerics: dict, problems: ScenarioProblems, phys="", num=""
) -> None:
    """The checks of ``[physics]`` and ``[numerics]`` keys against each other.

    ``phys`` and ``num`` start the keys' names in the messages (``"[physics] "`` in a file).
    """
    effects = physics["effects"]
    if effects is _INVALID:
        return
    if not effects:
        problems.add(
            f"{phys}effects = []: list at least one effect (known: "
            + ", ".join(repr(e) for e in sorted(KNOWN_EFFECTS))
            + ")"
        )
    for e in sorted({e for e in effects if effects.count(e) > 1}):
        problems.add(f"{phys}effects: {e!r} is listed more than once")
    for e in effects:
        needs = EFFECT_REQUIRES.get(e, ())
        if needs and not any(n in effects for n in needs):
            problems.add(
                f"{phys}effects: {e!r} needs "
                + " or ".join(repr(n) for n in needs)
                + " in the effects list too"
            )
    low, high = numerics["min_dt"], numerics["max_dt"]
    if low is not None and high is not None and _INVALID not in (low, high) and low > high:
        problems.add(
            f"{num}min_dt = {_num(low)} s is above max_dt = {_num(high)} s: must be <= max_dt"
        )


def check_keywords(
    source: str, given: Mapping[str, Any], sections: Mapping[str, Iterable[str]]
) -> dict[str, dict[str, Any]]:
    """Validate keyword arguments that are scenario keys, as a scenario file's are.

    The keys are named without their section (the Landlab component's keywords), so each
    name is the key of one section only. ``None`` stands for an absent key (its default).
    The ``[numerics] accuracy`` preset fills in the ``[numerics]`` keys not given.

    Parameters
    ----------
    source : str
        What the messages start with (e.g. ``"LavaFlowSPH"``).
    given : mapping of str to object
        The keyword values.
    sections : mapping of str to iterable of str
        The keys each section offers as keywords.

    Returns
    -------
    dict of str to dict
        ``{section: {key: value}}``, with a value (the default where not given) for every
        offered key.

    Raises
    ------
    TypeError
        For a name that is not an offered key (as Python does for an unknown keyword).
    ScenarioError
        For a value of the wrong type or out of its range, naming the key, the value and the
        range; for effects that lack the effect they need, and ``min_dt > max_dt``.
    """
    owner = {key: section for section, keys in sections.items() for key in keys}
    for name in given:
        if name not in owner:
            hint = _suggest(name, owner)
            hint = f"; did you mean {hint!r}?" if hint else ""
            raise TypeError(f"{source}: unexpected keyword argument {name!r}{hint}")
    problems = ScenarioProblems(source)
    values: dict[str, dict[str, Any]] = {section: {} for section in sections}
    for key, section in owner.items():
        meta = SCHEMA[section][key]
        raw = given.get(key)
        if raw is None:
            values[section][key] = meta.default
        else:
            values[section][key] = _check_value(meta, _plain_data(raw), key, problems)
    if "numerics" in values:
        numerics_given = {k for k in sections["numerics"] if given.get(k) is not None}
        _apply_preset(values["numerics"], numerics_given)
    problems.raise_if_any()
    if "physics" in values and "numerics" in values:
        _check_together(values["physics"], values["numerics"], problems)
    problems.raise_if_any()
    return values


def check_vent(source: str, given: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Validate one vent given as keywords, as a ``[[vents]]`` table is validated.

    Parameters
    ----------
    source : str
        What the messages start with (e.g. ``"LavaFlowSPH"``).
    given : mapping of str to object
        The ``[[vents]]`` keys given (``None`` for an absent one).
    where : str
        How the messages name the vent (e.g. ``"add_vent"``).

    Returns
    -------
    dict of str to object
        Every key of ``[[vents]]``, with its default where not given.

    Raises
    ------
    ScenarioError
        Naming the key, the value and the allowed range, as for a scenario file.
    """
    problems = ScenarioProblems(source)
    values, _ = _read_table("vents", _plain_data(dict(given)), where, problems)
    problems.raise_if_any()
    _check_vent(values, where, problems)
    problems.raise_if_any()
    return values


def inputs_for(owner: str, values) -> dict[str, Any]:
    """The values of the keys that go to ``owner`` (:func:`keys_to`), by their name there.

    Parameters
    ----------
    owner : str
        E.g. ``"LavaProperties"`` or ``"Numerics"``.
    values : Scenario or mapping
        A scenario, or ``{section: {key: value}}`` (:func:`check_keywords`'s result).

    Returns
    -------
    dict of str to object
    """
    if isinstance(values, Mapping):
        return {name: values[s][k] for name, (s, k, _) in keys_to(owner).items()}
    return {name: getattr(getattr(values, s), k) for name, (s, k, _) in keys_to(owner).items()}


def _check_terrain_keys(ter: dict, base_dir: Path, problems: ScenarioProblems) -> None:
    kind = ter["kind"]
    crs = ter.get("crs")
    if isinstance(crs, str):
        import pyproj

        try:
            pyproj.CRS.from_user_input(crs)
        except pyproj.exceptions.CRSError as exc:
            first = str(exc).splitlines()[0] if str(exc) else "unrecognised"
            problems.add(
                f"[terrain] crs = {crs!r}: not a coordinate reference system pyproj knows "
                f"({first}); give WKT or an authority code such as 'EPSG:32740'"
            )
    if kind == "file":
        for key in ("shape", "spacing"):
            if ter[key] is not None:
                problems.add(
                    f"[terrain] {key}: only for synthetic terrains; a DEM file's "
                    f"{key} comes from the file"
                )
        if ter["path"] is None:
            problems.add(
                '[terrain] path: missing required key (kind = "file" reads the DEM from this file)'
            )
        elif ter["path"] is not _INVALID:
            given = ter["path"]
            full = (base_dir / given).resolve()
            if not full.is_file():
                what = "is a folder, not a DEM file" if full.is_dir() else "file not found"
                about = ter.get("description")
                about = f" This is {about}." if about else ""
                problems.add(
                    f'[terrain] path = "{given}": {what}; tried {full}.{about} Put the DEM '
                    f"there, or point [terrain] path at your copy (a relative path is read "
                    f"from the scenario's folder, {base_dir}), or on the command line: "
                    f"--set terrain.path=/path/to/{full.name}"
                )
            else:
                ter["path"] = full
    elif kind is not _INVALID:
        for key in ("path", "nodata_value"):
            if ter[key] is not None:
                problems.add(
                    f'[terrain] {key}: only for kind = "file", not for the '
                    f'synthetic kind = "{kind}"'
                )


def _check_vent(vent: dict, where: str, problems: ScenarioProblems) -> None:
    rate, curve = vent["effusion_rate"], vent["effusion_curve"]
    if rate is None and curve is None:
        problems.add(
            f"{where}: no eruption rate; give effusion_rate (m3 s-1) or "
            "effusion_curve ([[t, Q], ...] in s and m3 s-1)"
        )
    elif rate is not None and curve is not None:
        problems.add(f"{where}: effusion_rate and effusion_curve are both given; keep one")
    if vent["effusion_decay"] is not None and rate is None:
        problems.add(
            f"{where} effusion_decay: wanes an effusion_rate; give effusion_rate (the rate "
            "at the onset, m3 s-1) with it, or put the waning into effusion_curve"
        )
    if curve not in (None, _INVALID):
        if len(curve) < 2:
            problems.add(f"{where} effusion_curve = {_show(curve)}: needs at least 2 [t, Q] points")
        for i in range(1, len(curve)):
            if curve[i][0] <= curve[i - 1][0]:
                problems.add(
                    f"{where} effusion_curve: times must be strictly increasing "
                    f"(point {i} at t = {_num(curve[i][0])} s follows "
                    f"t = {_num(curve[i - 1][0])} s)"
                )
        for i, (_, q) in enumerate(curve):
            if q > _MAX_EFFUSION_RATE:
                problems.add(
                    f"{where} effusion_curve[{i}][1] = {_num(q)} is out of range: "
                    f"must be in [0, {_num(_MAX_EFFUSION_RATE)}] m3 s-1"
                )
    if (vent["x2"] is None) != (vent["y2"] is None):
        problems.add(
            f"{where}: a fissure needs both x2 and y2 (its far end); give both, or "
            "neither for a point vent"
        )
    elif vent["x2"] is not None and (vent["x2"], vent["y2"]) == (vent["x"], vent["y"]):
        problems.add(
            f"{where}: the fissure has zero length (x2, y2 = x, y); remove x2 and y2 "
            "for a point vent"
        )


def _check_initial(initial: dict, problems: ScenarioProblems) -> None:
    shape = initial["shape"]
    if shape is _INVALID:
        return
    needs = {"cylinder": ("x", "y", "radius"), "box": ("x_min", "x_max", "y_min", "y_max")}
    for key in needs[shape]:
        if initial[key] is None:
            problems.add(f'[initial] {key}: missing required key for shape = "{shape}"')
    other = "box" if shape == "cylinder" else "cylinder"
    for key in needs[other]:
        if initial[key] is not None:
            problems.add(f'[initial] {key}: only for shape = "{other}", not "{shape}"')
    if shape == "box":
        for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
            a, b = initial[lo], initial[hi]
            if a not in (None, _INVALID) and b not in (None, _INVALID) and a >= b:
                problems.add(f"[initial] {lo} = {_num(a)} must be < {hi} = {_num(b)} m")


def _check_extent(terrain, vents, initial, problems: ScenarioProblems) -> None:
    shape, spacing = _synthetic_grid(terrain)
    if shape is None or spacing is None:
        return
    extent = ((shape[1] - 1) * spacing, (shape[0] - 1) * spacing)
    spans = (
        f'the "{terrain.kind}" terrain spans x in [0, {_num(extent[0])}] m, '
        f"y in [0, {_num(extent[1])}] m (shape [{shape[0]}, {shape[1]}], spacing "
        f"{_num(spacing)} m)"
    )
    for i, vent in enumerate(vents):
        ends = [("x, y", vent.x, vent.y)]
        if vent.is_fissure:
            ends.append(("x2, y2", vent.x2, vent.y2))
        for label, x, y in ends:
            if not _inside(x, y, extent):
                problems.add(
                    f"[vents.{i}] {label} = {_num(x)}, {_num(y)} m lies outside the "
                    f"terrain: {spans}"
                )
    if initial is not None:
        x0, x1, y0, y1 = initial.bounds()
        if not (_inside(x0, y0, extent) and _inside(x1, y1, extent)):
            problems.add(
                f"[initial]: the {initial.shape} x in [{_num(x0)}, {_num(x1)}] m, "
                f"y in [{_num(y0)}, {_num(y1)}] m does not lie inside the terrain: "
                f"{spans}"
            )


# --------------------------------------------------------------------------------------------
# TOML writing (plain types only: the scenario's values)
# --------------------------------------------------------------------------------------------

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _toml_string(key)


def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_value(v) -> str:
    """One value in TOML syntax (also used to quote values in messages)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, Path):
        return _toml_string(str(v))
    if isinstance(v, datetime.date | datetime.time):
        return v.isoformat()
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write a {type(v).__name__} as TOML")


def _show(v) -> str:
    """Quote a value for a message: in TOML syntax where it has one."""
    try:
        return _toml_value(v)
    except TypeError:
        return repr(v)


def _is_table_array(v) -> bool:
    return isinstance(v, list | tuple) and bool(v) and all(isinstance(x, Mapping) for x in v)


def _dumps(data: Mapping) -> str:
    """Write a dict of plain values, tables and arrays of tables as TOML text."""
    lines = [
        f"{_toml_key(k)} = {_toml_value(v)}"
        for k, v in data.items()
        if not isinstance(v, Mapping) and not _is_table_array(v)
    ]
    for k, v in data.items():
        if isinstance(v, Mapping):
            lines += ["", f"[{_toml_key(k)}]"]
            lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{_toml_key(k)}]]"]
                lines += [f"{_toml_key(kk)} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


# --------------------------------------------------------------------------------------------
# The reference
# --------------------------------------------------------------------------------------------


def _md(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _default_text(meta: Key) -> str:
    if meta.required:
        return "required"
    if meta.default_doc is not None:
        return meta.default_doc
    if meta.default is None:
        return "not set"
    return f"`{_toml_value(meta.default)}`"


def _parameter_docs(func) -> dict[str, str]:
    """Descriptions of a function's parameters, from its numpydoc ``Parameters`` section."""
    doc = inspect.getdoc(func) or ""
    match = re.search(r"^Parameters\n-+\n(.*?)(?:\n\n[A-Z][a-z]+\n-+\n|\Z)", doc, re.S | re.M)
    if not match:
        return {}
    out: dict[str, str] = {}
    for entry in re.finditer(r"^(\w+(?:, \w+)*) :.*\n((?:[ ]+.*\n?)*)", match.group(1), re.M):
        text = " ".join(line.strip() for line in entry.group(2).splitlines())
        for name in entry.group(1).split(", "):
            out[name] = text
    return out


def schema_markdown() -> str:
    """Render :data:`SCHEMA` as the Markdown scenario reference.

    Returns
    -------
    str
        A table with columns section, key, meaning, unit, default, allowed (type and
        range) and where the value goes (:attr:`Key.to`), then a table of the parameters
        of each synthetic terrain.
    """
    lines = [
        "# Scenario reference",
        "",
        "Every key a scenario file can hold. Units are SI; times are seconds after the "
        "eruption onset; x and y are in the terrain's coordinates (m). Override any key "
        "on the command line with `--set section.key=value` (`vents.N.key=value` for vent N, "
        "numbered from 0).",
        "",
    ]
    lines += [f"- `{SECTION_DOCS[s][0]}`: {SECTION_DOCS[s][1]}" for s in SCHEMA]
    lines += [
        "",
        "| section | key | meaning | unit | default | allowed | goes to |",
        "|---|---|---|---|---|---|---|",
    ]
    for section, keys in SCHEMA.items():
        for key, meta in keys.items():
            allowed = _TYPE_WORDS[meta.type]
            if meta.allowed():
                allowed += (
                    ", "
                    + ("each " if meta.type in ("floats", "strs", "shape", "curve") else "")
                    + meta.allowed()
                )
            lines.append(
                f"| `{SECTION_DOCS[section][0]}` | `{key}` | {_md(meta.doc)} | {meta.unit} | "
                f"{_md(_default_text(meta))} | {_md(allowed)} | `{meta.to}` |"
            )
    lines += [
        "",
        "## Synthetic terrain parameters",
        "",
        "Extra keys of `[terrain]` for each synthetic `kind`, passed to "
        "`lavahazard.terrain.SYNTHETIC_TERRAINS[kind]` (meanings from its docstring).",
        "",
        "| kind | key | meaning | default |",
        "|---|---|---|---|",
    ]
    for kind in _SYNTHETIC_KINDS:
        func = _synthetic_function(kind)
        sig = inspect.signature(func)
        docs = _parameter_docs(func)
        for name, p in sig.parameters.items():
            if p.kind in (inspect.Parameter.VAR_KEYWORD, inspect.Parameter.VAR_POSITIONAL):
                continue
            if p.default is inspect.Parameter.empty:
                default = "required"
            elif p.default is None:
                default = "automatic (see meaning)"
            else:
                default = f"`{_toml_value(_plain(p.default))}`"
            lines.append(f"| `{kind}` | `{name}` | {_md(docs.get(name, ''))} | {default} |")
    return "\n".join(lines) + "\n"
