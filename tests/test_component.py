"""Tests of lavahazard.component.LavaFlowSPH: Landlab's contract, coupling, and its physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from landlab import Component, FieldError, RasterModelGrid
from landlab.components import COMPONENTS, LinearDiffuser

import lavahazard as lh
from lavahazard.component import LavaFlowSPH
from lavahazard.errors import ScenarioError
from lavahazard.fields import LANDLAB_FIELDS
from lavahazard.terrain import flat, plane

SHAPE, DX = (41, 81), 5.0
Q = 5.0  # m3 s-1
VENT = (40.0, 100.0)
KW = {"viscosity": 1.0e4, "particle_spacing": 2.5, "seed": 3}


def _plane_grid(slope_deg=10.0, aspect_deg=90.0):
    return plane(shape=SHAPE, spacing=DX, slope_deg=slope_deg, aspect_deg=aspect_deg)


def _plane_component(**kw):
    grid = _plane_grid()
    comp = LavaFlowSPH(grid, **{**KW, **kw})
    comp.add_vent(*VENT, radius=5.0, effusion_rate=Q)
    return grid, comp


def _as_raster(grid, name):
    return np.asarray(grid.at_node[name]).reshape(grid.shape)


def _plane_scenario(duration):
    return lh.Scenario.from_dict(
        {
            "run": {"duration": duration, "output_times": [], "seed": KW["seed"]},
            "terrain": {
                "kind": "plane", "shape": list(SHAPE), "spacing": DX,
                "slope_deg": 10.0, "aspect_deg": 90.0,
            },
            "lava": {"viscosity": KW["viscosity"]},
            "vents": [{"x": VENT[0], "y": VENT[1], "radius": 5.0, "effusion_rate": Q}],
            "numerics": {"particle_spacing": KW["particle_spacing"]},
        }
    )  # fmt: skip


@pytest.fixture(scope="module")
def reference():
    """The same eruption run by lavahazard.simulate, 300 s."""
    return lh.simulate(_plane_scenario(300.0))


# --------------------------------------------------------------------------------------------
# Landlab's component contract: the checks of landlab's tests/components/test_components.py,
# which loops over landlab.components.COMPONENTS (not shipped in the wheel), applied here.
# --------------------------------------------------------------------------------------------

_REQUIRED_ATTRS = {"doc", "mapping", "dtype", "intent", "optional", "units"}
_VALID_LOCS = {"grid", "node", "link", "patch", "corner", "face", "cell"}


def test_public_name():
    assert lh.LavaFlowSPH is LavaFlowSPH
    assert "LavaFlowSPH" in lh.__all__


def test_landlab_unit_agnostic():
    assert LavaFlowSPH._unit_agnostic in (True, False)
    assert LavaFlowSPH.unit_agnostic is False  # SI units are built in (g, viscosity, ...)


def test_landlab_info_has_exactly_the_six_attributes():
    for name, meta in LavaFlowSPH._info.items():
        assert set(meta) == _REQUIRED_ATTRS, name


def test_landlab_info_valid_dtype_and_location():
    for name, meta in LavaFlowSPH._info.items():
        np.dtype(meta["dtype"])
        assert meta["mapping"] in _VALID_LOCS, name


def test_landlab_output_fields():
    """Landlab's test_component_output_fields: inputs as zeros on a 10 x 10 grid, no arguments."""
    grid = RasterModelGrid((10, 10))
    for name, meta in LavaFlowSPH._info.items():
        if meta["intent"].startswith("in"):
            grid.add_zeros(name, at=LavaFlowSPH.var_loc(name), dtype=LavaFlowSPH.var_type(name))
    LavaFlowSPH(grid)
    for name, meta in LavaFlowSPH._info.items():
        if meta["intent"].endswith("out") and not meta["optional"]:
            assert name in grid[meta["mapping"]], name
            assert grid[meta["mapping"]][name].dtype == meta["dtype"], name


def test_landlab_consistent_doc_names():
    """A field shared with Landlab's components carries the same doc string."""
    docs = {}
    for comp in COMPONENTS:
        for name, meta in comp._info.items():
            docs.setdefault(name, set()).add(str(meta["doc"]))
    shared = [name for name in LavaFlowSPH._info if name in docs]
    assert "topographic__elevation" in shared
    for name in shared:
        assert docs[name] == {LavaFlowSPH._info[name]["doc"]}, name


def test_info_fields_and_units_follow_the_registry():
    info = LavaFlowSPH._info
    # read every step; written only with solidification (frozen lava becomes ground)
    assert info["topographic__elevation"]["intent"] == "inout"
    for name in ("lava__thickness", "lava__arrival_time", "lava__temperature"):
        assert info[name]["intent"] == "out"
    assert info["lava__deposit_thickness"]["intent"] == "out"
    assert info["lava__temperature"]["optional"] is True
    assert info["lava__deposit_thickness"]["optional"] is True
    assert not info["lava__thickness"]["optional"] and not info["lava__arrival_time"]["optional"]
    for name, meta in info.items():
        assert meta["units"] == LANDLAB_FIELDS[name][0]
        assert meta["mapping"] == "node"
    assert LavaFlowSPH.name == "LavaFlowSPH"
    assert "doi" in LavaFlowSPH.cite_as
    assert set(LavaFlowSPH.output_var_names) == {
        "lava__thickness", "lava__arrival_time", "topographic__elevation",
    }  # fmt: skip
    assert {"lava__temperature", "lava__deposit_thickness"} <= set(LavaFlowSPH.optional_var_names)
    assert LavaFlowSPH.input_var_names == ("topographic__elevation",)
    assert LavaFlowSPH.var_units("lava__arrival_time") == "s"
    assert LavaFlowSPH.var_definition("lava__thickness") == LANDLAB_FIELDS["lava__thickness"][1]


def test_output_fields_exist_before_component_init(monkeypatch):
    seen = {}
    original = Component.__init__

    def spy(self, grid):
        seen["fields"] = set(grid.at_node)
        original(self, grid)

    monkeypatch.setattr(Component, "__init__", spy)
    grid = _plane_grid()
    LavaFlowSPH(grid)
    assert {"lava__thickness", "lava__arrival_time"} <= seen["fields"]
    assert "lava__temperature" not in grid.at_node  # only with cooling, which is absent


def test_missing_topography_is_a_landlab_field_error():
    with pytest.raises(FieldError, match="topographic__elevation"):
        LavaFlowSPH(RasterModelGrid((5, 5)))


def test_initial_fields():
    grid = _plane_grid()
    grid.add_ones("lava__thickness", at="node")  # stale output from an earlier run
    LavaFlowSPH(grid)
    assert np.all(grid.at_node["lava__thickness"] == 0.0)
    assert np.all(np.isnan(grid.at_node["lava__arrival_time"]))


# --------------------------------------------------------------------------------------------
# Keywords
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        (
            {"viscosity": -1.0},
            r"viscosity = -1\.0 is out of range: must be in \[0\.001, 1e\+15\] Pa s",
        ),
        ({"cfl": 0.0}, "cfl"),
        ({"integrator": "rk4"}, "integrator"),
        ({"terrain_gradient": "fancy"}, "'central'"),
        ({"thickness_threshold": 0.0}, "thickness_threshold"),
        ({"yield_strength": 100.0}, "'bingham' effect"),
        ({"effects": ("viscous", "lava_lamp")}, r'effects\[1\] = "lava_lamp": must be one of'),
        ({"effects": ("viscous", "solidification")}, "'cooling' or 'bingham'"),
        ({"viscosity_law": "arrhenius"}, "viscosity_law"),
        ({"seed": -2}, "seed"),
        ({"reconstruction": "splat"}, r'reconstruction = "splat": must be one of'),
    ],
)
def test_bad_keyword(kw, match):
    with pytest.raises(ScenarioError, match=match):
        LavaFlowSPH(_plane_grid(), **kw)


def test_a_waning_vent_erupts_the_exponentials_volume():
    """add_vent(effusion_decay=tau): the rate Q0 exp(-t / tau) from the call on, as the
    scenario's [[vents]] effusion_decay; a vent that opens at t0 erupts Q0 tau (1 - exp(-t /
    tau)) by t0 + t (hand calculation), within the 0.05 % of the sampled curve."""
    comp = LavaFlowSPH(_plane_grid(), **KW)
    comp.run_one_step(10.0)  # the vent opens on the component's clock, not at 0
    comp.add_vent(*VENT, radius=5.0, effusion_rate=Q, effusion_decay=100.0)
    vent = comp.vents[0]
    assert vent.rate(10.0) == pytest.approx(Q, rel=1e-12)
    assert vent.rate(110.0) == pytest.approx(Q * math.exp(-1.0), rel=5e-4)
    assert vent.volume_between(10.0, 210.0) == pytest.approx(
        Q * 100.0 * (1.0 - math.exp(-2.0)), rel=5e-4
    )
    with pytest.raises(ScenarioError, match="effusion_decay: wanes an effusion_rate"):
        comp.add_vent(*VENT, effusion_curve=[(0.0, 1.0), (5.0, 1.0)], effusion_decay=100.0)


def test_bad_vents():
    """add_vent and add_lava check their values as a scenario's [[vents]] and [initial] are."""
    comp = LavaFlowSPH(_plane_grid())
    with pytest.raises(
        ScenarioError, match=r"add_vent \(-10\.0, 50\.0\) m lies outside the terrain"
    ):
        comp.add_vent(-10.0, 50.0, effusion_rate=1.0)
    with pytest.raises(ScenarioError, match=r"no eruption rate; give effusion_rate \(m3 s-1\) or"):
        comp.add_vent(50.0, 50.0)
    with pytest.raises(ScenarioError, match="strictly increasing"):
        comp.add_vent(50.0, 50.0, effusion_curve=[(10.0, 1.0), (5.0, 1.0)])
    with pytest.raises(ScenarioError, match="needs both x2 and y2"):
        comp.add_vent(50.0, 50.0, effusion_rate=1.0, x2=60.0)
    with pytest.raises(
        ScenarioError, match=r"add_vent radius = -1\.0 is out of range: must be > 0 m"
    ):
        comp.add_vent(50.0, 50.0, radius=-1.0, effusion_rate=1.0)
    with pytest.raises(ScenarioError, match=r"effusion_curve\[1\]\[0\] = -5\.0 is out of range"):
        comp.add_vent(50.0, 50.0, effusion_curve=[(0.0, 1.0), (-5.0, 1.0)])
    with pytest.raises(ScenarioError, match=r"thickness = -1\.0 is out of range: must be > 0 m"):
        comp.add_lava(50.0, 50.0, thickness=-1.0, radius=5.0)
    with pytest.raises(ScenarioError, match=r"add_lava \(50\.0, 500\.0\) m lies outside"):
        comp.add_lava(50.0, 500.0, thickness=1.0, radius=5.0)
    with pytest.raises(ValueError, match="dt"):
        comp.run_one_step(-1.0)


# --------------------------------------------------------------------------------------------
# Agreement with simulate(), volume and arrival time
# --------------------------------------------------------------------------------------------


def test_one_step_is_simulate(reference):
    """One run_one_step(duration) takes the very steps simulate() takes: same fields."""
    grid, comp = _plane_component()
    comp.run_one_step(300.0)
    np.testing.assert_array_equal(_as_raster(grid, "lava__thickness"), reference.lava_thickness)
    np.testing.assert_array_equal(_as_raster(grid, "lava__arrival_time"), reference.arrival_time)
    assert comp.solver.counters.n_steps == reference.attrs["n_steps"]
    assert comp.emitted_volume == pytest.approx(reference.attrs["emitted_volume_m3"], rel=1e-15)


def test_recording_every_step_is_simulate_recording_every_step():
    """With record_travel = 0 both sample after every internal step: the same arrival times."""
    grid, comp = _plane_component(record_travel=0.0)
    comp.run_one_step(300.0)
    every = lh.simulate(_plane_scenario(300.0).with_overrides(["output.record_travel=0"]))
    assert comp.eruption.recorder.n_records == every.attrs["n_records"]
    np.testing.assert_array_equal(_as_raster(grid, "lava__arrival_time"), every.arrival_time)


def test_the_reconstruction_passes_through_as_in_simulate():
    """``reconstruction="kernel"`` draws the whole kernels, as the scenario key does in
    simulate(), and not the default's maps (whose edge ends at the columns)."""
    grid, comp = _plane_component(reconstruction="kernel")
    comp.run_one_step(300.0)
    kernel = lh.simulate(_plane_scenario(300.0).with_overrides(["output.reconstruction=kernel"]))
    h = _as_raster(grid, "lava__thickness")
    np.testing.assert_array_equal(h, kernel.lava_thickness)
    assert comp.to_dataset().attrs["reconstruction"] == "kernel"
    columns = LavaFlowSPH.from_scenario(_plane_scenario(300.0))
    columns.run_one_step(300.0)
    # the same particles: the columns' footprint lies inside the kernels'
    h_columns = _as_raster(columns.grid, "lava__thickness")
    assert np.all(h[h_columns > 0.0] > 0.0) and (h > 0.0).sum() > (h_columns > 0.0).sum()


def test_from_scenario_is_simulate(reference):
    comp = LavaFlowSPH.from_scenario(_plane_scenario(300.0))
    comp.run_one_step(300.0)
    np.testing.assert_array_equal(
        _as_raster(comp.grid, "lava__thickness"), reference.lava_thickness
    )
    ds = comp.to_dataset()
    assert ds.lava_thickness.attrs["units"] == "m"
    np.testing.assert_array_equal(ds.max_lava_thickness, reference.max_lava_thickness)
    np.testing.assert_array_equal(ds.vent_x, [VENT[0]])
    # the lubrication law's range, as simulate() reports it (the same steps, the same numbers)
    for key in ("max_reduced_reynolds", "inertial_volume_share"):
        assert ds.attrs[key] == reference.attrs[key]


@pytest.mark.parametrize(
    ("effects", "lava"),
    [
        (["viscous", "cooling"], {}),
        (
            ["viscous", "cooling", "heat_diffusion", "solidification"],
            {"solidus_temperature": 1400.0},
        ),
        (["viscous", "bingham"], {"yield_strength": 2000.0}),
    ],
)
def test_from_scenario_with_effects_is_simulate(effects, lava):
    data = _plane_scenario(300.0).to_dict()
    data["physics"]["effects"] = effects
    data["lava"].update(lava)
    sc = lh.Scenario.from_dict(data)
    ds = lh.simulate(sc)
    comp = LavaFlowSPH.from_scenario(sc)
    z0 = comp.grid.at_node["topographic__elevation"].copy()
    comp.run_one_step(300.0)
    grid = comp.grid
    assert comp.effects == tuple(effects)
    np.testing.assert_array_equal(_as_raster(grid, "lava__thickness"), ds.lava_thickness)
    if "cooling" in effects:
        temp = _as_raster(grid, "lava__temperature")
        np.testing.assert_array_equal(temp, ds.lava_temperature)
        lava_there = _as_raster(grid, "lava__thickness") > 1e-3 * 0.1
        assert np.all(np.isnan(temp[~lava_there]))
        t_lava = temp[lava_there]
        assert np.all(
            (t_lava > sc.lava.ambient_temperature) & (t_lava <= sc.lava.eruption_temperature)
        )
        p = comp.particles
        np.testing.assert_array_equal(p["temperature"], comp.solver.temperature)
        assert p["temperature"].max() <= sc.lava.eruption_temperature
    else:
        assert "lava__temperature" not in grid.at_node
        assert "temperature" not in comp.particles
    if "solidification" in effects:
        solid = comp.solidified_volume
        assert solid > 0 and solid == pytest.approx(ds.attrs["solidified_volume_m3"])
        # the frozen lava is now ground, for every other component of the model
        dz = _as_raster(grid, "topographic__elevation") - z0.reshape(grid.shape)
        np.testing.assert_allclose(dz, ds.deposit_thickness, atol=1e-12)
        # dz is a difference of elevations (~100 m): its round-off is ~1e-14 m, which on a
        # deposit's thinnest edge (1e-9 m) is more than rtol (measured 1.7e-15 m, one node)
        np.testing.assert_allclose(dz, _as_raster(grid, "lava__deposit_thickness"), atol=1e-12)
        assert dz.sum() * DX**2 == pytest.approx(solid, rel=1e-9)
        budget = comp.active_volume + comp.outflow_volume + solid
        assert budget == pytest.approx(comp.emitted_volume, rel=1e-12)
        # the component does not take its own deposit for an edit by someone else
        terrain = comp.solver.terrain
        comp.run_one_step(1.0)
        assert comp.solver.terrain is terrain
    else:
        assert "lava__deposit_thickness" not in grid.at_node


#: Attributes that differ between two runs of the same scene, or name what made the dataset.
_NOT_COMPARED = {"wall_time_s", "solver_wall_time_s", "history"}


def _assert_same_dataset(a, b):
    """The same variables, bit for bit, with the same attributes, and the same global
    attributes but the wall times and the history."""
    a, b = a.copy(), b.copy()
    for ds in (a, b):
        ds.attrs = {k: v for k, v in ds.attrs.items() if k not in _NOT_COMPARED}
    xr.testing.assert_identical(a, b)


@pytest.mark.parametrize(
    "over",
    [
        {"run.output_times": [100.0, 300.0]},
        {
            "physics.effects": ["viscous", "cooling", "heat_diffusion", "solidification"],
            "lava.solidus_temperature": 1400.0,
            "output.record_interval": 20.0,
        },
        {"numerics.integrator": "implicit", "run.output_times": [150.0, 300.0]},
    ],
    ids=["snapshots", "cooling-interval", "implicit"],
)
def test_to_dataset_is_simulate_dataset(over):
    """from_scenario(sc) run for the scenario's duration returns simulate(sc)'s dataset: the
    maps, snapshots, stop causes and budget variables, and every attribute (n_steps, the
    implicit_* and budget attributes, stop_reason, ...)."""
    sc = _plane_scenario(300.0).with_overrides(over)
    ds = lh.simulate(sc)
    comp = LavaFlowSPH.from_scenario(sc)
    comp.run_one_step(300.0)
    got = comp.to_dataset()
    if "deposit_thickness" in ds:
        # the component lays the frozen lava on its grid's ground, simulate() leaves the
        # scenario's terrain as it was: the elevations differ by the deposit (to rounding)
        np.testing.assert_allclose(
            got.topographic__elevation - ds.topographic__elevation, ds.deposit_thickness,
            atol=1e-12,
        )  # fmt: skip
        assert float(ds.deposit_thickness.max()) > 0.0
        got["topographic__elevation"] = ds.topographic__elevation
    _assert_same_dataset(got, ds)
    assert ": lavahazard.component.LavaFlowSPH (" in got.attrs["history"]
    if "implicit" in over.values():
        assert got.attrs["implicit_step"] == "newton" and got.attrs["n_steps"] > 0


def test_keyword_component_dataset_is_simulate_dataset(reference):
    """Built from keywords (no scenario), the component's dataset is simulate()'s for the same
    scene but for the scenario text and the title, which name the scenario."""
    grid, comp = _plane_component()
    comp.run_one_step(300.0)
    got = comp.to_dataset()
    for ds in (got, reference):
        for key in ("scenario", "title"):
            ds.attrs.pop(key, None)
    _assert_same_dataset(got, reference)


@pytest.fixture(scope="module")
def chunked():
    """The eruption in ten calls of 30 s, with the fields after each call."""
    grid, comp = _plane_component()
    history = []
    for _ in range(10):
        comp.run_one_step(30.0)
        history.append(
            (
                comp.current_time,
                _as_raster(grid, "lava__thickness").copy(),
                _as_raster(grid, "lava__arrival_time").copy(),
                comp.emitted_volume,
                comp.active_volume,
                comp.outflow_volume,
            )
        )
    return grid, comp, history


def test_volume_is_conserved(chunked):
    grid, comp, history = chunked
    v_p = comp.solver.numerics.particle_volume
    for t, h, _, emitted, active, outflow in history:
        erupted = Q * t
        # the vents erupt exactly Q t; what is not yet a whole particle waits in the backlog
        assert erupted - v_p <= emitted <= erupted + 1e-9
        assert active + outflow == pytest.approx(emitted, rel=1e-12)
        # the thickness on the nodes holds the lava: sum h dA = active volume, up to the
        # quadrature of kernels about one node wide (1.3 % with the first 15 particles)
        assert h.sum() * DX**2 == pytest.approx(active, rel=0.02)
    assert history[-1][1].sum() * DX**2 == pytest.approx(history[-1][4], rel=0.01)
    assert comp.current_time == 300.0
    backlog = comp.solver.emitter.backlog.sum()
    assert comp.emitted_volume + backlog == pytest.approx(Q * 300.0, rel=1e-12)


def test_chunked_run_agrees_with_simulate(chunked, reference):
    """Other step boundaries give another particle history, but the same flow."""
    grid, comp, history = chunked
    h = history[-1][1]
    ref = reference.lava_thickness.values
    assert h.sum() == pytest.approx(ref.sum(), rel=0.01)
    wet, ref_wet = h >= 0.1, ref >= 0.1
    jaccard = (wet & ref_wet).sum() / (wet | ref_wet).sum()
    assert jaccard > 0.85
    # the fronts reach the same distance down the slope, within two nodes
    cols = np.nonzero(wet.any(axis=0))[0]
    ref_cols = np.nonzero(ref_wet.any(axis=0))[0]
    assert abs(cols.max() - ref_cols.max()) <= 2
    assert np.abs(h - ref).sum() / ref.sum() < 0.15


def test_arrival_time_is_consistent(chunked):
    grid, comp, history = chunked
    t_prev = 0.0
    seen = np.zeros(grid.shape, dtype=bool)
    max_h = comp.max_thickness.reshape(grid.shape)
    for t, h, arrival, *_ in history:
        arrived = np.isfinite(arrival)
        # once arrived, the arrival time stays; new arrivals fall within this call
        assert np.all(arrived[seen])
        new = arrived & ~seen
        assert np.all((arrival[new] > t_prev) & (arrival[new] <= t))
        np.testing.assert_array_equal(arrival[seen], history[-1][2][seen])
        assert np.all(h[h >= 0.1] >= 0.1) and np.all(arrived[h >= 0.1])
        seen |= arrived
        t_prev = t
    # NaN exactly where the thickness never reached the threshold
    np.testing.assert_array_equal(np.isfinite(history[-1][2]), max_h >= 0.1)
    # the vent node is reached first, and arrival grows down the slope
    arrival = history[-1][2]
    r, c = int(VENT[1] / DX), int(VENT[0] / DX)
    assert arrival[r, c] == np.nanmin(arrival)
    row = arrival[r, c:]
    row = row[np.isfinite(row)]
    assert row.size > 5 and np.all(np.diff(row) >= 0)


def test_zero_dt_and_no_lava():
    grid = _plane_grid()
    comp = LavaFlowSPH(grid)
    comp.run_one_step(0.0)
    comp.run_one_step(10.0)
    assert comp.current_time == 10.0
    assert comp.solver is None and comp.emitted_volume == 0.0
    assert np.all(grid.at_node["lava__thickness"] == 0.0)


# --------------------------------------------------------------------------------------------
# Vents and bodies
# --------------------------------------------------------------------------------------------


def test_vent_added_later_opens_then():
    grid, comp = _plane_component()
    comp.run_one_step(60.0)
    first = comp.emitted_volume
    comp.add_vent(200.0, 100.0, radius=5.0, effusion_curve=[(0.0, 0.0), (20.0, 4.0), (40.0, 0.0)])
    comp.run_one_step(60.0)
    v_p = comp.solver.numerics.particle_volume
    # the second vent erupts its 80 m3 (triangle of 40 s x 4 m3/s) counted from when it was added
    expected = Q * 120.0 + 80.0
    assert expected - 2 * v_p <= comp.emitted_volume <= expected + 1e-9
    assert comp.emitted_volume > first + Q * 60.0
    h = _as_raster(grid, "lava__thickness")
    assert h[:, int(200.0 / DX) :].sum() > 0  # lava at and below the new vent
    assert len(comp.vents) == 2


def test_fissure_vent():
    grid = _plane_grid()
    comp = LavaFlowSPH(grid, **KW)
    comp.add_vent(40.0, 60.0, x2=40.0, y2=140.0, radius=3.0, effusion_rate=Q)
    comp.run_one_step(60.0)
    h = _as_raster(grid, "lava__thickness")
    rows = np.nonzero(h.max(axis=1) >= 0.1)[0]
    assert rows.min() * DX <= 65.0 and rows.max() * DX >= 135.0  # along the whole fissure


def test_lava_body_spreads_symmetrically_and_keeps_its_volume():
    grid = flat(shape=(41, 41), spacing=DX)
    comp = LavaFlowSPH(grid, viscosity=1.0e3, particle_spacing=2.5)
    comp.add_lava(100.0, 100.0, thickness=4.0, radius=20.0)
    volume = math.pi * 20.0**2 * 4.0
    assert comp.emitted_volume == pytest.approx(volume, rel=1e-12)
    arrival = _as_raster(grid, "lava__arrival_time")
    assert np.nanmax(arrival) == 0.0  # under the body: there at once
    comp.run_one_step(120.0)
    h = _as_raster(grid, "lava__thickness")
    assert h.sum() * DX**2 == pytest.approx(volume, rel=0.01)
    assert comp.active_volume == pytest.approx(volume, rel=1e-12)
    xx, yy = np.meshgrid(np.arange(41) * DX, np.arange(41) * DX)
    assert (h * xx).sum() / h.sum() == pytest.approx(100.0, abs=0.5)
    assert (h * yy).sum() / h.sum() == pytest.approx(100.0, abs=0.5)
    assert h.max() < 4.0  # it spread
    # a second body, added while the flow runs
    comp.add_lava(40.0, 40.0, thickness=2.0, radius=10.0)
    assert comp.emitted_volume == pytest.approx(volume + math.pi * 200.0, rel=1e-12)
    assert _as_raster(grid, "lava__thickness")[8, 8] > 1.0


# --------------------------------------------------------------------------------------------
# Coupling: another model edits the topography between lava steps
# --------------------------------------------------------------------------------------------


def _centroid_x(grid):
    h = _as_raster(grid, "lava__thickness")
    return (h * grid.x_of_node.reshape(grid.shape)).sum() / h.sum()


def test_topography_is_reread_each_step():
    """Tilting the plane the other way between steps turns the flow around."""
    grid, comp = _plane_component()
    comp.add_lava(200.0, 100.0, thickness=3.0, radius=15.0)
    comp.run_one_step(60.0)
    x_east = _centroid_x(grid)
    z = grid.at_node["topographic__elevation"]
    z[:] = 2 * z.mean() - z  # now it descends towards the west
    comp.run_one_step(60.0)
    np.testing.assert_array_equal(
        comp.solver.terrain.elevation.ravel(), grid.at_node["topographic__elevation"]
    )
    assert comp.solver.grad_x.mean() > 0  # uphill towards the east now
    assert _centroid_x(grid) < x_east - 10.0


def test_closing_nodes_removes_lava_as_outflow():
    grid = flat(shape=(21, 21), spacing=DX)
    comp = LavaFlowSPH(grid, viscosity=1.0e3, particle_spacing=2.5)
    comp.add_lava(50.0, 50.0, thickness=2.0, radius=15.0)
    comp.run_one_step(10.0)
    assert comp.outflow_volume == 0.0
    grid.status_at_node[grid.x_of_node < 50.0] = grid.BC_NODE_IS_CLOSED
    comp.run_one_step(10.0)
    assert comp.outflow_volume > 0.2 * comp.emitted_volume
    assert comp.active_volume + comp.outflow_volume == pytest.approx(comp.emitted_volume)
    assert _as_raster(grid, "lava__thickness")[:, :8].max() == 0.0


def _corrugated_grid():
    grid = _plane_grid(slope_deg=10.0)
    z = grid.at_node["topographic__elevation"]
    z += 8.0 * np.sin(2 * np.pi * grid.y_of_node / 50.0) * (grid.x_of_node > 60.0)
    return grid


def test_coupled_with_linear_diffuser():
    """LinearDiffuser smooths topographic__elevation between lava steps; the lava follows it."""
    grid = _corrugated_grid()
    z = grid.at_node["topographic__elevation"]
    lava = LavaFlowSPH(grid, **KW)
    lava.add_vent(*VENT, radius=5.0, effusion_rate=Q)
    diffuser = LinearDiffuser(grid, linear_diffusivity=1.0)
    for _ in range(6):
        lava.run_one_step(50.0)
        before = z.copy()
        diffuser.run_one_step(50.0)
        assert np.abs(z - before).max() > 0.01  # the diffuser did edit the topography
    lava.run_one_step(0.0)  # the lava component reads what the diffuser left
    np.testing.assert_array_equal(lava.solver.terrain.elevation.ravel(), z)
    assert lava.active_volume + lava.outflow_volume == pytest.approx(lava.emitted_volume)
    h = _as_raster(grid, "lava__thickness")
    assert h.sum() * DX**2 == pytest.approx(lava.active_volume, rel=0.01)

    # the same eruption on the corrugated terrain left as it was flows elsewhere
    still = _corrugated_grid()
    alone = LavaFlowSPH(still, **KW)
    alone.add_vent(*VENT, radius=5.0, effusion_rate=Q)
    for _ in range(6):
        alone.run_one_step(50.0)
    h_still = _as_raster(still, "lava__thickness")
    assert np.abs(h - h_still).sum() / h_still.sum() > 0.2


def test_the_runaway_bound_follows_terrain_another_component_raised():
    """The explicit loop bounds a particle's speed by the inviscid speed of a fall over the
    terrain's relief; a component that raised the topography between steps raises that relief."""
    from lavahazard.sph import explicit as ex

    grid = _corrugated_grid()
    z = grid.at_node["topographic__elevation"]
    lava = LavaFlowSPH(grid, **KW)
    lava.add_vent(*VENT, radius=5.0, effusion_rate=Q)
    lava.run_one_step(20.0)

    def relief():
        return lava.solver.steps.constants(lava.solver)["numerics"][ex.NM_RELIEF]

    assert relief() == pytest.approx(np.ptp(z))
    z += 200.0 * (grid.x_of_node > 150.0)  # a cliff raised by another process
    lava.run_one_step(20.0)
    assert relief() == pytest.approx(np.ptp(z))


@pytest.mark.parametrize("make", ["hex", "radial"])
def test_a_grid_that_is_not_a_raster_is_refused_by_name(make):
    from landlab import HexModelGrid, RadialModelGrid

    from lavahazard.errors import TerrainError

    grid = HexModelGrid((5, 5), spacing=10.0) if make == "hex" else RadialModelGrid(2, 6, 10.0)
    grid.add_zeros("topographic__elevation", at="node")
    with pytest.raises(
        TerrainError, match=f"RasterModelGrid with square cells only, got a {type(grid).__name__}"
    ):
        LavaFlowSPH(grid)
    assert "lava__thickness" not in grid.at_node  # the grid is left as it was
