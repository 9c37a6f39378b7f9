"""The hazard maps recorded as the lava moves, against a record at every step.

The every-step reference draws its maps with the gather (each node summing the particles
around it, :func:`~lavahazard.sph.interpolation.weighted_at_nodes`, the columns' cover applied
after), the runs under test with the recorder's own scatter (each particle adding its kernel to
the nodes of its support).
"""

import numpy as np
import pytest

import lavahazard as lh
from lavahazard.recording import GridRecorder
from lavahazard.sph.interpolation import weighted_at_nodes


def _gathered(self, solver, out=None, window=None, kernels=None, values=None):
    """:meth:`GridRecorder.interpolate` as a gather at every node of the window."""
    ta = self.terrain
    out = np.zeros(ta.elevation.shape) if out is None else out
    if solver.n == 0:
        return out
    k = self.kernels(solver) if kernels is None else kernels
    r_lo, r_hi, c_lo, c_hi = self.window(solver, k.support) if window is None else window
    if r_hi > r_lo and c_hi > c_lo:
        c = solver.cells
        weighted_at_nodes(
            solver.x, solver.y, k.weight, k.support, np.ones(1) if values is None else values,
            c.cell_start, c.x_min, c.y_min, c.cell_size, c.n_cx, c.n_cy,
            ta.x0, ta.y0, ta.dx, r_lo, r_hi, c_lo, c_hi, out, k.shape,
        )  # fmt: skip
        if k.cover is not None:
            cr, cc = r_lo - k.origin[0], c_lo - k.origin[1]
            covered = k.cover[cr : cr + r_hi - r_lo, cc : cc + c_hi - c_lo]
            out[r_lo:r_hi, c_lo:c_hi][~covered] = 0.0
        out[r_lo:r_hi, c_lo:c_hi][ta.closed[r_lo:r_hi, c_lo:c_hi]] = 0.0
    return out


def _scenario(integrator, travel):
    return lh.Scenario.from_dict(
        {
            "run": {"duration": 600.0, "output_times": [300.0]},
            "terrain": {
                "kind": "plane",
                "shape": [41, 81],
                "spacing": 5.0,
                "slope_deg": 10.0,
                "aspect_deg": 90.0,
            },  # fmt: skip
            "lava": {"viscosity": 1.0e4},
            "vents": [{"x": 40.0, "y": 100.0, "radius": 5.0, "effusion_rate": 5.0}],
            "numerics": {"particle_spacing": 2.5, "integrator": integrator},
            "output": {"record_travel": travel},
        }
    )


@pytest.fixture(scope="module", params=["euler", "implicit"])
def runs(request):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(GridRecorder, "interpolate", _gathered)
        every = lh.simulate(_scenario(request.param, 0.0))
    moving = lh.simulate(_scenario(request.param, 0.5))
    return every, moving, request.param


def test_recording_does_not_change_the_flow(runs):
    """The same steps, and the same maps at the snapshot and at the end whichever draws them."""
    every, moving, integrator = runs
    assert every.attrs["n_steps"] == moving.attrs["n_steps"]
    for name in ("lava_thickness", "lava_thickness_snapshots"):
        np.testing.assert_allclose(every[name].values, moving[name].values, rtol=1e-12, atol=0.0)


def test_records_follow_the_lava_not_the_steps(runs):
    every, moving, integrator = runs
    assert every.attrs["n_records"] == every.attrs["n_steps"] + 1
    assert moving.attrs["record_travel_m"] == 2.5  # half the 5 m raster spacing
    if integrator != "implicit":
        # an explicit step moves the lava a fraction of a particle's kernel
        assert moving.attrs["n_records"] < every.attrs["n_records"] / 3


def test_arrival_times_within_the_stated_resolution(runs):
    every, moving, integrator = runs
    a0, a1 = every.arrival_time.values, moving.arrival_time.values
    np.testing.assert_array_equal(np.isfinite(a0), np.isfinite(a1))  # the same footprint
    reached = np.isfinite(a0)
    late = a1[reached] - a0[reached]
    # never early: a record at every step sees the arrival first
    assert late.min() >= 0.0
    resolution = moving.attrs["arrival_time_resolution_s"]
    assert resolution > 0.0
    # late by at most the gap between two records (a node whose thickness touches the
    # threshold between two records and falls back is the exception)
    assert np.mean(late <= resolution + 1e-9) >= 0.99


def test_maximum_thickness_close_to_every_step(runs):
    every, moving, _ = runs
    m0, m1 = every.max_lava_thickness.values, moving.max_lava_thickness.values
    assert np.all(m1 <= m0 + 1e-12)  # a subset of the same states
    # beyond the vent (its 5 m radius and two 5 m kernels): the flow's own maxima; within it the
    # every-step record also sees each fresh particle's peak before it spreads (up to 18 % here)
    x, y = np.meshgrid(every.x.values, every.y.values)
    away = np.hypot(x - 40.0, y - 100.0) > 15.0
    reached = (m0 > 0.1) & away
    assert reached.sum() > 100
    rel = (m0[reached] - m1[reached]) / m0[reached]
    assert rel.max() < 0.03


# --------------------------------------------------------------------------------------
# How the particles are drawn: the columns against the whole kernels, on the same particles
# --------------------------------------------------------------------------------------


def _cylinder_solver(drop=None):
    """The constant-volume Huppert cylinder at 4 m particles on its 2.5 m raster, at t = 0;
    ``drop`` removes the particle nearest that point (a gap in the lattice)."""
    from lavahazard.simulation import build_solver

    sc = lh.Scenario.from_toml("scenarios/huppert_constant_volume.toml").with_overrides(
        ["numerics.particle_spacing=4.0"]
    )
    solver, _, _ = build_solver(sc)
    if drop is not None:
        k = int(np.argmin(np.hypot(solver.x - drop[0], solver.y - drop[1])))
        solver._keep(np.arange(solver.n) != k)
    solver.prepare()
    return solver


def _nodes(solver):
    ta = solver.terrain
    n_rows, n_cols = ta.elevation.shape
    return np.meshgrid(ta.x0 + ta.dx * np.arange(n_cols), ta.y0 + ta.dx * np.arange(n_rows))


@pytest.mark.parametrize("step", ["newton", "picard"])
def test_implicit_steps_are_not_cut_to_the_record_times(step):
    """Maps every 60 s of a flow whose implicit steps are 2-51 s: the records fall on the step
    ends before the steps that would pass their times, at most 60 s apart, and the run takes
    the steps it takes with records only at its snapshot and end (shortening each step that
    reached a record time took 4-5 steps more here: 23 against 19, 32 against 27)."""

    def run(interval):
        sc = _scenario("implicit", 0.0).with_overrides(
            [f'numerics.implicit_step="{step}"', f"output.record_interval={interval}"]
        )
        return lh.simulate(sc)

    on_time, free = run(60.0), run(600.0)
    assert on_time.attrs["n_records"] >= 600.0 / 60.0
    assert 0.0 < on_time.attrs["arrival_time_resolution_s"] <= 60.0 + 1e-9
    assert on_time.attrs["n_steps"] <= free.attrs["n_steps"] + 1


def test_the_columns_end_at_the_columns_and_keep_the_volume():
    """The columns' map holds the particles' volume to rounding, is empty beyond ``0.9
    sqrt(V/h)`` (or a raster cell) of every particle, where the whole kernels still put lava,
    and inside the body (beyond a support radius of its edge) is the kernels' map within the
    kernels' own quadrature error."""
    from lavahazard.recording import COLUMN_COVER, GridRecorder

    solver = _cylinder_solver()
    ta = solver.terrain
    columns = GridRecorder(ta).interpolate(solver)
    kernel = GridRecorder(ta, reconstruction="kernel").interpolate(solver)
    assert columns.sum() * ta.dx**2 == pytest.approx(solver.active_volume, rel=1e-12)
    xx, yy = _nodes(solver)
    cover = np.maximum(COLUMN_COVER * np.sqrt(solver.volume / solver.thickness), ta.dx)
    d = np.hypot(xx[..., None] - solver.x, yy[..., None] - solver.y)
    beyond = np.all(d >= cover, axis=-1)
    assert np.all(columns[beyond] == 0.0)
    assert kernel[beyond].max() > 0.1  # the kernels' tails: what the columns leave out
    r = np.hypot(xx - 200.0, yy - 200.0)
    inside = r < 50.0 - solver.smoothing.max()
    np.testing.assert_allclose(columns[inside], kernel[inside], rtol=0.01)


def test_a_node_whose_four_neighbours_are_covered_is_covered():
    """Particles on the nodes of a 7 x 7 block but its centre, each covering only its own node
    (thick: the cover radius is the raster cell, strictly within): the centre node lies in no
    column, but its four neighbours do, so it is covered and holds lava from the neighbours'
    kernels; the block keeps its volume to rounding."""
    from types import SimpleNamespace

    from lavahazard.recording import GridRecorder
    from lavahazard.sph.neighbours import build_cell_list
    from lavahazard.terrain import flat, terrain_arrays

    ta = terrain_arrays(flat(shape=(21, 21), spacing=1.0))
    gx, gy = np.meshgrid(np.arange(7.0, 14.0), np.arange(7.0, 14.0))
    keep = ~((gx == 10.0) & (gy == 10.0))
    x, y = gx[keep], gy[keep]
    cells = build_cell_list(x, y, 2.5)
    o = cells.order
    n = x.size
    solver = SimpleNamespace(
        x=x[o], y=y[o], volume=np.ones(n), thickness=np.full(n, 4.0),
        smoothing=np.full(n, 2.5), n=n, cells=cells,
    )  # fmt: skip
    h = GridRecorder(ta).interpolate(solver)
    assert h[10, 10] > 0.1 * h[8, 8]
    assert h.sum() == pytest.approx(n, rel=1e-12)
    # outside the block every node is empty: its particles cover their own nodes only
    assert np.all(h[:7] == 0.0) and np.all(h[:, 14:] == 0.0)


# --------------------------------------------------------------------------------------
# The Quickstart: the same maps as the gather drew, and within the resolution of every step
# --------------------------------------------------------------------------------------


def test_the_quickstart_maps_are_the_gathers_and_within_the_resolution_of_every_step():
    """The Quickstart (the embedded default scenario) recorded as the lava moves: drawn by the
    recorder's scatter it has the gather's maps at the same records (the same arrival times,
    maxima and snapshots to rounding); against a record after every step drawn by the gather,
    the same footprint, every node arrives within the stated resolution (56 s: late by 51 s at
    most, measured), and the maxima beyond 15 m of the vent are at most 5.8 % lower (measured:
    the record as the lava moves samples a thickness peak only when it falls on one)."""
    sc = lh.Scenario.default()
    moving = lh.simulate(sc)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(GridRecorder, "interpolate", _gathered)
        gathered = lh.simulate(sc)
        every = lh.simulate(sc.with_overrides(["output.record_travel=0"]))
    assert moving.attrs["n_records"] == gathered.attrs["n_records"] < every.attrs["n_records"] / 5
    np.testing.assert_array_equal(moving.arrival_time.values, gathered.arrival_time.values)
    for name in ("max_lava_thickness", "lava_thickness_snapshots", "lava_thickness"):
        np.testing.assert_allclose(moving[name].values, gathered[name].values, rtol=1e-12)
    a0, a1 = every.arrival_time.values, moving.arrival_time.values
    np.testing.assert_array_equal(np.isfinite(a0), np.isfinite(a1))
    reached = np.isfinite(a0)
    late = a1[reached] - a0[reached]
    assert late.min() >= 0.0 and reached.sum() > 400
    assert np.all(late <= moving.attrs["arrival_time_resolution_s"] + 1e-9)
    m0, m1 = every.max_lava_thickness.values, moving.max_lava_thickness.values
    assert np.all(m1 <= m0 + 1e-12)
    x, y = np.meshgrid(every.x.values, every.y.values)
    away = (m0 > 0.1) & (np.hypot(x - sc.vents[0].x, y - sc.vents[0].y) > 15.0)
    assert np.max((m0[away] - m1[away]) / m0[away]) < 0.06
