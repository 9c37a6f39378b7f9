"""Acceptance tests of the Monte Carlo ensembles (issue 7), on a real Dask LocalCluster.

Every member here is a tiny eruption (a 400 m plane, 5 m particles, two to four minutes of
lava): a fraction of a second each, so the whole file runs in well under 90 s on 2 cores.
The unit tests of each module are in ``tests/ensemble/``.
"""

import functools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from scipy import stats

from lavahazard.cli import EXIT_USER_ERROR, main
from lavahazard.ensemble import load_scenario, member_parameters, member_scenario, run_ensemble
from lavahazard.ensemble.checkpoint import read_checkpoint
from lavahazard.errors import OutputError
from lavahazard.fields import SINGLE_PRECISION
from lavahazard.io import open_result
from lavahazard.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
MEMBERS = 10

PLANE = """\
[run]
duration = 240.0

[terrain]
kind = "plane"
shape = [41, 41]
spacing = 10.0
slope_deg = 5.0
aspect_deg = 90.0

[lava]
viscosity = 1.0e3

[[vents]]
x = 120.0
y = 200.0
radius = 10.0
effusion_rate = 3.0

[numerics]
particle_spacing = 5.0

[ensemble]
members = {members}
seed = {seed}
vent = {{ kind = "circle", x = 120.0, y = 200.0, radius = 60.0 }}

[ensemble.sample]
"vents.effusion_rate" = {{ dist = "lognormal", median = 3.0, sigma = 0.5 }}
"lava.viscosity" = {{ dist = "uniform", low = 1.0e3, high = 3.0e3 }}
"run.duration" = {{ dist = "choice", values = [120.0, 240.0] }}
{extra}
[ensemble.output]
arrival_horizons = [60.0, 120.0, 240.0]
"""

MAPS = (
    "inundation_probability",
    "arrival_probability",
    "arrival_time_quantile",
    "mean_thickness",
    "max_thickness_quantile",
    "vent_density",
    "failed_member",
    "failure_error",
    "failure_attempts",
)


def write_scenario(folder: Path, *, members=MEMBERS, seed=42, extra="", name="plane_hazard"):
    path = Path(folder) / f"{name}.toml"
    path.write_text(PLANE.format(members=members, seed=seed, extra=extra))
    return path


def assert_same_maps(a: xr.Dataset, b: xr.Dataset):
    for name in MAPS:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    for coord in ("x", "y", "quantile", "horizon"):
        np.testing.assert_array_equal(a[coord].values, b[coord].values)
    for key in ("members_requested", "members_completed", "members_failed"):
        assert int(a.attrs[key]) == int(b.attrs[key]), key


def as_stored(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` as its file holds it: the maps the files keep in single precision as float32."""
    out = ds.copy()
    for name in ds.data_vars:
        if name in SINGLE_PRECISION:
            out[name] = ds[name].astype(np.float32)
    return out


def member_id(scenario) -> int:
    return int(scenario.run.name.rsplit("-", 1)[1])


# Simulators handed to the workers (module level, so that the workers can import them).


def exit_once(scenario, *, member, marker):
    """Kill the worker process the first time member ``member`` runs."""
    if member_id(scenario) == member and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os._exit(1)
    return simulate(scenario)


def interrupt_at(scenario, *, member):
    """Ctrl-C while member ``member`` runs."""
    if member_id(scenario) == member:
        raise KeyboardInterrupt
    return simulate(scenario)


def nan_for(scenario, *, member):
    """A member whose thickness blows up into NaN."""
    ds = simulate(scenario)
    if member_id(scenario) == member:
        ds["max_lava_thickness"][5, 5] = np.nan
    return ds


def slow_logged(scenario, *, folder):
    """Log each member's start, end and worker; the sleep leaves work for joining workers."""
    from distributed import get_worker

    start = time.time()
    time.sleep(1.5)
    ds = simulate(scenario)
    record = {"start": start, "end": time.time(), "worker": get_worker().address}
    Path(folder, f"{member_id(scenario)}.json").write_text(json.dumps(record))
    return ds


def no_lava(scenario):
    """A stand-in for the solver that erupts nothing: for the vent statistics only."""
    shape = tuple(scenario.terrain.shape)
    return xr.Dataset(
        {
            "max_lava_thickness": (("y", "x"), np.zeros(shape)),
            "arrival_time": (("y", "x"), np.full(shape, np.nan)),
        }
    )


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    return write_scenario(tmp_path_factory.mktemp("ensemble"))


@pytest.fixture(scope="module")
def scenario(scenario_file):
    return load_scenario(scenario_file)


@pytest.fixture(scope="module")
def reference(scenario):
    """The uninterrupted serial run every other run must reproduce."""
    return run_ensemble(scenario, workers=1)


# --------------------------------------------------------------------------------------------
# 1. Reproducibility
# --------------------------------------------------------------------------------------------


def test_one_and_two_workers_give_identical_maps(scenario, reference):
    two = run_ensemble(scenario, workers=2)
    assert "Dask, 2 worker(s)" in two.attrs["execution"]
    assert reference.attrs["execution"].startswith("serial")
    assert_same_maps(reference, two)
    assert int(two.attrs["members_completed"]) == MEMBERS
    # the kernels were loaded once per worker process, not once per member
    assert int(two.attrs["member_first_in_process_count"]) <= 2


def test_member_k_is_its_own_child_stream_and_reruns_alone(scenario_file, scenario, tmp_path):
    k = 7
    params = member_parameters(scenario, k)
    child = np.random.SeedSequence(42).spawn(MEMBERS)[k]
    vent_rng = np.random.default_rng(child.spawn(3)[0])
    r, theta = 60.0 * np.sqrt(vent_rng.random()), 2 * np.pi * vent_rng.random()
    np.testing.assert_allclose(params["vent"], [120 + r * np.cos(theta), 200 + r * np.sin(theta)])
    out = tmp_path / "member7.nc"
    result = CliRunner().invoke(
        main, ["run", str(scenario_file), "--member", str(k), "-o", str(out), "-q"]
    )
    assert result.exit_code == 0, result.output
    alone = open_result(out)
    direct = simulate(member_scenario(scenario, k))
    # the file holds the maps in float32 (lavahazard.fields.SINGLE_PRECISION)
    np.testing.assert_array_equal(
        alone["max_lava_thickness"], direct["max_lava_thickness"].astype(np.float32)
    )
    assert alone.attrs["title"].endswith("plane_hazard-member-7")
    assert float(alone["vent_x"][0]) == params["vents.0.x"]


# --------------------------------------------------------------------------------------------
# 2. Statistics
# --------------------------------------------------------------------------------------------


def test_maps_equal_the_statistics_of_the_members_footprints(scenario, reference):
    runs = [simulate(member_scenario(scenario, k)) for k in range(MEMBERS)]
    h = np.array([ds["max_lava_thickness"].values for ds in runs])
    t = np.array([ds["arrival_time"].values for ds in runs])
    threshold = scenario.output.thickness_threshold
    p = np.mean(h >= threshold, axis=0)
    assert 0 < p.max() <= 1 and np.any((p > 0) & (p < 1)), "a trivial ensemble tests nothing"
    np.testing.assert_array_equal(reference["inundation_probability"].values, p)
    for j, horizon in enumerate(reference["horizon"].values):
        np.testing.assert_array_equal(
            reference["arrival_probability"].values[j], np.mean(t <= horizon, axis=0)
        )
    np.testing.assert_allclose(reference["mean_thickness"].values, h.mean(axis=0), atol=1e-9)
    # quantiles: within one histogram bin of the exact ones (the inverse of the empirical
    # distribution function: the value of rank ceil(q n))
    ratio_t = float(reference.attrs["arrival_time_bin_ratio"])
    ratio_h = 10 ** (1 / int(reference.attrs["thickness_bins_per_decade"]))
    arrived = np.isfinite(t)
    n_checked = 0
    for i, q in enumerate(reference["quantile"].values):
        got_t = reference["arrival_time_quantile"].values[i]
        got_h = reference["max_thickness_quantile"].values[i]
        for r, c in zip(*np.nonzero(arrived.any(axis=0)), strict=True):
            exact = np.quantile(t[arrived[:, r, c], r, c], q, method="inverted_cdf")
            if exact >= 1.0:  # above the first bin, [0, 1 s)
                assert exact / ratio_t <= got_t[r, c] <= exact * ratio_t, (q, r, c)
                n_checked += 1
            exact = np.quantile(h[:, r, c], q, method="inverted_cdf")
            if exact >= 0.01:  # thickness_min
                assert exact / ratio_h <= got_h[r, c] <= exact * ratio_h, (q, r, c)
            else:
                assert got_h[r, c] == 0.0
        assert np.all(np.isnan(got_t[~arrived.any(axis=0)]))
        assert np.all(got_h[~arrived.any(axis=0) & (h.max(axis=0) < 0.01)] == 0.0)
    assert n_checked > 100
    # the vents: one per member, at the node nearest the sampled point
    dx = 10.0
    assert np.isclose(reference["vent_density"].values.sum() * dx**2, 1.0)


def test_vent_density_follows_the_requested_circle(tmp_path):
    members = 2000
    sc = load_scenario(write_scenario(tmp_path, members=members, seed=5))
    ds = run_ensemble(sc, workers=1, simulator=no_lava)
    density = ds["vent_density"].values
    dx = 10.0
    counts = np.rint(density * members * dx**2).astype(int)
    assert counts.sum() == members
    # expected count of each node's cell: the share of the disc it covers (fine sub-sampling)
    x, y = np.meshgrid(ds["x"].values, ds["y"].values)
    sub = (np.arange(40) + 0.5) / 40 - 0.5
    sx, sy = np.meshgrid(sub * dx, sub * dx)
    inside = (x[..., None, None] + sx - 120.0) ** 2 + (
        y[..., None, None] + sy - 200.0
    ) ** 2 <= 60.0**2
    expected = members * inside.mean(axis=(-1, -2)) * dx**2 / (np.pi * 60.0**2)
    assert abs(expected.sum() - members) < 0.01 * members
    # pool the cells into 12 rings x sectors of about equal expectation, then chi-square
    angle = np.arctan2(y - 200.0, x - 120.0)
    radius = np.hypot(x - 120.0, y - 200.0)
    group = np.digitize(radius, [25.0, 45.0]) * 4 + np.digitize(angle, [-np.pi / 2, 0, np.pi / 2])
    keep = expected > 0
    assert counts[~keep].sum() == 0, "a vent outside the disc"
    f_obs = np.bincount(group[keep], weights=counts[keep], minlength=12)
    f_exp = np.bincount(group[keep], weights=expected[keep], minlength=12)
    f_exp *= f_obs.sum() / f_exp.sum()
    assert f_exp.min() > 50
    assert stats.chisquare(f_obs, f_exp).pvalue > 0.001


# --------------------------------------------------------------------------------------------
# 3. Nothing lost: failures, dead workers, interruptions
# --------------------------------------------------------------------------------------------


def test_a_failing_member_is_retried_then_recorded(tmp_path):
    extra = '"numerics.min_dt" = { dist = "choice", values = [1.0e-6, 30.0], weights = [0.6, 0.4] }'
    sc = load_scenario(write_scenario(tmp_path, members=8, extra=extra))
    doomed = [k for k in range(8) if member_parameters(sc, k)["numerics.min_dt"] == 30.0]
    assert 0 < len(doomed) < 8
    ds = run_ensemble(sc, workers=1)
    assert ds["failed_member"].values.tolist() == doomed
    assert int(ds.attrs["members_failed"]) == len(doomed)
    assert int(ds.attrs["members_completed"]) == 8 - len(doomed)
    assert int(ds.attrs["member_retries"]) == len(doomed)
    assert (ds["failure_attempts"].values == 2).all()
    table = zip(ds["failure_error"].values, ds["failure_parameters"].values, strict=True)
    for error, params in table:
        assert error.startswith("SolverError: time step collapsed")
        assert json.loads(str(params))["numerics.min_dt"] == 30.0
    # the maps count the completed members only: a failure is never taken for "no lava"
    counts = ds["inundation_probability"].values * (8 - len(doomed))
    np.testing.assert_allclose(counts, np.rint(counts), atol=1e-9)
    assert counts.max() > 0
    assert np.isclose(ds["vent_density"].values.sum() * 10.0**2, 1.0)


def test_a_member_that_turns_nan_is_a_failure(scenario):
    ds = run_ensemble(
        scenario, members=3, workers=1, simulator=functools.partial(nan_for, member=1)
    )
    assert ds["failed_member"].values.tolist() == [1]
    assert "not finite" in str(ds["failure_error"].values[0])
    assert int(ds.attrs["members_completed"]) == 2


def test_a_worker_that_dies_is_replaced_and_its_member_rerun(scenario, reference, tmp_path):
    from distributed import Client, LocalCluster

    marker = tmp_path / "died"
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        ds = run_ensemble(
            scenario, client=client, simulator=functools.partial(exit_once, member=3, marker=marker)
        )
        assert client.status == "running"
    assert marker.exists(), "the worker was not killed"
    assert int(ds.attrs["members_failed"]) == 0
    assert_same_maps(reference, ds)


def test_workers_joining_a_running_ensemble_get_members(scenario, reference, tmp_path):
    """dask-jobqueue and adaptive clusters add workers during a run: they must get members."""
    import threading

    from distributed import LocalCluster

    log = tmp_path / "members"
    log.mkdir()
    scheduler_file = tmp_path / "scheduler.json"
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
        scheduler_kwargs={"scheduler_file": str(scheduler_file)},
    ) as cluster:  # fmt: skip

        def grow():  # once the one worker has finished a member, the cluster grows to three
            while not any(log.iterdir()):
                time.sleep(0.05)
            cluster.scale(3)

        threading.Thread(target=grow, daemon=True).start()
        ds = run_ensemble(
            scenario,
            scheduler_file=scheduler_file,
            simulator=functools.partial(slow_logged, folder=str(log)),
        )
    records = [json.loads(p.read_text()) for p in log.iterdir()]
    assert len(records) == MEMBERS
    assert len({r["worker"] for r in records}) == 3, "a worker that joined got no member"
    # the queue followed the cluster: at some moment three members ran at once (a queue
    # sized for the one worker at the start holds two)
    events = sorted([(r["start"], 1) for r in records] + [(r["end"], -1) for r in records])
    running = np.cumsum([step for _, step in events])
    assert running.max() == 3
    assert_same_maps(reference, ds)


def test_an_interrupted_run_resumes_to_the_same_maps(scenario, reference, tmp_path):
    ckpt = tmp_path / "hazard.checkpoint.npz"
    with pytest.raises(KeyboardInterrupt):
        run_ensemble(
            scenario,
            workers=1,
            checkpoint=ckpt,
            checkpoint_every=4,
            simulator=functools.partial(interrupt_at, member=6),
        )
    assert read_checkpoint(ckpt).done == set(range(6))  # saved on the way out, not only every 4
    ds = run_ensemble(scenario, workers=1, checkpoint=ckpt, resume=True)
    assert_same_maps(reference, ds)
    assert int(ds.attrs["sessions"]) == 2
    # another ensemble's checkpoint is refused, not mixed in
    other = load_scenario(write_scenario(tmp_path, seed=43, name="other"))
    with pytest.raises(OutputError, match="belongs to another ensemble"):
        run_ensemble(other, workers=1, checkpoint=ckpt, resume=True)


def test_a_killed_process_resumes_from_its_last_checkpoint(scenario_file, reference, tmp_path):
    out = tmp_path / "hazard.nc"
    ckpt = tmp_path / "hazard.nc.checkpoint.npz"
    args = [str(scenario_file), "-o", str(out), "--workers", "1", "--checkpoint-every", "2"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "lavahazard.cli", "ensemble", *args, "-q"],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 60
        while not ckpt.exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no checkpoint after 60 s"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()
    done = read_checkpoint(ckpt).done
    assert 2 <= len(done) < MEMBERS and not out.exists()
    result = CliRunner().invoke(main, ["ensemble", *args, "--resume"])
    assert result.exit_code == 0, result.output
    assert "resuming from" in result.output
    assert not ckpt.exists(), "the checkpoint is removed once the maps are written"
    assert_same_maps(as_stored(reference), open_result(out))


# --------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------


def test_ensemble_command_errors_are_one_line(scenario_file, tmp_path):
    runner = CliRunner()
    result = runner.invoke(main, ["ensemble", "--help"])
    assert result.exit_code == 0 and "--resume" in result.output and "--scheduler" in result.output
    result = runner.invoke(
        main, ["ensemble", str(scenario_file), "--workers", "2", "--scheduler", "tcp://x:1"]
    )
    assert result.exit_code == EXIT_USER_ERROR and "not several" in result.output
    result = runner.invoke(
        main, ["ensemble", str(scenario_file), "--scheduler-file", str(tmp_path / "none.json")]
    )
    assert result.exit_code == EXIT_USER_ERROR
    assert f"error: Dask scheduler file {tmp_path / 'none.json'} does not exist" in result.stderr
    plain = ROOT / "scenarios" / "inclined_plane.toml"
    result = runner.invoke(main, ["ensemble", str(plain), "-o", str(tmp_path / "x.nc")])
    assert result.exit_code == EXIT_USER_ERROR
    assert "no [ensemble] table" in result.stderr and "Traceback" not in result.output
    typo = '"lava.viscosty" = { dist = "uniform", low = 1, high = 2 }'
    bad = write_scenario(tmp_path, extra=typo)
    result = runner.invoke(main, ["ensemble", str(bad), "-o", str(tmp_path / "x.nc")])
    assert result.exit_code == EXIT_USER_ERROR
    assert "did you mean 'viscosity'?" in result.stderr
