"""The ``[ensemble]`` table of a scenario: read, check and freeze it into an :class:`EnsembleSpec`.

A scenario keeps its ``[ensemble]`` table raw (``Scenario.ensemble``); this module owns
its keys. Everything a user can get wrong is reported at once, before any member runs, as a
:class:`~lavahazard.errors.ScenarioError` that names the file, the key, the value and the
accepted range, in the style of :mod:`lavahazard.scenario`::

    scenarios/x.toml: [ensemble] members = 0 is out of range: must be >= 1

The table::

    [ensemble]
    members = 200              # how many eruptions (required, or give members= / --members)
    seed = 42                  # master seed; member k draws from SeedSequence(seed, spawn_key=(k,))
    vent = { kind = "circle", x = 500.0, y = 500.0, radius = 300.0 }
    [ensemble.sample]          # any scalar key of the scenario: "section.key", "vents.key"
    "vents.effusion_rate" = { dist = "lognormal", median = 5.0, sigma = 0.5 }
    [ensemble.output]
    arrival_horizons = [3600.0, 21600.0]

See ``docs/ensemble.md`` for every key.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ScenarioError, ScenarioProblems
from ..scenario import SCHEMA, Key, Scenario

__all__ = [
    "DISTRIBUTIONS",
    "VENT_KINDS",
    "EnsembleSpec",
    "OutputSpec",
    "SampleSpec",
    "VentSpec",
    "load_scenario",
]

#: Vent-sampling kinds of ``[ensemble] vent`` -> the keys each one takes (required first).
VENT_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "circle": (("x", "y", "radius"), ()),
    "polygon": (("vertices",), ()),
    "raster": (("path",), ("variable",)),
    "fissure": (("x", "y", "length", "azimuth_deg"), ("radius",)),
}

#: Distributions of ``[ensemble.sample]`` -> their parameters (required, optional).
DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "lognormal": (("median", "sigma"), ()),
    "normal": (("mean", "sigma"), ()),
    "uniform": (("low", "high"), ()),
    "choice": (("values",), ("weights",)),
}

_TABLE_KEYS = ("members", "seed", "vent", "sample", "output")
_OUTPUT_KEYS = (
    "arrival_horizons",
    "quantiles",
    "arrival_bins_per_decade",
    "arrival_time_min",
    "thickness_bins_per_decade",
    "thickness_min",
    "thickness_max",
)
#: Terrain keys that fix the grid the maps live on: never sampled.
_FIXED_TERRAIN_KEYS = ("kind", "shape", "spacing", "path", "crs", "nodata_value", "description")
#: Vent keys the vent sampler sets: not sampled as well.
_VENT_POSITION_KEYS = ("x", "y", "x2", "y2")
_MAX_MEMBERS = 10_000_000


# --------------------------------------------------------------------------------------------
# The frozen specification
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VentSpec:
    """Where the members' vents open: ``[ensemble] vent``.

    Attributes
    ----------
    kind : str
        ``"circle"``, ``"polygon"``, ``"raster"`` or ``"fissure"``.
    x, y : float or None
        Centre of the circle, or of the disc the fissure centres are drawn from (m).
    radius : float or None
        Circle radius (m); for a fissure, the radius of the disc its centre is drawn from
        (0: the centre is fixed at ``x, y``).
    vertices : tuple of (float, float) or None
        Polygon corners (m), in order; the polygon closes itself.
    path : pathlib.Path or None
        Raster of vent-opening probability (absolute; any DEM format ``lavahazard`` reads).
    variable : str or None
        NetCDF raster only: the variable holding the probability.
    length, azimuth_deg : tuple of (float, float) or None
        Fissure length (m) and azimuth (degrees clockwise from north), each drawn uniformly
        from ``[low, high]`` (equal ends for a fixed value).
    """

    kind: str
    x: float | None = None
    y: float | None = None
    radius: float | None = None
    vertices: tuple[tuple[float, float], ...] | None = None
    path: Path | None = None
    variable: str | None = None
    length: tuple[float, float] | None = None
    azimuth_deg: tuple[float, float] | None = None


@dataclass(frozen=True)
class SampleSpec:
    """One sampled scenario key: an entry of ``[ensemble.sample]``.

    Attributes
    ----------
    key : str
        ``"section.key"``, ``"vents.key"`` (every vent gets the same draw) or
        ``"vents.N.key"`` (vent ``N`` only).
    dist : str
        ``"lognormal"`` (``median``, ``sigma`` of the logarithm), ``"normal"`` (``mean``,
        ``sigma``), ``"uniform"`` (``low``, ``high``) or ``"choice"`` (``values``, optional
        ``weights``).
    params : dict
        The distribution's parameters, checked.
    meta : lavahazard.scenario.Key or None
        Schema entry of the key (type, unit, allowed range); ``None`` for a parameter of a
        synthetic terrain, checked when the member scenarios are built.
    """

    key: str
    dist: str
    params: dict = dataclasses.field(hash=False)
    meta: Key | None = None

    @property
    def unit(self) -> str:
        """str: Unit of the key (``""`` when dimensionless or unknown)."""
        return self.meta.unit if self.meta is not None else ""


@dataclass(frozen=True)
class OutputSpec:
    """What the hazard maps hold: ``[ensemble.output]``.

    Attributes
    ----------
    arrival_horizons : tuple of float
        Horizons of ``arrival_probability`` (s after onset), strictly increasing.
    quantiles : tuple of float
        Levels of ``arrival_time_quantile`` and ``max_thickness_quantile``, in (0, 1).
    arrival_bins_per_decade : int
        Log-spaced arrival-time histogram bins per factor of 10 in time.
    arrival_time_min : float
        Lower edge of the first log bin (s); earlier arrivals share the bin ``[0, min)``.
    thickness_bins_per_decade : int
        Log-spaced maximum-thickness histogram bins per factor of 10.
    thickness_min, thickness_max : float
        Range of the log thickness bins (m); thinner counts as 0, thicker as the top bin.
    """

    arrival_horizons: tuple[float, ...]
    quantiles: tuple[float, ...] = (0.1, 0.5, 0.9)
    arrival_bins_per_decade: int = 20
    arrival_time_min: float = 1.0
    thickness_bins_per_decade: int = 10
    thickness_min: float = 0.01
    thickness_max: float = 1000.0


@dataclass(frozen=True)
class EnsembleSpec:
    """A checked ``[ensemble]`` table.

    Build it with :meth:`from_scenario`.

    Attributes
    ----------
    members : int
        Number of members requested.
    seed : int
        Master seed: member ``k`` draws from ``numpy.random.SeedSequence(seed, spawn_key=(k,))``.
    vent : VentSpec or None
        How the vents are placed; ``None`` keeps the scenario's vents for every member.
    sample : tuple of SampleSpec
        Sampled keys, in the order of the table (the order of the draws).
    output : OutputSpec
        What the maps hold.
    max_duration : float
        Longest ``[run] duration`` a member can have (s): the top of the arrival histogram.
    """

    members: int
    seed: int
    vent: VentSpec | None
    sample: tuple[SampleSpec, ...]
    output: OutputSpec
    max_duration: float

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, members: int | None = None) -> EnsembleSpec:
        """Check the ``[ensemble]`` table of a scenario.

        Parameters
        ----------
        scenario : lavahazard.Scenario
            A scenario with an ``[ensemble]`` table (``scenario.ensemble``).
        members : int, optional
            Number of members, replacing ``[ensemble] members`` (the ``--members`` option).

        Returns
        -------
        EnsembleSpec

        Raises
        ------
        ScenarioError
            If the table is missing or any of its values is invalid; every problem is listed.
        """
        source = scenario.source
        table = scenario.ensemble
        if table is None:
            raise ScenarioError(
                f"{source}: no [ensemble] table: add one with at least `members = N`, e.g.\n"
                "[ensemble]\nmembers = 100\nseed = 1\n"
                'vent = { kind = "circle", x = 500.0, y = 500.0, radius = 200.0 }'
            )
        problems = ScenarioProblems(source)
        for key in table:
            if key not in _TABLE_KEYS:
                problems.add(_unknown("[ensemble]", key, _TABLE_KEYS))
        if members is None:
            raw = table.get("members")
            if raw is None:
                problems.add(
                    "[ensemble] members: missing required key (the number of eruptions, an "
                    "integer >= 1; or give --members N)"
                )
            members = _integer(raw, "[ensemble] members", problems, lo=1, hi=_MAX_MEMBERS)
        else:
            members = _integer(members, "members", problems, lo=1, hi=_MAX_MEMBERS)
        seed = _integer(table.get("seed", 0), "[ensemble] seed", problems, lo=0)
        vent = None
        if "vent" in table:
            vent = _vent_spec(table["vent"], scenario, problems)
        samples = _sample_specs(table.get("sample", {}), scenario, vent, problems)
        max_duration = _max_duration(scenario, samples)
        output = _output_spec(table.get("output", {}), scenario, max_duration, problems)
        problems.raise_if_any()
        return cls(
            members=members,
            seed=seed,
            vent=vent,
            sample=tuple(samples),
            output=output,
            max_duration=max_duration,
        )


# --------------------------------------------------------------------------------------------
# Loading a scenario that carries an [ensemble] table
# --------------------------------------------------------------------------------------------


def load_scenario(path, overrides: Iterable[str] = ()) -> Scenario:
    """Load a scenario file with its ``[ensemble]`` table.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML scenario.
    overrides : iterable of str
        ``section.key=value`` strings, as for :meth:`lavahazard.Scenario.from_toml`;
        ``ensemble.KEY=value`` sets a top-level key of ``[ensemble]`` (e.g. ``members``).

    Returns
    -------
    lavahazard.Scenario
        The scenario; ``.ensemble`` holds the raw table, ``.text`` the file's text (with the
        overrides noted in a first comment line when there are any).

    Raises
    ------
    ScenarioError
        If the file cannot be read or the scenario is invalid.
    """
    overrides = [overrides] if isinstance(overrides, str) else list(overrides)
    return Scenario.from_toml(path, overrides)


# --------------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------------


def _num(x) -> str:
    if isinstance(x, bool) or not isinstance(x, int | float):
        return repr(x)
    if isinstance(x, int):
        return str(x)
    short = f"{x:g}"
    return short if not math.isfinite(x) or float(short) == x else repr(x)


def _unknown(where: str, key: str, allowed: Iterable[str]) -> str:
    allowed = list(allowed)
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{where} {key}: unknown key{hint} (the keys are: {', '.join(allowed)})"


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _integer(raw, where, problems, *, lo=None, hi=None):
    if not isinstance(raw, int) or isinstance(raw, bool):
        if raw is not None:
            problems.add(f"{where} = {raw!r}: expected an integer")
        return 0
    if (lo is not None and raw < lo) or (hi is not None and raw > hi):
        rng = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        problems.add(f"{where} = {raw} is out of range: must be {rng}")
    return raw


def _number(raw, where, problems, *, lo=None, hi=None, lo_open=False, unit=""):
    """Return a finite float in range, or None (with the problem recorded)."""
    if not _is_number(raw):
        problems.add(f"{where} = {raw!r}: expected a number{f' ({unit})' if unit else ''}")
        return None
    value = float(raw)
    if not math.isfinite(value):
        problems.add(f"{where} = {_num(raw)}: must be a finite number")
        return None
    below = lo is not None and (value < lo or (lo_open and value == lo))
    above = hi is not None and value > hi
    if below or above:
        if lo is not None and hi is not None:
            rng = f"in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}]"
        else:
            rng = f"{'>' if lo_open else '>='} {_num(lo)}"
        problems.add(
            f"{where} = {_num(raw)} is out of range: must be {rng}{f' {unit}' if unit else ''}"
        )
        return None
    return value


def _numbers(raw, where, problems, **kw):
    if not isinstance(raw, list | tuple) or not raw:
        problems.add(f"{where} = {raw!r}: expected a non-empty array of numbers")
        return None
    values = [_number(v, f"{where}[{i}]", problems, **kw) for i, v in enumerate(raw)]
    return None if any(v is None for v in values) else tuple(values)


def _increasing(values, where, problems, unit=""):
    if values is None:
        return None
    for i in range(1, len(values)):
        if values[i] <= values[i - 1]:
            problems.add(
                f"{where}: must be strictly increasing (item {i} = {_num(values[i])}"
                f"{f' {unit}' if unit else ''} follows {_num(values[i - 1])})"
            )
            return None
    return values


def _check_keys(table, where, required, optional, problems) -> bool:
    ok = True
    for key in table:
        if key not in (*required, *optional, "kind", "dist"):
            problems.add(_unknown(where, key, (*required, *optional)))
            ok = False
    for key in required:
        if key not in table:
            problems.add(f"{where} {key}: missing required key")
            ok = False
    return ok


def _range_pair(raw, where, problems, *, lo, hi, lo_open, unit):
    """Read a number (fixed) or [low, high] (uniform) as (low, high)."""
    if _is_number(raw):
        v = _number(raw, where, problems, lo=lo, hi=hi, lo_open=lo_open, unit=unit)
        return None if v is None else (v, v)
    if isinstance(raw, list | tuple) and len(raw) == 2:
        pair = _numbers(raw, where, problems, lo=lo, hi=hi, lo_open=lo_open, unit=unit)
        if pair is not None and pair[1] < pair[0]:
            problems.add(f"{where} = {list(raw)}: [low, high] needs low <= high")
            return None
        return pair
    problems.add(f"{where} = {raw!r}: expected a number or [low, high] ({unit})")
    return None


def _vent_spec(raw, scenario: Scenario, problems: ScenarioProblems) -> VentSpec | None:
    where = "[ensemble] vent"
    if not isinstance(raw, dict):
        problems.add(f'{where} = {raw!r}: expected a table, e.g. {{ kind = "circle", ... }}')
        return None
    kind = raw.get("kind")
    if kind not in VENT_KINDS:
        close = difflib.get_close_matches(str(kind), list(VENT_KINDS), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        problems.add(
            f"{where} kind = {kind!r}: must be one of "
            + ", ".join(repr(k) for k in VENT_KINDS)
            + hint
        )
        return None
    if not scenario.vents:
        problems.add(
            f"{where}: the scenario has no [[vents]] to place; add one (its radius and "
            "effusion are kept, its position is sampled)"
        )
    required, optional = VENT_KINDS[kind]
    if not _check_keys(raw, f"{where} ({kind})", required, optional, problems):
        return None
    w = f"{where} ({kind})"
    if kind == "circle":
        x = _number(raw["x"], f"{w} x", problems, unit="m")
        y = _number(raw["y"], f"{w} y", problems, unit="m")
        r = _number(raw["radius"], f"{w} radius", problems, lo=0.0, lo_open=True, unit="m")
        return VentSpec(kind, x=x, y=y, radius=r)
    if kind == "polygon":
        vertices = raw["vertices"]
        points = []
        if not isinstance(vertices, list | tuple) or len(vertices) < 3:
            problems.add(f"{w} vertices: expected at least 3 [x, y] points (m)")
            return None
        for i, p in enumerate(vertices):
            pair = (
                _numbers(p, f"{w} vertices[{i}]", problems, unit="m")
                if isinstance(p, list | tuple) and len(p) == 2
                else None
            )
            if pair is None:
                if not (isinstance(p, list | tuple) and len(p) == 2):
                    problems.add(f"{w} vertices[{i}] = {p!r}: expected an [x, y] pair (m)")
                return None
            points.append(pair)
        area = 0.5 * abs(
            sum(
                points[i][0] * points[(i + 1) % len(points)][1]
                - points[(i + 1) % len(points)][0] * points[i][1]
                for i in range(len(points))
            )
        )
        if area <= 0.0:
            problems.add(f"{w} vertices: the polygon has zero area")
            return None
        return VentSpec(kind, vertices=tuple(points))
    if kind == "raster":
        given = raw["path"]
        variable = raw.get("variable")
        if not isinstance(given, str) or not given.strip():
            problems.add(f"{w} path = {given!r}: expected a file path (string)")
            return None
        if variable is not None and not isinstance(variable, str):
            problems.add(f"{w} variable = {variable!r}: expected a variable name (string)")
        base = scenario.path.parent if scenario.path is not None else Path(".").absolute()
        full = (base / Path(given).expanduser()).resolve()
        if not full.is_file():
            problems.add(
                f'{w} path = "{given}": file not found; tried {full} (a relative path is read '
                f"from the scenario's folder, {base})"
            )
            return None
        return VentSpec(kind, path=full, variable=variable)
    # fissure
    if len(scenario.vents) != 1:
        problems.add(
            f"{w}: a sampled fissure replaces the scenario's one [[vents]] table, but it has "
            f"{len(scenario.vents)}; keep exactly one (its radius and effusion are used)"
        )
    x = _number(raw["x"], f"{w} x", problems, unit="m")
    y = _number(raw["y"], f"{w} y", problems, unit="m")
    r = _number(raw.get("radius", 0.0), f"{w} radius", problems, lo=0.0, unit="m")
    length = _range_pair(
        raw["length"], f"{w} length", problems, lo=0.0, hi=None, lo_open=True, unit="m"
    )
    azimuth = _range_pair(
        raw["azimuth_deg"],
        f"{w} azimuth_deg",
        problems,
        lo=0.0,
        hi=360.0,
        lo_open=False,
        unit="degrees",
    )
    return VentSpec(kind, x=x, y=y, radius=r, length=length, azimuth_deg=azimuth)


def _key_meta(key: str, where: str, scenario: Scenario, problems: ScenarioProblems):
    """Check a sampled key's form; return (ok, schema Key or None)."""
    parts = key.split(".")
    if parts[0] == "vents" and len(parts) in (2, 3):
        if len(parts) == 3:
            if not parts[1].isdigit() or int(parts[1]) >= len(scenario.vents):
                problems.add(
                    f"{where}: vent {parts[1]!r} does not exist; the scenario has "
                    f"{len(scenario.vents)} vent(s), numbered from 0"
                )
                return False, None
        elif not scenario.vents:
            problems.add(f"{where}: the scenario has no [[vents]]")
            return False, None
        name = parts[-1]
        meta = SCHEMA["vents"].get(name)
        if meta is None:
            problems.add(_unknown(where, name, SCHEMA["vents"]))
            return False, None
        return True, meta
    if len(parts) != 2 or parts[0] not in SCHEMA or parts[0] == "vents":
        problems.add(
            f"{where}: expected section.key (sections: "
            + ", ".join(s for s in SCHEMA if s != "vents")
            + "), vents.key (every vent) or vents.N.key"
        )
        return False, None
    section, name = parts
    if section == "terrain":
        if name in _FIXED_TERRAIN_KEYS:
            problems.add(
                f"{where}: [terrain] {name} fixes the grid every map lives on and cannot be "
                "sampled; run one ensemble per terrain"
            )
            return False, None
        return True, None  # a synthetic-terrain parameter, checked with the member scenarios
    meta = SCHEMA[section].get(name)
    if meta is None:
        problems.add(_unknown(where, name, SCHEMA[section]))
        return False, None
    if section == "initial" and scenario.initial is None:
        problems.add(f"{where}: the scenario has no [initial] body to vary")
        return False, None
    return True, meta


def _sample_specs(raw, scenario, vent, problems) -> list[SampleSpec]:
    if not isinstance(raw, dict):
        problems.add(f"[ensemble.sample] = {raw!r}: expected a table of key = {{ dist = ... }}")
        return []
    out = []
    for key, table in raw.items():
        where = f'[ensemble.sample] "{key}"'
        ok, meta = _key_meta(key, where, scenario, problems)
        if not ok:
            continue
        name = key.split(".")[-1]
        if key.startswith("vents.") and name in _VENT_POSITION_KEYS and vent is not None:
            problems.add(
                f"{where}: the vent position is already drawn by [ensemble] vent; sample one "
                "or the other"
            )
            continue
        if meta is not None and meta.type not in ("float", "int", "bool", "str"):
            problems.add(f"{where}: only scalar keys can be sampled; {key} is {meta.type!r}")
            continue
        if not isinstance(table, dict):
            problems.add(f'{where} = {table!r}: expected {{ dist = "...", ... }}')
            continue
        dist = table.get("dist")
        if dist not in DISTRIBUTIONS:
            problems.add(
                f"{where} dist = {dist!r}: must be one of "
                + ", ".join(repr(d) for d in DISTRIBUTIONS)
            )
            continue
        required, optional = DISTRIBUTIONS[dist]
        if not _check_keys(table, f"{where} ({dist})", required, optional, problems):
            continue
        if dist != "choice" and meta is not None and meta.type != "float":
            problems.add(
                f'{where}: {key} is {meta.type!r}; only dist = "choice" fits a key that is '
                "not a number"
            )
            continue
        params = _dist_params(dist, table, meta, where, problems)
        if params is not None:
            out.append(SampleSpec(key=key, dist=dist, params=params, meta=meta))
    return out


def _dist_params(dist, table, meta: Key | None, where, problems) -> dict | None:
    unit = meta.unit if meta is not None else ""
    w = f"{where} ({dist})"
    n0 = len(problems.lines)
    if dist == "lognormal":
        median = _number(table["median"], f"{w} median", problems, lo=0.0, lo_open=True, unit=unit)
        sigma = _number(table["sigma"], f"{w} sigma", problems, lo=0.0)
        params = dict(median=median, sigma=sigma)
        if median is not None and meta is not None and not meta.contains(median):
            problems.add(f"{w} median = {_num(median)}: must be {meta.allowed()} {unit}")
    elif dist == "normal":
        mean = _number(table["mean"], f"{w} mean", problems, unit=unit)
        sigma = _number(table["sigma"], f"{w} sigma", problems, lo=0.0, unit=unit)
        params = dict(mean=mean, sigma=sigma)
        if mean is not None and meta is not None and not meta.contains(mean):
            problems.add(f"{w} mean = {_num(mean)}: must be {meta.allowed()} {unit}")
    elif dist == "uniform":
        low = _number(table["low"], f"{w} low", problems, unit=unit)
        high = _number(table["high"], f"{w} high", problems, unit=unit)
        params = dict(low=low, high=high)
        if low is not None and high is not None:
            if high <= low:
                problems.add(f"{w}: needs low < high, got low = {_num(low)}, high = {_num(high)}")
            elif meta is not None and not (meta.contains(low) and meta.contains(high)):
                problems.add(
                    f"{w} [{_num(low)}, {_num(high)}]: both ends must be {meta.allowed()} {unit}"
                )
    else:  # choice
        values = table["values"]
        if not isinstance(values, list | tuple) or not values:
            problems.add(f"{w} values = {values!r}: expected a non-empty array")
            return None
        for i, v in enumerate(values):
            _check_choice(v, meta, f"{w} values[{i}]", problems)
        weights = table.get("weights")
        if weights is not None:
            weights = _numbers(weights, f"{w} weights", problems, lo=0.0)
            if weights is not None:
                if len(weights) != len(values):
                    problems.add(
                        f"{w} weights: {len(weights)} weights for {len(values)} values; give "
                        "one weight per value"
                    )
                elif sum(weights) <= 0.0:
                    problems.add(f"{w} weights: at least one weight must be > 0")
        params = dict(values=tuple(values), weights=weights)
    return params if len(problems.lines) == n0 else None


def _check_choice(v, meta: Key | None, where, problems) -> None:
    if meta is None:
        if not isinstance(v, int | float | bool | str):
            problems.add(f"{where} = {v!r}: expected a number, true/false or a string")
        return
    kinds = {
        "float": _is_number,
        "int": lambda x: isinstance(x, int) and not isinstance(x, bool),
        "bool": lambda x: isinstance(x, bool),
        "str": lambda x: isinstance(x, str),
    }
    if not kinds[meta.type](v):
        problems.add(f"{where} = {v!r}: expected {meta.type}")
    elif meta.choices is not None and v not in meta.choices:
        problems.add(f"{where} = {v!r}: must be {meta.allowed()}")
    elif _is_number(v) and not meta.contains(v):
        problems.add(f"{where} = {_num(v)} is out of range: must be {meta.allowed()} {meta.unit}")


def _max_duration(scenario: Scenario, samples) -> float:
    for s in samples:
        if s.key == "run.duration":
            p = s.params
            if s.dist == "uniform":
                return float(p["high"])
            if s.dist == "choice":
                return float(max(p["values"]))
            return float(s.meta.hi)  # lognormal / normal, truncated to the key's range
    return float(scenario.run.duration)


def _output_spec(raw, scenario, max_duration, problems) -> OutputSpec:
    where = "[ensemble.output]"
    base = float(scenario.run.duration)
    default = OutputSpec(arrival_horizons=(0.25 * base, 0.5 * base, base))
    if not isinstance(raw, dict):
        problems.add(f"{where} = {raw!r}: expected a table")
        return default
    for key in raw:
        if key not in _OUTPUT_KEYS:
            problems.add(_unknown(where, key, _OUTPUT_KEYS))
    values: dict[str, Any] = {}
    if "arrival_horizons" in raw:
        h = _numbers(
            raw["arrival_horizons"],
            f"{where} arrival_horizons",
            problems,
            lo=0.0,
            lo_open=True,
            unit="s",
        )
        values["arrival_horizons"] = _increasing(h, f"{where} arrival_horizons", problems, "s")
    if "quantiles" in raw:
        q = _numbers(raw["quantiles"], f"{where} quantiles", problems, lo=0.0, lo_open=True, hi=1.0)
        q = _increasing(q, f"{where} quantiles", problems)
        if q is not None and q[-1] >= 1.0:
            problems.add(f"{where} quantiles: each must be in (0, 1), got {_num(q[-1])}")
            q = None
        values["quantiles"] = q
    for key in ("arrival_bins_per_decade", "thickness_bins_per_decade"):
        if key in raw:
            values[key] = _integer(raw[key], f"{where} {key}", problems, lo=1, hi=1000)
    for key, unit in (("arrival_time_min", "s"), ("thickness_min", "m"), ("thickness_max", "m")):
        if key in raw:
            values[key] = _number(
                raw[key], f"{where} {key}", problems, lo=0.0, lo_open=True, unit=unit
            )
    values = {k: v for k, v in values.items() if v is not None}
    out = dataclasses.replace(default, **values)
    if out.thickness_max <= out.thickness_min:
        problems.add(
            f"{where}: thickness_max = {_num(out.thickness_max)} m must be above thickness_min "
            f"= {_num(out.thickness_min)} m"
        )
    if out.arrival_time_min >= max_duration:
        problems.add(
            f"{where} arrival_time_min = {_num(out.arrival_time_min)} s must be below the "
            f"longest run duration, {_num(max_duration)} s"
        )
    n_bins = math.ceil(
        math.log10(max(max_duration, out.arrival_time_min * 10) / out.arrival_time_min)
        * out.arrival_bins_per_decade
    )
    if n_bins > 4000:
        problems.add(
            f"{where}: {n_bins} arrival-time bins per node is too many; lower "
            "arrival_bins_per_decade or raise arrival_time_min"
        )
    return out
