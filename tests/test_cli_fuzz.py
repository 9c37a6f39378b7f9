"""Generated bad input: random scenario files and DEMs through ``lavahazard run``.

Each example starts from a small valid scenario (a synthetic terrain, or an ESRI ASCII DEM
written beside it), applies a few random mutations (wrong types, missing and extra keys and
sections, NaN and infinite values, huge and tiny numbers, empty arrays, effusion curves that go
backwards or negative, vents on nodata or off the terrain) and may swap the DEM for an odd one
(one row, all elevations equal, non-square cells, nodata everywhere but one cell, NaN or text in
the body, no body), writes the TOML and runs the command line on it (click's CliRunner, the
process's own ``main``) with a duration of a few seconds. Every case must end in one of two ways:

* **a run**: exit status 0, the NetCDF output written, every raster output finite (the arrival
  time and the elevation NaN only where their contract says), and the volume budget exact:
  ``emitted = active + outflow + solidified`` to 1e-12 relative, from the file's attributes;
* **a user error**: exit status 2, no traceback, no output file, and a message on stderr whose
  every line names the scenario file or the DEM file it is about (the scenario's problems are
  reported one a line, all at once).

The CI run tries a fixed set of examples (``derandomize``); the distinct error messages it met
are counted and printed at the end of the module (with the scenario and DEM paths and the
numbers blanked out, so that one message with different values counts once).
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lavahazard.cli import EXIT_USER_ERROR, main
from lavahazard.io import open_result
from lavahazard.scenario import SCHEMA

BUDGET_TOLERANCE = 1e-12
NAN_BY_CONTRACT = ("arrival_time", "topographic__elevation", "lava_temperature",
                   "max_surface_temperature")  # fmt: skip

# what the module's runs met: outcome counts and the distinct error messages
OUTCOMES = {"run": 0, "error": 0}
MESSAGES: dict[str, str] = {}
SLOWEST: list[tuple[float, str]] = []  # the three slowest cases: (wall time s, case)


@pytest.fixture(scope="module", autouse=True)
def fuzz_summary(request):
    """After the module: how many cases ran, how many ended in an error, and the messages."""
    yield
    if not sum(OUTCOMES.values()):
        return
    lines = [
        f"CLI fuzz: {sum(OUTCOMES.values())} cases, {OUTCOMES['run']} runs, "
        f"{OUTCOMES['error']} user errors, {len(MESSAGES)} distinct error messages"
    ] + [f"  {m}" for m in sorted(MESSAGES)]
    lines += ["slowest cases:"] + [f"  {t:.1f} s {case}" for t, case in SLOWEST]
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
        print("\n" + "\n".join(lines))


# ------------------------------------------------------------------------------------------
# TOML writing (independent of lavahazard's own writer)
# ------------------------------------------------------------------------------------------


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        text = repr(v)
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(i) for i in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_value(i)}" for k, i in v.items()) + "}"
    raise TypeError(v)


def toml_text(data: dict) -> str:
    """TOML of a scenario dict: plain keys first, then tables, then arrays of tables."""
    plain = {k: v for k, v in data.items() if not isinstance(v, dict) and not _tables(v)}
    lines = [f"{json.dumps(k)} = {_value(v)}" for k, v in plain.items()]
    for name, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{json.dumps(name)}]")
            lines += [f"{json.dumps(k)} = {_value(v)}" for k, v in table.items()]
    for name, tables in data.items():
        if _tables(tables):
            for table in tables:
                lines.append(f"[[{json.dumps(name)}]]")
                lines += [f"{json.dumps(k)} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(t, dict) for t in v)


# ------------------------------------------------------------------------------------------
# DEM files
# ------------------------------------------------------------------------------------------

NODATA = -9999.0


def dem_text(kind: str) -> str:
    """An ESRI ASCII DEM of 9 x 11 nodes at 5 m (the valid one is a 5 degree plane) or an odd one."""
    rows, cols, header_cell = 9, 11, "cellsize 5.0"
    z = (
        20.0
        - np.tan(np.radians(5.0)) * 5.0 * np.arange(cols)[None, :]
        + 0.0 * np.arange(rows)[:, None]
    )
    body = None
    if kind == "one-row":
        rows, z = 1, z[:1]
    elif kind == "one-column":
        cols, z = 1, z[:, :1]
    elif kind == "flat":
        z = np.full((rows, cols), 7.0)
    elif kind == "non-square":
        header_cell = "dx 5.0\ndy 2.5"
    elif kind == "one-open-cell":
        z = np.full((rows, cols), NODATA)
        z[4, 5] = 3.0
    elif kind == "all-nodata":
        z = np.full((rows, cols), NODATA)
    elif kind == "nodata-at-vent":
        # a nodata band from the west edge (sea, not a hole on land) over the vent, (25, 20) m,
        # node (row 4 from the south, column 5)
        z = z.copy()
        z[rows - 1 - 4, :7] = NODATA
    elif kind == "nan-body":
        body = "\n".join(" ".join("nan" for _ in range(cols)) for _ in range(rows))
    elif kind == "text-body":
        body = "\n".join(" ".join("abc" for _ in range(cols)) for _ in range(rows))
    elif kind == "short-body":
        z = z[:-2]
    elif kind == "no-body":
        body = ""
    if body is None:
        body = "\n".join(" ".join(repr(float(v)) for v in row) for row in z)
    header = (
        f"ncols {cols}\nnrows {rows if kind != 'short-body' else 9}\nxllcorner -2.5\n"
        f"yllcorner -2.5\n{header_cell}\nNODATA_value {NODATA}\n"
    )
    return header + body + "\n"


DEM_KINDS = ("plane", "one-row", "one-column", "flat", "non-square", "one-open-cell",
             "all-nodata", "nodata-at-vent", "nan-body", "text-body", "short-body", "no-body")  # fmt: skip


# ------------------------------------------------------------------------------------------
# Scenarios and their mutations
# ------------------------------------------------------------------------------------------


def base_scenario(terrain: str) -> dict:
    """A valid scenario of a few seconds: a 5 m3/s vent on a 5 degree plane 50 m x 40 m."""
    if terrain == "file":
        ter = {"kind": "file", "path": "dem.asc"}
    else:
        ter = {"kind": "plane", "shape": [9, 11], "spacing": 5.0, "slope_deg": 5.0}
    return {
        "run": {"duration": 2.0, "output_times": [1.0, 2.0], "seed": 3},
        "terrain": ter,
        "lava": {"viscosity": 1.0e4, "density": 2500.0},
        "vents": [{"x": 25.0, "y": 20.0, "radius": 5.0, "effusion_rate": 5.0}],
        "physics": {"effects": ["viscous"]},
        "numerics": {"particle_spacing": 2.5},
        "output": {"thickness_threshold": 0.01},
    }


#: Keys the mutations pick from (``vents.0.x`` is the first vent's key).
KEYS = (
    "run.output_times", "run.seed", "run.name",
    "terrain.kind", "terrain.shape", "terrain.spacing", "terrain.slope_deg", "terrain.path",
    "terrain.nodata_value", "terrain.crs",
    "lava.viscosity", "lava.density", "lava.yield_strength", "lava.eruption_temperature",
    "vents.0.x", "vents.0.y", "vents.0.radius", "vents.0.effusion_rate",
    "vents.0.effusion_curve", "vents.0.x2", "vents.0.y2",
    "physics.effects", "physics.gravity",
    "numerics.particle_spacing", "numerics.integrator", "numerics.c_diff", "numerics.cfl",
    "numerics.max_dt", "numerics.min_dt", "numerics.smoothing_factor", "numerics.accuracy",
    "numerics.min_separation", "numerics.implicit_step",
    "output.thickness_threshold", "output.record_interval",
    "initial.shape", "initial.x", "initial.y", "initial.radius", "initial.thickness",
    "initial.x_min", "initial.x_max",
)  # fmt: skip

ODD_NUMBERS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-308, 5e-324, 0.0, -0.0, -1.0,
               1e15, 1e30, 2**63 - 1, -(2**63), 0, 1, 3)  # fmt: skip

odd_values = st.one_of(
    st.sampled_from(ODD_NUMBERS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**63), 2**63 - 1),
    st.sampled_from(
        [
            "",
            " ",
            "abc",
            "euler",
            "implicit",
            "grid",
            "plane",
            "file",
            "box",
            "cylinder",
            "viscous",
            "inertia",
            "dem.asc",
            "nope.asc",
            "EPSG:32740",
            "\u00e9\u00e8",
            "1e4",
        ]
    ),  # fmt: skip
    st.booleans(),
    st.sampled_from(
        [
            [],
            [[]],
            [1.0],
            [1.0, 2.0],
            [9, 11],
            [1, 1],
            [3, 20001],
            ["a", "b"],
            [[0.0, 1.0]],
            [[0.0, 1.0], [0.0, 2.0]],
            [[5.0, 1.0], [1.0, 1.0]],
            [[0.0, -1.0], [10.0, 2.0]],
            [[0.0, 1.0], [1.0, math.nan]],
            [[0.0, 0.0], [10.0, 0.0]],
            [[-5.0, 2.0], [1.0, 2.0]],
            [2.0, 1.0],
            [1.0, 1.0],
            [math.inf],
            {"a": 1},
            {},
        ]
    ),  # fmt: skip
)


def _edge_values():
    """``(key, value)`` at the documented range edges of every bounded number in the schema.

    The bounds themselves, the closest numbers inside them (``5e-324`` above an open zero)
    and just outside. Left out: ``[run] duration`` above 2 s and ``[terrain] shape`` above
    [9, 11] (the cases stay seconds long and megabytes large).
    """
    pairs = []
    for section, keys in SCHEMA.items():
        for key, meta in keys.items():
            if meta.type not in ("float", "int") or (meta.lo is None and meta.hi is None):
                continue
            path = f"vents.0.{key}" if section == "vents" else f"{section}.{key}"
            values = []
            for bound, inward in ((meta.lo, 1.0), (meta.hi, -1.0)):
                if bound is None:
                    continue
                if meta.type == "int":
                    values += [int(bound), int(bound + inward), int(bound - inward)]
                else:
                    inside = math.nextafter(float(bound), inward * math.inf)
                    outside = math.nextafter(float(bound), -inward * math.inf)
                    values += [float(bound), inside, outside]
            if path == "run.duration":
                values = [v for v in values if v <= 2.0]
            pairs += [(path, v) for v in values]
    return tuple(pairs)


EDGES = _edge_values()


def _get_container(data: dict, path: str, create: bool):
    parts = path.split(".")
    node = data
    for p in parts[:-1]:
        if isinstance(node, list):
            i = int(p)
            if i >= len(node) or not isinstance(node[i], dict):
                return None, None
            node = node[i]
        elif isinstance(node, dict):
            if p not in node:
                if not create:
                    return None, None
                node[p] = [] if p == "vents" else {}
                if p == "vents":
                    node[p].append({})
            node = node[p]
        else:
            return None, None
    return node, parts[-1]


#: ``[run] duration`` values: odd ones and valid ones of at most 2 s (the cases stay short).
DURATIONS = (math.nan, math.inf, -math.inf, -1.0, 0.0, -0.0, 5e-324, 1e-300, 1e-3, 0.5, 2.0, 2,
             3.3e7, "2", True, [], [2.0], {"a": 1})  # fmt: skip

mutations = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(KEYS), odd_values),
    st.tuples(st.just("set"), st.just("run.duration"), st.sampled_from(DURATIONS)),
    st.sampled_from(EDGES).map(lambda kv: ("set", kv[0], kv[1])),
    st.tuples(st.just("delete"), st.sampled_from(KEYS), st.none()),
    st.tuples(
        st.just("extra"),
        st.sampled_from(
            ("run", "terrain", "lava", "vents.0", "physics", "numerics", "output", "initial")
        ),
        odd_values,
    ),  # fmt: skip
    st.tuples(
        st.just("section"),
        st.sampled_from(
            (
                "run",
                "terrain",
                "lava",
                "vents",
                "physics",
                "numerics",
                "output",
                "initial",
                "bogus",
                "ensemble",
            )
        ),
        odd_values,
    ),  # fmt: skip
    st.tuples(st.just("no-vents"), st.none(), st.none()),
    st.tuples(
        st.just("second-vent"),
        st.sampled_from(((25.0, 20.0), (0.0, 0.0), (50.0, 40.0), (-1.0, 5.0), (1e9, 1e9))),
        st.none(),
    ),  # fmt: skip
)


def mutate(data: dict, mutation) -> None:
    kind, what, value = mutation
    if kind == "set":
        container, key = _get_container(data, what, create=True)
        if isinstance(container, dict):
            container[key] = value
    elif kind == "delete":
        container, key = _get_container(data, what, create=False)
        if isinstance(container, dict):
            container.pop(key, None)
    elif kind == "extra":
        container, key = _get_container(data, f"{what}.bogus_key", create=True)
        if isinstance(container, dict):
            container[key] = value
    elif kind == "section":
        if isinstance(value, bool):  # a section removed, or replaced by a plain value
            data.pop(what, None)
        else:
            data[what] = value
    elif kind == "no-vents":
        data.pop("vents", None)
    elif kind == "second-vent" and isinstance(data.get("vents"), list):
        x, y = what
        data["vents"].append({"x": x, "y": y, "radius": 2.0, "effusion_curve": [[0.0, 1.0],
                                                                               [1.0, 2.0]]})  # fmt: skip


cases = st.tuples(
    st.sampled_from(("plane", "file")),
    st.sampled_from(DEM_KINDS),
    st.lists(mutations, min_size=0, max_size=3),
)


# ------------------------------------------------------------------------------------------
# The check
# ------------------------------------------------------------------------------------------


def _blank(message: str, folder: Path) -> str:
    """The message with the case's folder and its numbers blanked out."""
    text = message.replace(str(folder), "<dir>")
    return re.sub(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?", "#", text)


def run_case(terrain, dem_kind, muts):
    """Write the case, run ``lavahazard run`` on it and check how it ended.

    Returns ``("run", [])`` or ``("error", lines of the message)``.
    """
    data = base_scenario(terrain)
    for m in muts:
        mutate(data, m)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scenario = folder / "case.toml"
        dem = folder / "dem.asc"
        scenario.write_text(toml_text(data), encoding="utf-8")
        dem.write_text(dem_text(dem_kind if terrain == "file" else "plane"))
        out = folder / "out" / "result.nc"
        out.parent.mkdir()
        start = time.perf_counter()
        result = CliRunner().invoke(main, ["run", str(scenario), "-o", str(out), "-q"])
        SLOWEST.append((time.perf_counter() - start, repr((terrain, dem_kind, muts))))
        SLOWEST.sort(reverse=True)
        del SLOWEST[3:]
        what = f"case:\n{scenario.read_text()}\nDEM: {dem_kind}\nstderr:\n{result.stderr}"
        if result.exception is not None and not isinstance(result.exception, SystemExit):
            import traceback

            tb = "".join(traceback.format_exception(result.exception))
            raise AssertionError(f"uncaught {type(result.exception).__name__}\n{tb}\n{what}")
        assert "Traceback" not in result.output, what
        if result.exit_code == 0:
            _check_run(out, what)
            OUTCOMES["run"] += 1
            return "run", []
        assert result.exit_code == EXIT_USER_ERROR, f"exit status {result.exit_code}\n{what}"
        assert not out.exists(), f"an output was written\n{what}"
        assert list(out.parent.iterdir()) == [], f"files left in the output folder\n{what}"
        lines = [ln for ln in result.stderr.splitlines() if ln and not ln.startswith("warning:")]
        assert lines and lines[0].startswith("error: "), what
        for line in lines:
            assert str(scenario) in line or str(dem) in line, (
                f"an error line names neither the scenario nor the DEM file: {line!r}\n{what}"
            )
            MESSAGES.setdefault(_blank(line.removeprefix("error: "), folder), line)
        OUTCOMES["error"] += 1
        return "error", lines


def _check_run(out: Path, what: str):
    assert out.is_file(), what
    ds = open_result(out)
    try:
        for name, var in {**ds.coords, **ds.data_vars}.items():
            if not np.issubdtype(var.dtype, np.floating):
                continue
            v = var.values
            if name in NAN_BY_CONTRACT:
                assert not np.isinf(v).any(), f"infinite values in {name}\n{what}"
            else:
                assert np.isfinite(v).all(), f"non-finite values in {name}\n{what}"
        assert np.all(ds["max_lava_thickness"].values >= 0.0), what
        a = ds.attrs
        emitted = float(a["emitted_volume_m3"])
        assert emitted > 0.0, what
        rest = (
            float(a["active_volume_m3"])
            + float(a["outflow_volume_m3"])
            + float(a.get("solidified_volume_m3", 0.0))
        )
        assert abs(emitted - rest) <= BUDGET_TOLERANCE * emitted, (
            f"budget: emitted {emitted!r} m3, active + outflow + solidified {rest!r} m3\n{what}"
        )
        assert float(a["volume_error"]) <= BUDGET_TOLERANCE, what
    finally:
        ds.close()


FUZZ_SETTINGS = dict(
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.mark.timeout(900)
@settings(max_examples=300, derandomize=True, **FUZZ_SETTINGS)
@given(cases)
@example(("plane", "plane", []))  # the base case runs
@example(("file", "plane", []))
def test_cli_ends_in_a_run_or_a_user_error(case):
    """300 generated cases (fixed by ``derandomize``, so CI tries the same ones), and the
    regression examples of the defects the fuzzing found."""
    run_case(*case)


@pytest.mark.timeout(3600)
@settings(max_examples=1500, **FUZZ_SETTINGS)
@given(cases)
def test_cli_ends_in_a_run_or_a_user_error_long(case):
    """1500 fresh cases."""
    run_case(*case)


def test_the_base_cases_run():
    """The unmutated scenarios are valid and run (the fuzzing starts from cases that pass)."""
    assert run_case("plane", "plane", [])[0] == "run"
    assert run_case("file", "plane", [])[0] == "run"


@pytest.mark.parametrize("dem_kind", DEM_KINDS)
def test_odd_dems(dem_kind):
    """Every odd DEM, with the valid scenario: a run where the DEM can carry lava (all elevations
    equal; one open cell under the vent; a nodata hole under the vent, which is land filled from
    its neighbours), else an error naming the DEM file or the vent's node."""
    outcome, lines = run_case("file", dem_kind, [])
    runs = {"plane", "flat", "one-open-cell"}
    assert outcome == ("run" if dem_kind in runs else "error"), lines
    if dem_kind == "nodata-at-vent":
        assert "lies on a nodata (closed) node" in lines[0]
    if dem_kind == "non-square":
        assert "only square cells are supported" in lines[0]


NO_VENTS = ("no-vents", None, None)
CYLINDER = [("set", "initial.shape", "cylinder"), ("set", "initial.x", 25.0),
            ("set", "initial.y", 20.0), ("set", "initial.thickness", 1.0), NO_VENTS]  # fmt: skip
BOX = [("set", "initial.shape", "box"), ("set", "initial.x_min", 0.0),
       ("set", "initial.y_min", 0.0), ("set", "initial.y_max", 40.0),
       ("set", "initial.thickness", 1.0), NO_VENTS]  # fmt: skip


@pytest.mark.timeout(120)
@pytest.mark.parametrize(
    ("mutations", "needle"),
    [
        # ZeroDivisionError: a particle volume that underflows to zero
        pytest.param([("set", "numerics.particle_spacing", 5e-324)],
                     "[numerics] particle_spacing = 4.94066e-324 m is out of range for this "
                     "terrain: must be in [0.05, 40] m", id="particle-spacing-tiny"),
        # a run with no particle at all: one particle larger than the terrain
        pytest.param([("set", "numerics.particle_spacing", 1e6)],
                     "[numerics] particle_spacing = 1e+06 m is out of range", id="particle-spacing-huge"),
        # ZeroDivisionError and OverflowError
        pytest.param([("set", "numerics.particle_thickness", 5e-324)],
                     "[numerics] particle_thickness = 4.94066e-324 m is out of range for a "
                     "particle's thickness: must be in [1e-06, 1e+06] m", id="particle-thickness-tiny"),
        pytest.param([("set", "numerics.particle_thickness", 1e300)],
                     "[numerics] particle_thickness = 1e+300 m is out of range", id="particle-thickness-huge"),
        # empty results: the run erupts less than one particle
        pytest.param([("set", "vents.0.effusion_rate", 5e-324)],
                     "less than one particle", id="rate-tiny"),
        pytest.param([("set", "lava.viscosity", 1e15)], "less than one particle",
                     id="viscosity-top-of-range"),
        pytest.param([("delete", "vents.0.effusion_rate", None),
                      ("set", "vents.0.effusion_curve", [[0.0, 1.0], [1e300, 1.0]])],
                     "less than one particle", id="curve-slow"),
        # ZeroDivisionError: a body with no lattice point; SolverError: non-finite velocity
        pytest.param([*CYLINDER, ("set", "initial.radius", 1e-3)],
                     "[initial] radius = 0.001 m is smaller than [numerics] particle_spacing = "
                     "2.5 m", id="cylinder-below-spacing"),
        pytest.param([*BOX, ("set", "initial.x_max", 5e-324)],
                     "[initial] x_max - x_min = 4.94066e-324 m is smaller than", id="box-below-spacing"),
        # a TerrainError that named neither the file nor the section
        pytest.param([("set", "terrain.slope_deg", 89.9)],
                     '[terrain] kind = "plane": slope_deg (degrees) must be in [0.0, 89.0], got 89.9',
                     id="terrain-parameter"),
        # a run that never advanced
        pytest.param([("set", "output.record_interval", 5e-324)],
                     "[output] record_interval = 4.94066e-324 s is out of range: must be 0 (every "
                     "step) or at least duration / 1e+06 = 2e-06 s", id="record-interval-tiny"),
        # a DEM cell the solver cannot use
        pytest.param([("set", "terrain.spacing", 1e300)],
                     "[terrain] spacing = 1e+300 m is out of range: must be in [0.001, 100000] m",
                     id="cell-huge"),
    ],
)  # fmt: skip
def test_defects_found_by_fuzzing(mutations, needle):
    """Each case the fuzzing found ending in a traceback, an empty result or a hang now ends
    in a one-line error that names the scenario file, the key, its value and the range."""
    outcome, lines = run_case("plane", "plane", mutations)
    assert outcome == "error"
    assert len(lines) == 1 and needle in lines[0], lines


def test_a_solver_failure_names_the_scenario():
    """A SolverError from the run (here the implicit step's collapse below ``min_dt``) is
    printed with the scenario file in front, exit status 2 and no output."""
    body = [
        ("set", "initial.shape", "box"),
        ("set", "initial.x_min", 10.0),
        ("set", "initial.x_max", 30.0),
        ("set", "initial.y_min", 10.0),
        ("set", "initial.y_max", 30.0),
        ("set", "initial.thickness", 2.0),
        NO_VENTS,
    ]
    outcome, lines = run_case(
        "plane", "plane", [*body, ("set", "numerics.integrator", "implicit"),
                           ("set", "numerics.min_dt", 100.0), ("set", "run.duration", 200.0),
                           ("set", "run.output_times", [])]
    )  # fmt: skip
    assert outcome == "error"
    assert "case.toml: implicit time step collapsed" in lines[0], lines
