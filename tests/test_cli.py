"""Tests of the ``lavahazard`` command line (click's CliRunner, and real subprocesses)."""

import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from lavahazard.cli import EXIT_INTERRUPTED, EXIT_USER_ERROR, main
from lavahazard.io import open_result
from lavahazard.scenario import schema_markdown

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
HUPPERT = SCENARIOS / "huppert_constant_volume.toml"
LAVAHAZARD = [sys.executable, "-m", "lavahazard.cli"]


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def assert_user_error(result, *needles):
    assert result.exit_code == EXIT_USER_ERROR, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in result.stderr, result.stderr


# --------------------------------------------------------------------------------------
# Help and import cost
# --------------------------------------------------------------------------------------


def test_help_lists_the_commands():
    result = invoke("--help")
    assert result.exit_code == 0
    for command in ("run", "compare", "render", "scenario"):
        assert command in result.output
    assert invoke("scenario", "--help").exit_code == 0
    assert invoke("--version").output.startswith("lavahazard, version ")


def test_cli_module_adds_no_heavy_import():
    # The commands import what they need when they run; the CLI module itself adds only
    # click to what `import lavahazard` already loads.
    code = (
        "import sys, lavahazard; before = set(sys.modules); import lavahazard.cli; "
        "print(sorted(m for m in set(sys.modules) - before "
        "if m.split('.')[0] in ('pyvista', 'vtk', 'vtkmodules', 'netCDF4', 'shapely', "
        "'shapefile', 'xarray', 'numba', 'landlab', 'matplotlib', 'tqdm')), "
        "'pyvista' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "[] False"


def test_help_is_fast():
    start = time.perf_counter()
    subprocess.run([*LAVAHAZARD, "--help"], capture_output=True, check=True, cwd=ROOT)
    assert time.perf_counter() - start < 15.0


# --------------------------------------------------------------------------------------
# scenario check / reference
# --------------------------------------------------------------------------------------


def test_scenario_check_prints_a_summary():
    result = invoke("scenario", "check", HUPPERT)
    assert result.exit_code == 0, result.output
    assert "scenario 'huppert_constant_volume'" in result.stdout
    assert "cylinder at (200, 200) m, radius 50 m, 5 m thick" in result.stdout
    assert result.stdout.rstrip().endswith(f"{HUPPERT}: OK")


def test_scenario_reference_is_the_schema_table():
    result = invoke("scenario", "reference")
    assert result.exit_code == 0
    assert result.stdout == schema_markdown()


def full_toml(*args):
    result = invoke("scenario", "check", "--full", *args)
    assert result.exit_code == 0, result.output
    body = result.stdout.split("\n\n", 1)[1].rsplit("\n", 2)[0]
    return tomllib.loads(body)


def test_set_parses_numbers_strings_lists_and_booleans():
    data = full_toml(
        HUPPERT,
        "--set",
        "lava.viscosity=2.5e4",
        "--set",
        "run.seed=3",
        "--set",
        "run.output_times=[60, 120.5]",
        "--set",
        "run.name=test run",
        "--set",
        "terrain.crs=EPSG:32740",
        "--set",
        "numerics.integrator=heun",
        "--set",
        "numerics.well_balanced=false",
        "--set",
        'physics.effects=["viscous"]',
    )
    assert data["lava"]["viscosity"] == 2.5e4
    assert data["run"]["seed"] == 3
    assert data["run"]["output_times"] == [60.0, 120.5]
    assert data["run"]["name"] == "test run"
    assert data["terrain"]["crs"] == "EPSG:32740"
    assert data["numerics"]["integrator"] == "heun"
    assert data["numerics"]["well_balanced"] is False
    assert data["physics"]["effects"] == ["viscous"]
    # untouched values keep the file's
    assert data["initial"]["radius"] == 50.0 and data["lava"]["density"] == 2500.0


def test_set_vents():
    flux = SCENARIOS / "huppert_constant_flux.toml"
    data = full_toml(
        flux,
        "--set",
        "vents.radius=8",
        "--set",
        "vents.1.x=100",
        "--set",
        "vents.1.y=100",
        "--set",
        "vents.1.effusion_rate=2",
    )
    assert [v["radius"] for v in data["vents"]] == [8.0, 5.0]
    assert data["vents"][1] == {"x": 100.0, "y": 100.0, "radius": 5.0, "effusion_rate": 2.0}


# --------------------------------------------------------------------------------------
# User errors: exit 2, one message naming the key, no traceback
# --------------------------------------------------------------------------------------


def test_misspelt_key_in_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(HUPPERT.read_text().replace("viscosity = 1.0e4", "viscosty = 1.0e4"))
    for command in (["scenario", "check", bad], ["run", bad, "-o", tmp_path / "o.nc"]):
        result = invoke(*command)
        assert_user_error(
            result, f"error: {bad}: [lava] viscosty: unknown key; did you mean 'viscosity'?"
        )
    assert not (tmp_path / "o.nc").exists()


def test_negative_viscosity_names_the_range(tmp_path):
    result = invoke("run", HUPPERT, "-o", tmp_path / "o.nc", "--set", "lava.viscosity=-5.0")
    assert_user_error(
        result,
        f"{HUPPERT}: [lava] viscosity = -5.0 is out of range: must be in [0.001, 1e+15] Pa s",
    )
    assert result.stdout == ""  # nothing started


def test_unknown_effect_lists_the_known(tmp_path):
    result = invoke("scenario", "check", HUPPERT, "--set", 'physics.effects=["thermal"]')
    assert_user_error(
        result, '[physics] effects[0] = "thermal": must be one of', "'viscous'", "'cooling'"
    )


def test_malformed_set(tmp_path):
    assert_user_error(
        invoke("scenario", "check", HUPPERT, "--set", "lava.viscosity"),
        "expected section.key=value",
    )


def test_missing_scenario_file(tmp_path):
    assert_user_error(
        invoke("scenario", "check", tmp_path / "nope.toml"), "scenario file not found"
    )


def test_unwritable_output_is_reported_before_running(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    result = invoke("run", HUPPERT, "-o", blocker / "out.nc")
    assert_user_error(result, f"{blocker}", "not a directory")
    assert result.stdout == ""  # the simulation never started
    result = invoke("run", HUPPERT, "-o", tmp_path / "out.nc", "--render", blocker / "x.png")
    assert_user_error(result, "not a directory")
    assert not (tmp_path / "out.nc").exists()


def test_render_and_compare_errors(tmp_path):
    assert_user_error(
        invoke("render", tmp_path / "nope.nc", "-o", tmp_path / "x.png"), "cannot read result"
    )
    assert_user_error(
        invoke("compare", tmp_path / "nope.nc", "--observed", tmp_path / "o.shp"),
        "cannot read result",
    )


# --------------------------------------------------------------------------------------
# Runs end to end (needs lavahazard.simulation)
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def huppert_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "huppert.nc"
    result = invoke(
        "run", HUPPERT, "-o", out, "--set", "run.duration=60", "--set", "run.output_times=[60.0]"
    )
    return result, out


def test_run_end_to_end(huppert_run):
    result, out = huppert_run
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].startswith("lavahazard ") and "60 s of simulated time" in lines[0]
    assert f"wrote {out}" in result.stdout
    assert "time steps in" in result.stdout and "particle-steps" in result.stdout
    assert "volume: emitted" in result.stdout and "relative error" in result.stdout
    ds = open_result(out)
    assert {"max_lava_thickness", "arrival_time", "lava_thickness_snapshots"} <= set(ds)
    assert ds["lava_thickness_snapshots"].sizes["time"] == 1
    volume = math.pi * 50.0**2 * 5.0
    assert ds.attrs["emitted_volume_m3"] == pytest.approx(volume, rel=1e-9)
    assert ds.attrs["active_volume_m3"] + ds.attrs["outflow_volume_m3"] == pytest.approx(
        ds.attrs["emitted_volume_m3"], rel=1e-9
    )
    thick = ds["max_lava_thickness"]
    cell = float(thick["x"][1] - thick["x"][0]) ** 2
    # the lava spread out: it covers more than the initial 50 m disc ...
    assert np.count_nonzero(thick.values > 0.1) * cell > math.pi * 50.0**2
    # ... and stays far from the 200 m edges after one minute
    assert (
        np.nanmax(
            np.where(
                thick.values > 0.1,
                np.hypot(*np.meshgrid(thick["x"] - 200.0, thick["y"] - 200.0)),
                0.0,
            )
        )
        < 150.0
    )
    assert [name for name in os.listdir(out.parent) if name != out.name] == []


def test_run_quiet_and_default_output_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = invoke(
        "run", HUPPERT, "--quiet", "--set", "run.duration=1", "--set", "run.output_times="
    )
    assert result.exit_code == 0, result.output
    assert result.stdout == ""
    out = tmp_path / "lavahazard_output" / "huppert_constant_volume.nc"
    assert open_result(out).attrs["emitted_volume_m3"] > 0


def test_render_command(huppert_run, tmp_path):
    _, out = huppert_run
    png = tmp_path / "max.png"
    result = invoke("render", out, "--var", "max_lava_thickness", "-o", png)
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    snap = tmp_path / "snap.png"
    result = invoke("render", out, "--var", "lava_thickness_snapshots", "--time", 60, "-o", snap)
    assert result.exit_code == 0, result.output
    assert snap.is_file()
    result = invoke("render", out, "--var", "max_thickness", "-o", png)
    assert result.exit_code == EXIT_USER_ERROR
    assert "did you mean 'max_lava_thickness'?" in result.output


def test_compare_command(huppert_run, tmp_path):
    _, out = huppert_run
    ring = [
        [200.0 + 60.0 * math.cos(a), 200.0 + 60.0 * math.sin(a)]
        for a in np.linspace(0.0, 2.0 * math.pi, 65)
    ]
    outline = tmp_path / "outline.geojson"
    outline.write_text(
        json.dumps(
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {},
                        "geometry": {"type": "Polygon", "coordinates": [ring]},
                    }
                ],
            }
        )
    )
    result = invoke("compare", out, "--observed", outline, "--threshold", 0.1)
    assert result.exit_code == 0, result.output
    assert "Jaccard index" in result.stdout
    jaccard = float(result.stdout.split("Jaccard index")[1].split()[0])
    assert 0.3 < jaccard <= 1.0


def test_ctrl_c_exits_130_and_writes_nothing(tmp_path):
    out = tmp_path / "flux.nc"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [*LAVAHAZARD, "run", str(SCENARIOS / "huppert_constant_flux.toml"), "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env=env,
    )
    try:
        header = proc.stdout.readline()  # printed once the scenario and the paths are checked
        assert header.startswith("lavahazard "), header
        time.sleep(3.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == EXIT_INTERRUPTED, (stdout, stderr)
    assert stderr.rstrip().splitlines()[-1] == (
        f"interrupted: no output written ({out} left as it was)"
    )
    assert "Traceback" not in stderr
    assert os.listdir(tmp_path) == []


def test_run_summary_counts_the_solidified_lava():
    """The closing budget names the lava frozen into the terrain and reports the run's own error."""
    import xarray as xr

    from lavahazard.cli import _run_summary

    attrs = {
        "n_steps": 10, "wall_time_s": 1.0, "particle_steps": 100.0,
        "emitted_volume_m3": 1000.0, "active_volume_m3": 100.0, "outflow_volume_m3": 0.0,
        "solidified_volume_m3": 900.0, "volume_error": 2e-16,
    }  # fmt: skip
    text = _run_summary(xr.Dataset(attrs=attrs), ["out.nc"])
    assert "solidified 900 m3" in text
    assert "relative error 2e-16" in text


# --------------------------------------------------------------------------------------
# Scripts and batch jobs: -q/-v, one error style, extras, JSON, export, progress in logs
# --------------------------------------------------------------------------------------


def leaf_commands(group, path=()):
    import click

    for name, command in group.commands.items():
        if isinstance(command, click.Group):
            yield from leaf_commands(command, (*path, name))
        else:
            yield (*path, name), command


def test_every_command_takes_quiet_and_verbose():
    commands = dict(leaf_commands(main))
    assert {
        ("run",),
        ("compare",),
        ("export",),
        ("scenario", "check"),
        ("bench", "accuracy"),
    } <= set(commands)
    for path, command in commands.items():
        opts = {o for p in command.params for o in p.opts}
        assert {"-q", "--quiet", "-v", "--verbose"} <= opts, path
    result = invoke("scenario", "check", HUPPERT, "-q")
    assert result.exit_code == 0 and result.stdout == ""
    verbose = invoke("scenario", "check", HUPPERT, "-v")
    assert verbose.exit_code == 0 and "[numerics]" in verbose.stdout  # the whole TOML
    assert_user_error(
        invoke("scenario", "check", HUPPERT, "-q", "-v"), "error: give -q/--quiet or -v/--verbose"
    )


@pytest.mark.parametrize(
    "args, needle",
    [
        (("run", "--bogus"), "error: No such option '--bogus'"),
        (("export",), "error: Missing argument 'RESULT.nc'"),
        (("ensemble", "x.toml", "--workers", "0"), "error: Invalid value for '--workers'"),
    ],
)
def test_click_errors_are_one_line_in_the_one_style(args, needle):
    result = invoke(*args)
    assert_user_error(result, needle)
    assert "Error:" not in result.stderr and "Usage:" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def fit_outline(tmp_path):
    ring = [
        [200.0 + 60.0 * math.cos(a), 200.0 + 60.0 * math.sin(a)]
        for a in np.linspace(0.0, 2.0 * math.pi, 65)
    ]
    outline = tmp_path / "outline.geojson"
    outline.write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))
    return outline


def test_compare_json_is_the_scores_as_one_object(huppert_run, tmp_path):
    from lavahazard.compare import footprint_fit

    _, out = huppert_run
    outline = fit_outline(tmp_path)
    result = invoke("compare", out, "--observed", outline, "--json")
    assert result.exit_code == 0, result.output
    scores = json.loads(result.stdout)
    assert scores == footprint_fit(open_result(out), outline).to_dict()
    assert 0.3 < scores["jaccard"] <= 1.0


def test_missing_extra_is_one_line_naming_it(huppert_run, tmp_path, monkeypatch):
    _, out = huppert_run
    monkeypatch.setitem(sys.modules, "pyogrio", None)  # as without the geo extra
    result = invoke("compare", out, "--observed", fit_outline(tmp_path))
    assert_user_error(result, "needs pyogrio", "pip install '.[geo]'")
    assert len(result.stderr.strip().splitlines()) == 1
    monkeypatch.setitem(sys.modules, "rasterio", None)
    result = invoke("export", out, "-o", tmp_path / "m.tif")
    assert_user_error(result, "needs rasterio", "pip install '.[geo]'")
    assert not (tmp_path / "m.tif").exists()


def test_export_command_writes_a_north_up_geotiff(huppert_run, tmp_path):
    rasterio = pytest.importorskip("rasterio")
    _, out = huppert_run
    tif = tmp_path / "max.tif"
    result = invoke("export", out, "--var", "max_lava_thickness", "-o", tif)
    assert result.exit_code == 0, result.output
    assert result.stdout == f"wrote {tif}\n"
    ds = open_result(out)
    with rasterio.open(tif) as src:
        band = src.read(1, masked=True)
        assert src.transform.e < 0 and src.xy(0, 0) == pytest.approx(
            (float(ds.x[0]), float(ds.y[-1]))
        )
    expected = np.ma.masked_invalid(ds["max_lava_thickness"].values[::-1].astype(np.float32))
    np.testing.assert_array_equal(band.filled(-1), expected.filled(-1))
    quiet = invoke(
        "export",
        out,
        "--var",
        "lava_thickness_snapshots",
        "--time",
        60,
        "-o",
        tmp_path / "s.asc",
        "-q",
    )
    assert quiet.exit_code == 0 and quiet.stdout == ""
    assert_user_error(invoke("export", out, "--at", "quantile", "-o", tif), "NAME=VALUE")


def run_logged(tmp_path, *extra):
    """``lavahazard run`` with stderr going to a pipe, as in a batch job's log."""
    proc = subprocess.run(
        [*LAVAHAZARD, "run", str(HUPPERT), "-o", str(tmp_path / "h.nc"), "--set",
         "run.duration=20", "--set", "run.output_times=[]", *extra],
        capture_output=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return proc.stderr.decode()  # bytes: text mode would turn a bar's \r into \n


def test_progress_in_a_log_is_plain_lines_and_the_bar_on_request(tmp_path):
    log = run_logged(tmp_path)
    assert "\r" not in log
    assert "huppert_constant_volume: 20/20 s (100%)" in log.splitlines()[-1]
    assert "\r" in run_logged(tmp_path, "--progress")
    assert run_logged(tmp_path, "-q") == ""


def test_run_summary_says_when_the_maps_lose_lava():
    """The closing lines give the maps' own budget at the end and whether it kept its tolerance."""
    import xarray as xr

    from lavahazard.cli import _run_summary

    attrs = {
        "n_steps": 10, "wall_time_s": 1.0, "particle_steps": 100.0,
        "emitted_volume_m3": 1000.0, "active_volume_m3": 1000.0, "outflow_volume_m3": 0.0,
        "volume_error": 0.0, "final_raster_volume_error": -0.012,
        "max_raster_volume_error_ratio": 3.0,
    }  # fmt: skip
    text = _run_summary(xr.Dataset(attrs=attrs), ["out.nc"])
    assert "emitted x (1 -0.012) at the end, beyond its tolerance (3 times)" in text
    attrs["max_raster_volume_error_ratio"] = 0.5
    assert "within its tolerance" in _run_summary(xr.Dataset(attrs=attrs), ["out.nc"])
