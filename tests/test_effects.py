"""Effects a la carte: every combination runs; effects that are off are never executed;
solidification keeps the budget and changes where a later flow goes."""

import itertools
import json
import subprocess
import sys

import numpy as np
import pytest

import lavahazard as lh
from lavahazard.compare import footprint_fit
from lavahazard.errors import LavaHazardWarning
from lavahazard.scenario import EFFECT_REQUIRES, KNOWN_EFFECTS
from lavahazard.simulation import post_eruption_terrain

OPTIONAL = (
    "bingham",
    "cooling",
    "crust",
    "heat_diffusion",
    "temperature_viscosity",
    "solidification",
    "inertia",
)


def _valid(combo):
    return all(
        any(n in combo for n in EFFECT_REQUIRES.get(e, ("viscous",)) if n != "viscous")
        or e not in EFFECT_REQUIRES
        for e in combo
    )


COMBOS = [
    ("viscous", *c)
    for k in range(len(OPTIONAL) + 1)
    for c in itertools.combinations(OPTIONAL, k)
    if _valid(c)
]


def test_the_combination_list_is_what_the_scenario_accepts():
    # a new effect in the scenario's registry must join the matrix
    assert set(OPTIONAL) == set(KNOWN_EFFECTS) - {"viscous"}
    base = lh.Scenario.default()
    for k in range(len(OPTIONAL) + 1):
        for c in itertools.combinations(OPTIONAL, k):
            effects = ["viscous", *c]
            over = [f"physics.effects={json.dumps(effects)}"]
            if _valid(c):
                base.with_overrides(over)
            else:
                with pytest.raises(lh.ScenarioError, match="needs"):
                    base.with_overrides(over)


#: Every integrator: explicit Euler and Heun, and the implicit grid solve with either step.
INTEGRATORS = {
    "euler": ["numerics.integrator=euler"],
    "heun": ["numerics.integrator=heun"],
    "newton": ["numerics.integrator=implicit", "numerics.implicit_step=newton"],
    "picard": ["numerics.integrator=implicit", "numerics.implicit_step=picard"],
}


@pytest.mark.parametrize("integrator", list(INTEGRATORS))
@pytest.mark.parametrize("effects", COMBOS, ids=["+".join(c[1:]) or "viscous" for c in COMBOS])
def test_every_combination_runs_the_stratovolcano(effects, integrator):
    """Every accepted combination of effects with every integrator: five minutes of the default
    scene at 10 m particles end with finite maps, the budget exact, and the maps the effects
    call for."""
    sc = lh.Scenario.default().with_overrides([
        "run.duration=300", "run.output_times=[]", "numerics.particle_spacing=10.0",
        f"physics.effects={json.dumps(list(effects))}", "lava.yield_strength=200",
        *INTEGRATORS[integrator],
    ])  # fmt: skip
    ds = lh.simulate(sc)
    for name, var in ds.data_vars.items():
        values = var.values
        if name in (
            "arrival_time",
            "lava_temperature",
            "max_surface_temperature",
            "topographic__elevation",
        ):
            values = values[np.isfinite(values)]  # NaN means 'no lava here' / nodata by contract
        assert np.all(np.isfinite(values)), name
    assert ds.attrs["volume_error"] <= 1e-12
    assert ds.attrs["n_steps"] > 0 and ds.attrs["emitted_volume_m3"] > 5000.0  # 20 m3/s, 300 s
    assert ("lava_temperature" in ds) == ("cooling" in effects)
    assert ("deposit_thickness" in ds) == ("solidification" in effects)


_PROBE = r"""
import inspect, json, sys
import lavahazard as lh
from lavahazard.physics import thermal, viscosity
from lavahazard.sph import conduction, deposition, explicit, motion
effects, integrator = json.loads(sys.argv[1]), sys.argv[2]
# the implicit steps are long: 3000 s take a few of them, enough to reach every effect's code
duration = 120 if integrator != "implicit" else 3000
sc = lh.Scenario.default().with_overrides([f"run.duration={duration}", "run.output_times=[]",
     "numerics.particle_spacing=10.0", "physics.effects=" + json.dumps(effects),
     "numerics.integrator=" + integrator])
lh.simulate(sc)
kernels = {"cooling": thermal.cool, "heat_diffusion": conduction._laplacian,
           "temperature_viscosity": viscosity.viscosity_at_temperature,
           "solidification": deposition.deposit_particles, "inertia": motion.inertial_velocity}
names = list(inspect.signature(explicit.advance.py_func).parameters)
loops = [dict(zip(names, (str(t) for t in sig))) for sig in explicit.advance.signatures]
print(json.dumps({"kernels": {k: len(f.signatures) for k, f in kernels.items()}, "loops": loops}))
"""

#: The compiled explicit loop's input of each effect: ``None`` (its type ``none``) switches the
#: effect's branches out before Numba compiles (``lavahazard.sph.explicit``).
_EFFECT_INPUT = {
    "cooling": "temperature", "crust": "crust", "heat_diffusion": "heat_kappa",
    "temperature_viscosity": "viscosity_law", "solidification": "deposit", "inertia": "inertia",
}  # fmt: skip


@pytest.mark.parametrize(
    "effects",
    [["viscous"], ["viscous", "cooling"], ["viscous", "bingham", "solidification", "inertia"]],
)
@pytest.mark.parametrize("integrator", ["euler", "implicit"])
def test_effects_that_are_off_are_never_compiled_or_run(effects, integrator):
    """A fresh process: an effect's code is compiled only if the scene asked for it.

    The implicit integrator calls the effects' kernels from Python: a kernel has a compiled
    signature only if its effect is on. The explicit loop calls them from compiled code, one
    variant per set of effects: the variant that ran has ``none`` for the input of every effect
    that is off (so its branches were removed before compiling: a ``None`` cannot be typed as
    the arrays those branches index) and a real type for every effect that is on.
    """
    out = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(effects), integrator],
        capture_output=True,
        text=True,
        check=True,
    )
    probe = json.loads(out.stdout.strip().splitlines()[-1])
    compiled = probe["kernels"]
    for name, n_signatures in compiled.items():
        if name not in effects:
            assert n_signatures == 0, (name, compiled)
    if integrator == "implicit":
        # the effects that act at every step did run (solidification compiles at the first freeze)
        for name in ("cooling", "inertia"):
            if name in effects:
                assert compiled[name] > 0, (name, compiled)
        assert probe["loops"] == []
        return
    assert len(probe["loops"]) == 1, probe["loops"]
    loop = probe["loops"][0]
    for name, arg in _EFFECT_INPUT.items():
        assert (loop[arg] == "none") == (name not in effects), (name, loop[arg])


def _solidifying_flow(grid=None, vent_y=100.0):
    sc = lh.Scenario.from_dict({
        "run": {"duration": 3000.0},
        "terrain": {"kind": "plane", "shape": [41, 81], "spacing": 5.0, "slope_deg": 8.0, "aspect_deg": 90.0},
        "lava": {"viscosity": 2e4, "solidus_temperature": 1403.15, "eruption_temperature": 1423.15,
                 "convective_coefficient": 50.0},
        "vents": [{"x": 60.0, "y": vent_y, "radius": 5.0,
                   "effusion_curve": [[0.0, 3.0], [1500.0, 3.0], [1500.1, 0.0]]}],
        "physics": {"effects": ["cooling", "solidification"]},
        "numerics": {"particle_spacing": 2.5},
    })  # fmt: skip
    return sc, lh.simulate(sc, grid=grid)


@pytest.fixture(scope="module")
def solidified_flow():
    """The solidifying flow on bare ground, run once for the tests that read it (a simulation
    is deterministic: the same scene gives the same flow)."""
    return _solidifying_flow()[1]


def test_solidification_budget_and_deposit(solidified_flow):
    ds = solidified_flow
    a = ds.attrs
    assert a["solidified_volume_m3"] > 0.5 * a["emitted_volume_m3"]
    total = a["active_volume_m3"] + a["outflow_volume_m3"] + a["solidified_volume_m3"]
    assert total == pytest.approx(a["emitted_volume_m3"], rel=1e-12, abs=0)
    assert a["volume_error"] <= 1e-12
    dx = float(ds.x[1] - ds.x[0])
    # the raster gains exactly the frozen volume (normalised deposition)
    assert ds.deposit_thickness.sum().item() * dx * dx == pytest.approx(
        a["solidified_volume_m3"], rel=1e-9
    )


def test_a_second_eruption_flows_over_the_first_deposit(solidified_flow):
    """The same vent erupting again on the post-eruption terrain goes elsewhere than on bare ground."""
    first = bare = solidified_flow  # the first eruption is also the same one on bare ground
    new_ground = post_eruption_terrain(first)
    deposit = first.deposit_thickness.values > 0.1
    _, second = _solidifying_flow(grid=new_ground)
    on_deposit = (second.max_lava_thickness.values > 0.1) & deposit
    assert on_deposit.sum() > 10  # the second flow runs over the first deposit
    fit = footprint_fit(second, bare.max_lava_thickness > 0.1, threshold=0.1)
    assert fit.jaccard < 0.9  # ... and the deposit changes where it goes
    # it ends further from the vent than on bare ground (the first flow built a ramp)
    cx_bare = np.average(
        np.meshgrid(bare.x, bare.y)[0], weights=bare.deposit_thickness.values + 1e-12
    )
    cx_second = np.average(
        np.meshgrid(second.x, second.y)[0], weights=second.deposit_thickness.values + 1e-12
    )
    assert cx_second != pytest.approx(cx_bare, abs=1.0)


def _slab_centroid(mu, effects):
    sc = lh.Scenario.from_dict({
        "run": {"duration": 120.0},
        "terrain": {"kind": "plane", "shape": [41, 121], "spacing": 5.0, "slope_deg": 5.0, "aspect_deg": 90.0},
        "lava": {"viscosity": mu},
        "initial": {"shape": "box", "x_min": 20.0, "x_max": 60.0, "y_min": 80.0, "y_max": 120.0, "thickness": 2.0},
        "physics": {"effects": effects},
        "numerics": {"particle_spacing": 2.5},
    })  # fmt: skip
    ds = lh.simulate(sc)
    h = ds.lava_thickness.values
    return float(np.sum(h * ds.x.values[None, :]) / h.sum())


def test_inertia_agrees_with_lubrication_when_viscous_and_parts_when_not():
    """A 2 m slab released on a 5 degree slope, centroid after 120 s (starts at x = 40 m).

    Measured: 10^4 Pa s, 53.28 m (lubrication) vs 53.20 m (inertia), 0.1 % apart: the drag
    time rho h^2/(3 mu) is 0.3 ms. 10^2 Pa s: 150.1 vs 142.7 m, 5 % apart: the lava needs
    time to accelerate to its lubrication speed (drag time 33 ms, speeds of metres a second).
    """
    viscous = _slab_centroid(1e4, ["viscous"])  # no lubrication advisory (warnings are errors)
    assert _slab_centroid(1e4, ["viscous", "inertia"]) == pytest.approx(viscous, rel=0.01)
    # where inertia matters the lubrication run says so (reduced Reynolds number above 1)
    with pytest.warns(LavaHazardWarning, match="add 'inertia'"):
        fast = _slab_centroid(1e2, ["viscous"])
    inertial = _slab_centroid(1e2, ["viscous", "inertia"])
    assert inertial < fast and (fast - inertial) / (fast - 40.0) > 0.03
