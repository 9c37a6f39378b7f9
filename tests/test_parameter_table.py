"""The parameter table (lavahazard.scenario.SCHEMA) is the one declaration of every parameter.

Each key says where its value goes (``Key.to``); the solver's inputs (``LavaProperties``,
``Numerics``) and the Landlab component's keywords are made from it. These tests set every key
to a value other than its default, from a TOML file and from the component's keywords, and
find each value unchanged where the table says it goes; and they check the other direction:
every solver input and every keyword is a key of the table.
"""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import numpy as np
import pytest

import lavahazard as lh
from lavahazard.component import LavaFlowSPH
from lavahazard.eruption import Eruption, build_solver
from lavahazard.scenario import SCHEMA, keys_to
from lavahazard.solver import LavaProperties, Numerics
from lavahazard.terrain import plane

SHAPE, DX = (21, 41), 5.0
VENT = {"x": 40.0, "y": 50.0, "radius": 5.0, "effusion_rate": 2.0}

#: Keys whose value must suit the scene (a spacing within the terrain, min_dt below max_dt);
#: every other key gets a value computed from its range by _other_value.
SCENE_VALUES = {
    ("numerics", "particle_spacing"): 1.7,
    ("numerics", "particle_thickness"): 0.8,
    ("numerics", "min_dt"): 1.0e-3,
    ("numerics", "max_dt"): 50.0,
    ("physics", "effects"): ["viscous", "bingham", "cooling", "crust"],
    ("run", "output_times"): [4.0, 8.0],
    ("run", "name"): "every_key",
    ("run", "seed"): 7,
}

#: Where the values of the keys that do not go to the solver's dataclasses arrive.
OWNERS = {"LavaProperties", "Numerics", "SPHSolver", "Effects", "GridRecorder", "Eruption",
          "PRESETS", "simulate", "build_solver", "load_terrain", "Vent", "Scenario"}  # fmt: skip


def _other_value(section, key, meta):
    """A valid value of the key that is not its default."""
    if (section, key) in SCENE_VALUES:
        return SCENE_VALUES[(section, key)]
    if meta.choices is not None and meta.type == "str":
        return next(c for c in meta.choices if c != meta.default)
    if meta.type == "bool":
        return not meta.default
    if meta.type == "int":
        return meta.default + 1
    assert meta.type == "float", (section, key)
    lo = meta.lo if meta.lo is not None else 0.0
    hi = meta.hi if meta.hi is not None else lo + 10.0
    value = lo + 0.37 * (hi - lo)
    assert meta.contains(value) and value != meta.default, (section, key)
    return value


def _keys(run=("seed", "output_times", "name")):
    """Every key of the sections a run takes its parameters from, with a value."""
    out = {}
    for section in ("lava", "physics", "numerics", "output"):
        for key, meta in SCHEMA[section].items():
            out[(section, key)] = _other_value(section, key, meta)
    for key in run:
        out[("run", key)] = SCENE_VALUES[("run", key)]
    return out


def _check_arrived(eruption, values):
    """Each value is where its key says it goes (the PRESETS key is tested on its own)."""
    solver = eruption.solver
    holders = {
        "LavaProperties": solver.lava,
        "Numerics": solver.numerics,
        "GridRecorder": eruption.recorder,
        "Eruption": eruption,
    }
    for (section, key), value in values.items():
        owner, name = SCHEMA[section][key].destination
        if owner in holders:
            arrived = getattr(holders[owner], name or key)
            expected = tuple(value) if isinstance(value, list) else value
            assert arrived == expected, (section, key, arrived, value)
    assert set(solver.effects.names) == set(values[("physics", "effects")])
    assert eruption.effects == solver.effects
    fresh = np.random.default_rng(values[("run", "seed")]).bit_generator.state
    assert solver.emitter.rng.bit_generator.state == fresh


def test_every_key_says_where_it_goes():
    for section, keys in SCHEMA.items():
        for key, meta in keys.items():
            assert meta.destination[0] in OWNERS, (section, key, meta.to)


def test_every_solver_input_is_a_key_and_every_key_an_input():
    """Both directions: the dataclasses' fields are exactly the keys that go to them."""
    for cls in (LavaProperties, Numerics):
        fields = {f.name for f in dataclasses.fields(cls)}
        assert fields == set(keys_to(cls.__name__)), cls.__name__
    # the renamed one: the scenario's cfl is the solver's c_adv
    assert keys_to("Numerics")["c_adv"][:2] == ("numerics", "cfl")
    # the defaults are the table's (Numerics leaves the two automatic sizes to its builder)
    numerics = Numerics(particle_spacing=1.0, particle_thickness=1.0)
    for name, (_, _, meta) in keys_to("Numerics").items():
        if meta.default is not None:
            assert getattr(numerics, name) == meta.default, name
    for name, (_, _, meta) in keys_to("LavaProperties").items():
        assert getattr(LavaProperties(), name) == meta.default, name


def test_every_key_set_in_toml_arrives_unchanged_in_the_solver(tmp_path: Path):
    values = _keys()
    data = {
        "run": {"duration": 10.0},
        "terrain": {"kind": "plane", "shape": list(SHAPE), "spacing": DX, "slope_deg": 10.0},
        "vents": [VENT],
    }
    for (section, key), value in values.items():
        data.setdefault(section, {})[key] = value
    path = tmp_path / "every_key.toml"
    path.write_text(lh.Scenario.from_dict(data).to_toml(), encoding="utf-8")
    scenario = lh.Scenario.from_toml(path)
    _check_arrived(Eruption.from_scenario(scenario), values)
    # simulate() runs to [run] duration
    assert lh.simulate(scenario).attrs["simulated_time_s"] == data["run"]["duration"]


def test_every_key_given_to_the_component_arrives_unchanged_in_the_solver():
    values = _keys(run=("seed",))
    grid = plane(shape=SHAPE, spacing=DX, slope_deg=10.0)
    comp = LavaFlowSPH(grid, **{key: value for (_, key), value in values.items()})
    comp.add_vent(VENT["x"], VENT["y"], radius=VENT["radius"], effusion_rate=2.0)
    comp.run_one_step(0.0)  # builds the solver, takes no step
    _check_arrived(comp.eruption, values)


def test_the_component_keywords_are_the_keys_with_their_defaults():
    """Both directions: every keyword is a key with the key's default, and every key of the
    sections the component takes is a keyword."""
    params = inspect.signature(LavaFlowSPH.__init__).parameters
    keywords = {n: p for n, p in params.items() if n not in ("self", "grid")}
    offered = {
        key: meta
        for section in ("physics", "lava", "numerics", "output")
        for key, meta in SCHEMA[section].items()
    }
    offered["seed"] = SCHEMA["run"]["seed"]
    assert set(keywords) == set(offered)
    for name, p in keywords.items():
        assert p.kind is inspect.Parameter.KEYWORD_ONLY, name
        assert p.default == offered[name].default, name
    # each keyword has its line in the docstring, with the key's meaning
    for name, meta in offered.items():
        body = LavaFlowSPH.__doc__.split(f"\n    {name} : ", 1)[1].split("\n", 1)[1]
        assert " ".join(body.split()).startswith(" ".join(meta.doc.split())[:40]), name


@pytest.mark.parametrize("preset", ["fast", "accurate"])
def test_the_accuracy_preset_fills_the_same_keys_in_toml_and_component(preset):
    data = {
        "run": {"duration": 10.0},
        "terrain": {"kind": "plane", "shape": list(SHAPE), "spacing": DX, "slope_deg": 10.0},
        "vents": [VENT],
        "numerics": {"accuracy": preset, "cfl": 0.2},
    }
    solver, _, _ = build_solver(lh.Scenario.from_dict(data))
    comp = LavaFlowSPH(plane(shape=SHAPE, spacing=DX, slope_deg=10.0), accuracy=preset, cfl=0.2)
    comp.add_vent(VENT["x"], VENT["y"], radius=5.0, effusion_rate=2.0)
    comp.run_one_step(0.0)
    expected = {"fast": (0.4, "euler", 2.0), "accurate": (0.2, "heun", 2.5)}[preset]
    for nm in (solver.numerics, comp.solver.numerics):
        assert (nm.c_diff, nm.integrator, nm.smoothing_factor) == expected
        assert nm.c_adv == 0.2  # a key given wins over the preset


def test_a_bad_keyword_names_the_key_the_value_and_the_range():
    grid = plane(shape=SHAPE, spacing=DX, slope_deg=10.0)
    with pytest.raises(lh.ScenarioError, match=r"solver_tolerance = 0\.0 is out of range: must "):
        LavaFlowSPH(grid, solver_tolerance=0.0)
    with pytest.raises(lh.ScenarioError, match=r"implicit_tolerance = 2\.0 .* in \(0, 1\]"):
        LavaFlowSPH(grid, implicit_tolerance=2.0)
    with pytest.raises(TypeError, match="did you mean 'c_diff'"):
        LavaFlowSPH(grid, c_dif=0.1)


def test_the_component_checks_the_particle_sizes_as_a_scenario_does():
    """The spacing and reference thickness a terrain takes are those build_solver accepts."""
    grid = plane(shape=SHAPE, spacing=DX, slope_deg=10.0)
    comp = LavaFlowSPH(grid, particle_spacing=0.04)  # below a hundredth of the 5 m cell
    comp.add_vent(VENT["x"], VENT["y"], radius=5.0, effusion_rate=2.0)
    with pytest.raises(lh.ScenarioError, match=r"particle_spacing = 0\.04 m is out of range for"):
        comp.run_one_step(0.0)
    data = {
        "run": {"duration": 10.0},
        "terrain": {"kind": "plane", "shape": list(SHAPE), "spacing": DX, "slope_deg": 10.0},
        "vents": [VENT],
        "numerics": {"particle_spacing": 0.04},
    }
    with pytest.raises(lh.ScenarioError, match=r"particle_spacing = 0\.04 m is out of range for"):
        build_solver(lh.Scenario.from_dict(data))
    comp = LavaFlowSPH(grid, particle_thickness=1.0e-7)
    with pytest.raises(lh.ScenarioError, match=r"particle_thickness = 1e-07 m is out of range"):
        comp.add_lava(VENT["x"], VENT["y"], thickness=1.0, radius=5.0)
