"""The hazard maps recorded as the lava moves, against a record at every step."""

import numpy as np
import pytest

import lavahazard as lh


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
    every = lh.simulate(_scenario(request.param, 0.0))
    moving = lh.simulate(_scenario(request.param, 0.5))
    return every, moving, request.param


def test_recording_does_not_change_the_flow(runs):
    every, moving, integrator = runs
    assert every.attrs["n_steps"] == moving.attrs["n_steps"]
    np.testing.assert_array_equal(every.lava_thickness.values, moving.lava_thickness.values)
    np.testing.assert_array_equal(
        every.lava_thickness_snapshots.values, moving.lava_thickness_snapshots.values
    )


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
