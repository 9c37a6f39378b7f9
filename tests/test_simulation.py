"""The result contract of ``simulate`` and the volume budget with outflow."""

import re

import numpy as np
import pytest

import lavahazard as lh

CONTRACT_ATTRS = (
    "wall_time_s", "n_steps", "particle_steps", "emitted_volume_m3",
    "active_volume_m3", "outflow_volume_m3", "volume_error",
)  # fmt: skip


def _plane_scenario(**over):
    data = {
        "run": {"duration": 300.0, "output_times": [100.0, 300.0]},
        "terrain": {
            "kind": "plane",
            "shape": [41, 81],
            "spacing": 5.0,
            "slope_deg": 10.0,
            "aspect_deg": 90.0,
        },
        "lava": {"viscosity": 1.0e4},
        "vents": [{"x": 40.0, "y": 100.0, "radius": 5.0, "effusion_rate": 5.0}],
        "numerics": {"particle_spacing": 2.5},
    }
    for key, value in over.items():
        if "." not in key:  # a whole section
            data[key] = value
            continue
        section, name = key.split(".")
        data[section][name] = value
    return lh.Scenario.from_dict(data)


@pytest.fixture(scope="module")
def plane_run():
    sc = _plane_scenario()
    return sc, lh.simulate(sc)


def test_result_contract(plane_run):
    sc, ds = plane_run
    for name in ("lava_thickness", "max_lava_thickness", "arrival_time", "topographic__elevation"):
        assert ds[name].dims == ("y", "x")
    assert ds.lava_thickness_snapshots.dims == ("time", "y", "x")
    np.testing.assert_array_equal(ds.time.values, [100.0, 300.0])
    for name in CONTRACT_ATTRS:
        assert name in ds.attrs, name
    assert ds.attrs["n_steps"] > 0 and ds.attrs["particle_steps"] >= ds.attrs["n_steps"]
    assert ds.arrival_time.attrs["units"] == "s"


def test_arrival_time_is_consistent_with_thickness(plane_run):
    sc, ds = plane_run
    thr = sc.output.thickness_threshold
    reached = ds.max_lava_thickness.values >= thr
    arrived = np.isfinite(ds.arrival_time.values)
    np.testing.assert_array_equal(reached, arrived)  # NaN exactly where lava never came
    assert np.nanmax(ds.arrival_time.values) <= sc.run.duration
    # lava that arrived before a snapshot was there (thickness can only have reached thr by then)
    at100 = ds.arrival_time.values <= 100.0
    assert np.all(ds.max_lava_thickness.values[at100] >= thr)
    # the maximum bounds every snapshot and the final field
    assert np.all(
        ds.max_lava_thickness.values + 1e-12 >= ds.lava_thickness_snapshots.max("time").values
    )


def test_flow_goes_downhill(plane_run):
    sc, ds = plane_run
    h = ds.lava_thickness.values
    xc = np.sum(h * ds.x.values[None, :]) / h.sum()
    assert xc > sc.vents[0].x + 20.0  # aspect 90: downhill towards +x


def test_outflow_budget_exact():
    """Lava leaving through the east edge is counted: emitted = active + outflow to 1e-12."""
    sc = _plane_scenario(**{"run.duration": 900.0, "run.output_times": [], "lava.viscosity": 1.0e3})
    sc = lh.Scenario.from_dict(
        {**sc.to_dict(), "terrain": {**sc.to_dict()["terrain"], "shape": [41, 33]}}
    )
    ds = lh.simulate(sc)
    a = ds.attrs
    assert a["outflow_volume_m3"] > 0.0
    assert a["emitted_volume_m3"] == pytest.approx(
        a["active_volume_m3"] + a["outflow_volume_m3"], rel=1e-12, abs=0
    )
    assert a["volume_error"] <= 1e-12
    # the vent's erupted volume is all out but for less than one particle
    erupted = 5.0 * 900.0
    assert 0.0 <= erupted - a["emitted_volume_m3"] < a["particle_volume_m3"] + 1e-9


def test_vent_outside_terrain_is_an_error():
    data = _plane_scenario().to_dict()
    data["vents"] = [{"x": 5000.0, "y": 100.0, "radius": 5.0, "effusion_rate": 5.0}]
    with pytest.raises(lh.ScenarioError, match="outside"):
        lh.simulate(lh.Scenario.from_dict(data))


def test_solver_lava_defaults_are_the_scenario_defaults():
    """The solver's LavaProperties and the scenario's [lava] table declare the same defaults."""
    import dataclasses

    from lavahazard.scenario import SCHEMA
    from lavahazard.solver import LavaProperties

    for f in dataclasses.fields(LavaProperties):
        if f.name == "gravity":
            assert f.default == SCHEMA["physics"]["gravity"].default
        else:
            assert f.default == SCHEMA["lava"][f.name].default, f.name


@pytest.mark.parametrize("integrator", ["euler", "heun"])
def test_a_runaway_particle_stops_the_run_with_where_it_was(integrator):
    """A speed beyond 10^4 times the scene's inviscid bound is a solver failure, not a flow.

    After ten minutes of the Quickstart, the node nearest the thickest particle is raised by
    10^7 km (a state no step of this scene can reach): the lava beside it is driven at
    ~10^7 m/s, above 10^4 (2 sqrt(g h) + sqrt(2 g relief)) = 1.2 10^6 m/s for the scene's
    0.6 km relief, and the next step stops with an error that names the time, the speed and
    the position instead of moving the lava on. (A spike of 10^8 m is caught by the explicit
    step's floor first, at 6.6 10^5 m/s.)
    """
    from lavahazard.simulation import build_solver

    sc = lh.Scenario.default().with_overrides([
        "run.duration=600", "run.output_times=[]", "numerics.particle_spacing=10.0",
        f"numerics.integrator={integrator}",
    ])  # fmt: skip
    solver, _, _ = build_solver(sc)
    solver.prepare()
    solver.advance(600.0)
    ta = solver.terrain
    i = int(np.argmax(solver.thickness))
    c = int(round((solver.x[i] - ta.x0) / ta.dx))
    r = int(round((solver.y[i] - ta.y0) / ta.dx))
    ta.elevation[r, c] += 1.0e10
    with pytest.raises(lh.SolverError, match=r"ran away at t = [0-9.]+ s: [0-9.e+]+ m/s at \("):
        solver.advance(1200.0)
    assert 600.0 <= solver.t < 1200.0


@pytest.mark.parametrize(
    "numerics",
    [
        {"integrator": "euler"},
        {"integrator": "heun"},
        {"integrator": "implicit", "implicit_step": "newton"},
        {"integrator": "implicit", "implicit_step": "picard"},
    ],
    ids=["euler", "heun", "implicit-newton", "implicit-picard"],
)
def test_a_non_finite_state_stops_with_time_particle_and_position(numerics):
    """A particle whose volume is NaN (a corrupted state) makes its neighbours' velocities
    non-finite: every integrator stops with a SolverError naming the time, a particle and a
    position near the NaN one, instead of counting the particle as outflow."""
    from lavahazard.simulation import build_solver

    sc = _plane_scenario(**{f"numerics.{k}": v for k, v in numerics.items()})
    solver, _, _ = build_solver(sc)
    solver.advance(60.0)
    assert solver.n >= 20  # a flow, with neighbours around the particle corrupted below
    i = solver.n // 2
    x_bad, y_bad = float(solver.x[i]), float(solver.y[i])
    solver.volume[i] = np.nan
    solver.prepare()
    outflow = solver.outflow_volume
    with pytest.raises(lh.SolverError) as info:
        solver.advance(80.0)
    message = str(info.value)
    found = re.search(
        r"non-finite at t = ([\d.]+) s: particle (\d+) of (\d+), at \((-?[\d.]+), (-?[\d.]+)\) m",
        message,
    )
    assert found, message
    t, particle, n, x, y = (float(v) for v in found.groups())
    assert 60.0 <= t < 80.0 and 0 <= particle < n
    assert np.hypot(x - x_bad, y - y_bad) <= 2.0 * float(solver.l_max), (x, y, x_bad, y_bad)
    assert solver.outflow_volume == outflow


def test_maps_with_a_non_finite_value_are_not_handed_on():
    """The last guard before a result: a NaN in a thickness map is an error naming the map and
    the node; NaN where a map means "no lava" (arrival time) is fine."""
    from lavahazard.simulation import check_finite_maps

    x, y = np.arange(4) * 5.0, np.arange(3) * 5.0
    good = {"lava_thickness": np.zeros((3, 4)), "arrival_time": np.full((3, 4), np.nan)}
    check_finite_maps(good, x, y, 10.0)
    snaps = np.zeros((2, 3, 4))
    snaps[1, 2, 1] = np.inf
    with pytest.raises(
        lh.SolverError,
        match=r"lava_thickness_snapshots is not finite at node "
        r"\(5\.00, 10\.00\) m \(1 values\) at t = 10 s",
    ):
        check_finite_maps({**good, "lava_thickness_snapshots": snaps}, x, y, 10.0)


@pytest.mark.parametrize(
    "numerics",
    [
        {"integrator": "euler"},
        {"integrator": "implicit", "implicit_step": "newton"},
        {"integrator": "implicit", "implicit_step": "picard"},
    ],
    ids=["euler", "implicit-newton", "implicit-picard"],
)
def test_a_curve_opening_at_zero_rate_erupts_particle_by_particle(numerics):
    """An effusion curve that opens at zero rate, Q = 5 m3/s t / 3600 s: the first particle of
    ``V`` m3 is due at ``sqrt(2 V 3600 s / 5 m3/s)`` (the integral of the ramp), and the first
    step ends there with one particle, however far the next record lies, rather than at the record with all the lava erupted till then born
    on the vent."""
    from lavahazard.simulation import build_solver

    sc = _plane_scenario(**{
        "run.duration": 3600.0, "run.output_times": [],
        "vents": [{"x": 40.0, "y": 100.0, "radius": 5.0,
                   "effusion_curve": [[0.0, 0.0], [3600.0, 5.0]]}],
        "numerics": {"particle_spacing": 2.5, **numerics},
    })  # fmt: skip
    solver, _, _ = build_solver(sc)
    solver.prepare()
    vp = solver.emitter.particle_volume
    dt = solver.step(3600.0)
    assert dt == pytest.approx(np.sqrt(2.0 * vp * 3600.0 / 5.0), rel=1e-9)
    assert solver.n == 1
