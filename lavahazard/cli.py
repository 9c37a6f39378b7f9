"""The ``lavahazard`` command line: run a scenario, compare a result, render a map.

Every error a user can cause (a bad scenario value, an unwritable output, a missing file)
is printed as one message on stderr, without a traceback, and the command exits with
status 2; Ctrl-C stops a run with status 130 and leaves no half-written file. Heavy
modules (xarray, numba, pyvista) are imported inside the commands, so that
``lavahazard --help`` answers at once.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import warnings
from pathlib import Path

import click

from ._version import __version__
from .errors import LavaHazardError, LavaHazardWarning, SolverError

__all__ = ["main"]

#: Exit status for errors the user can fix (click uses it for usage errors too).
EXIT_USER_ERROR = 2
#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130
#: Folder of ``lavahazard run`` outputs when ``-o`` is not given.
DEFAULT_OUTPUT_DIR = Path("lavahazard_output")

_SET_HELP = (
    "Override a scenario value, e.g. --set lava.viscosity=1e5, "
    "--set run.output_times=[600,1800], --set vents.0.x=1200 (vents numbered from 0; "
    "vents.KEY sets every vent). Repeat for several."
)


class _Interrupted(Exception):
    """Ctrl-C, with the line that says what was and was not written."""


def _is_interrupt(exc: BaseException) -> bool:
    """Tell whether an exception is, or was caused by, Ctrl-C.

    A KeyboardInterrupt that lands while Numba code calls back into Python (to unpickle a
    constant, say) surfaces as a ``SystemError`` whose cause is the KeyboardInterrupt.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _user_errors(command):
    """Turn LavaHazardError into a one-line message and exit status 2; Ctrl-C into 130."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        shown = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, LavaHazardWarning):
                click.echo(f"warning: {message}", err=True)
            else:
                shown(message, category, filename, lineno, file, line)

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("always", LavaHazardWarning)  # shown, never raised
                warnings.showwarning = show
                return command(*args, **kwargs)
        except LavaHazardError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(EXIT_USER_ERROR)
        except _Interrupted as exc:
            click.echo(f"\ninterrupted: {exc}", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except (KeyboardInterrupt, SystemError) as exc:
            if not _is_interrupt(exc):
                raise
            click.echo("\ninterrupted", err=True)
            sys.exit(EXIT_INTERRUPTED)

    return wrapper


def _load_scenario(path: Path | None, overrides: tuple[str, ...]):
    from .scenario import Scenario

    if path is None:
        return Scenario.default().with_overrides(overrides)
    return Scenario.from_toml(path, overrides)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="lavahazard")
def main():
    """Lava-flow hazard simulation: SPH shallow-water lava on real or synthetic terrain.

    \b
    Quickstart:
      lavahazard run -o out.nc                     # the built-in stratovolcano scenario
      lavahazard run scenarios/inclined_plane.toml -o plane.nc --render plane.png
      lavahazard scenario check my_volcano.toml    # validate a scenario, run nothing
      lavahazard scenario reference                # every scenario key, unit and range
    """  # noqa: D301 -- a plain string: click's no-rewrap marker is the real \b character


# --------------------------------------------------------------------------------------------
# run
# --------------------------------------------------------------------------------------------


@main.command()
@click.argument(
    "scenario_file", metavar="[SCENARIO.toml]", required=False, type=click.Path(path_type=Path)
)
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path),
    metavar="OUT.nc",
    help="NetCDF file to write [default: lavahazard_output/<run name>.nc].",
)
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE", help=_SET_HELP)
@click.option(
    "--render",
    "render_path",
    type=click.Path(path_type=Path),
    metavar="IMAGE.png",
    help="Also draw the maximum lava thickness on the terrain, as PNG.",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no summary.")
@click.option(
    "--member",
    type=click.IntRange(min=0),
    metavar="K",
    help="Run member K (from 0) of the scenario's [ensemble] alone, as the ensemble runs it.",
)
@_user_errors
def run(scenario_file, output, overrides, render_path, quiet, member):
    """Simulate a scenario and write the hazard maps to NetCDF.

    Without SCENARIO.toml, runs the built-in synthetic stratovolcano. The scenario and the
    output paths are checked before the simulation starts.
    """
    from . import io

    if member is None:
        scenario = _load_scenario(scenario_file, overrides)
    elif scenario_file is None:
        raise click.UsageError("--member needs a SCENARIO.toml with an [ensemble] table")
    else:
        from .ensemble import load_scenario, member_scenario

        scenario = member_scenario(load_scenario(scenario_file, overrides), member)
    if output is None:
        output = DEFAULT_OUTPUT_DIR / f"{scenario.run.name}.nc"
    out = io.check_output_path(output)
    picture = None
    if render_path is not None:
        picture = io.check_output_path(render_path)
        if picture == out:
            raise click.BadParameter(
                "the picture cannot overwrite the NetCDF output", param_hint="--render"
            )

    from .simulation import simulate

    if not quiet:
        click.echo(
            f"lavahazard {__version__}: {scenario.run.name!r} from {scenario.source}, "
            f"{scenario.run.duration:g} s of simulated time -> {out}"
        )
    written = []
    try:
        try:
            ds = simulate(scenario, progress=not quiet)
        except SolverError as exc:
            # the solver knows the time and the particle, not the file: say which run failed
            where = scenario.path if scenario.path is not None else scenario.source
            raise SolverError(f"{where}: {exc}") from None
        io.write_netcdf(ds, out)
        written.append(out)
        if picture is not None:
            from .render import hazard_map

            hazard_map(ds, "max_lava_thickness", path=picture)
            written.append(picture)
    except (KeyboardInterrupt, SystemError) as exc:
        if not _is_interrupt(exc):
            raise
        if written:
            raise _Interrupted(f"{out} was written; the picture {picture} was not") from None
        raise _Interrupted(f"no output written ({out} left as it was)") from None
    if not quiet:
        click.echo(_run_summary(ds, written))


def _run_summary(ds, written) -> str:
    """Write the closing lines of ``lavahazard run``: work done and the volume budget."""
    a = ds.attrs
    steps, wall, work = int(a["n_steps"]), float(a["wall_time_s"]), float(a["particle_steps"])
    emitted, active = float(a["emitted_volume_m3"]), float(a["active_volume_m3"])
    outflow = float(a["outflow_volume_m3"])
    solidified = float(a.get("solidified_volume_m3", 0.0))
    rate = f" ({work / wall:.3g} per second)" if wall > 0 else ""
    error = float(a["volume_error"])
    frozen = f" + solidified {solidified:.6g} m3" if solidified > 0.0 else ""
    lines = [
        f"wrote {', '.join(str(p) for p in written)}",
        f"  {steps} time steps in {wall:.3g} s of wall time; {work:.4g} particle-steps{rate}",
        f"  volume: emitted {emitted:.6g} m3 = active {active:.6g} m3 + outflow "
        f"{outflow:.6g} m3{frozen} (relative error {error:.2g})",
    ]
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# compare, render
# --------------------------------------------------------------------------------------------


@main.command()
@click.argument("result", metavar="RESULT.nc", type=click.Path(path_type=Path))
@click.option(
    "--observed",
    required=True,
    type=click.Path(path_type=Path),
    metavar="OUTLINE",
    help="The mapped flow: a .shp or .geojson outline, or an .asc / .nc mask.",
)
@click.option(
    "--threshold",
    type=float,
    default=0.1,
    show_default=True,
    help="Thickness (m) above which a simulated node counts as covered by lava.",
)
@_user_errors
def compare(result, observed, threshold):
    """Score a simulated footprint against a mapped lava flow (Jaccard index, hit rate)."""
    from .compare import footprint_fit
    from .io import open_result

    ds = open_result(result)
    click.echo(str(footprint_fit(ds, observed, threshold=threshold)))


@main.command()
@click.argument("result", metavar="FILE.nc", type=click.Path(path_type=Path))
@click.option(
    "--var",
    "variable",
    default="max_lava_thickness",
    show_default=True,
    metavar="NAME",
    help="Variable to draw (e.g. arrival_time).",
)
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    metavar="IMAGE.png",
    help="PNG file to write.",
)
@click.option(
    "--time",
    "time",
    type=float,
    default=None,
    metavar="T",
    help="For snapshot variables: time after onset (s); the nearest is drawn.",
)
@_user_errors
def render(result, variable, output, time):
    """Draw a result variable on the 3-D terrain, as a PNG picture."""
    from .io import check_output_path, open_result

    out = check_output_path(output)
    ds = open_result(result)
    if variable not in ds.data_vars:
        import difflib

        close = difflib.get_close_matches(variable, list(ds.data_vars), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise click.BadParameter(
            f"{result} has no variable {variable!r}{hint} (it has: {', '.join(ds.data_vars)})",
            param_hint="--var",
        )
    from .render import hazard_map

    hazard_map(ds, variable, path=out, time=time)
    click.echo(f"wrote {out}")


# --------------------------------------------------------------------------------------------
# ensemble
# --------------------------------------------------------------------------------------------


@main.command()
@click.argument("scenario_file", metavar="SCENARIO.toml", type=click.Path(path_type=Path))
@click.option(
    "-o",
    "--output",
    type=click.Path(path_type=Path),
    metavar="HAZARD.nc",
    help="NetCDF file of the hazard maps [default: lavahazard_output/<run name>.nc].",
)
@click.option(
    "--members", type=click.IntRange(min=1), metavar="N", help="Replace [ensemble] members."
)
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    metavar="W",
    help="Worker processes of a local Dask cluster; 1 runs the members here, one after the "
    "other [default: one per CPU core].",
)
@click.option(
    "--scheduler", metavar="ADDRESS", help="Use a running Dask cluster, e.g. tcp://host:8786."
)
@click.option("--resume", is_flag=True, help="Continue from the checkpoint of a stopped run.")
@click.option(
    "--checkpoint",
    "checkpoint_path",
    type=click.Path(path_type=Path),
    metavar="FILE.npz",
    help="Checkpoint file [default: HAZARD.nc.checkpoint.npz next to the output].",
)
@click.option(
    "--checkpoint-every",
    type=click.IntRange(min=1),
    default=10,
    show_default=True,
    metavar="N",
    help="Write the checkpoint every N finished members.",
)
@click.option(
    "--keep-checkpoint",
    is_flag=True,
    help="Keep the checkpoint once the maps are written (--resume --members N extends it).",
)
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE", help=_SET_HELP)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no summary.")
@_user_errors
def ensemble(
    scenario_file, output, members, workers, scheduler, resume, checkpoint_path,
    checkpoint_every, keep_checkpoint, overrides, quiet,
):  # fmt: skip
    """Run a Monte Carlo ensemble of eruptions and write its hazard maps to NetCDF.

    Each member draws its vent and sampled values from its own child of the [ensemble]
    seed, so the maps do not depend on the number of workers, and `lavahazard run
    SCENARIO.toml --member K` reruns member K alone. Ctrl-C or a crash keeps the finished
    members in the checkpoint; --resume continues from there.
    """
    from . import io
    from .ensemble import load_scenario, run_ensemble

    if workers is not None and scheduler is not None:
        raise click.UsageError("give --workers or --scheduler, not both")
    scenario = load_scenario(scenario_file, overrides)
    if output is None:
        output = DEFAULT_OUTPUT_DIR / f"{scenario.run.name}.nc"
    out = io.check_output_path(output)
    ckpt = io.check_output_path(checkpoint_path or out.with_name(out.name + ".checkpoint.npz"))
    if ckpt == out:
        raise click.BadParameter("the checkpoint cannot be the output", param_hint="--checkpoint")
    if not quiet:
        if scheduler:
            where = f"the Dask scheduler {scheduler}"
        elif workers == 1:
            where = "this process"
        else:
            where = f"{workers or 'one per CPU core'} worker(s)"
        start = "resuming from " if resume and ckpt.exists() else "checkpoint "
        click.echo(
            f"lavahazard {__version__}: ensemble {scenario.run.name!r} from {scenario.source} "
            f"on {where} -> {out} ({start}{ckpt})"
        )
    try:
        ds = run_ensemble(
            scenario, members=members, workers=workers, scheduler=scheduler, checkpoint=ckpt,
            resume=resume, checkpoint_every=checkpoint_every, progress=not quiet,
        )  # fmt: skip
        io.write_netcdf(ds, out)
    except (KeyboardInterrupt, SystemError) as exc:
        if not _is_interrupt(exc):
            raise
        raise _Interrupted(
            f"no maps written ({out} left as it was); the finished members are kept in {ckpt}: "
            "add --resume to continue"
        ) from None
    if not keep_checkpoint:
        ckpt.unlink(missing_ok=True)
    if not quiet:
        a = ds.attrs
        click.echo(
            f"wrote {out}\n  {a['members_completed']} of {a['members_requested']} members "
            f"completed, {a['members_failed']} failed (see failure_error in the file); "
            f"{a['wall_time_s']:.3g} s of wall time for {a['member_compute_time_s']:.3g} s of "
            f"member compute; a member took {a['member_later_in_process_mean_s']:.3g} s "
            f"({a['member_first_in_process_mean_s']:.3g} s the first on each worker)"
        )


# --------------------------------------------------------------------------------------------
# scenario check / reference
# --------------------------------------------------------------------------------------------


@main.group()
def scenario():
    """Check scenario files and list the keys they can hold."""


@scenario.command("check")
@click.argument("scenario_file", metavar="SCENARIO.toml", type=click.Path(path_type=Path))
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE", help=_SET_HELP)
@click.option(
    "--full", is_flag=True, help="Also print the whole scenario as TOML, every default filled in."
)
@_user_errors
def check(scenario_file, overrides, full):
    """Validate a scenario (nothing runs) and say what it would do."""
    s = _load_scenario(scenario_file, overrides)
    click.echo(s.summary())
    if full:
        click.echo("")
        click.echo(s.to_toml(), nl=False)
    click.echo(f"{s.source}: OK")


@scenario.command("reference")
def reference():
    """Print every scenario key with its meaning, unit, default and range (Markdown)."""
    from .scenario import schema_markdown

    with contextlib.suppress(BrokenPipeError):  # `lavahazard scenario reference | head`
        click.echo(schema_markdown(), nl=False)


# --------------------------------------------------------------------------------------------
# animate
# --------------------------------------------------------------------------------------------


def _frame_size(ctx, param, value):
    """Parse ``--size WIDTHxHEIGHT`` into ``(width, height)`` pixels."""
    try:
        width, height = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"{value!r}: give WIDTHxHEIGHT in pixels, e.g. 960x720") from None
    if width < 16 or height < 16:
        raise click.BadParameter(f"{value!r}: WIDTHxHEIGHT must be at least 16x16 pixels")
    return width, height


@main.command()
@click.argument(
    "scenario_file", metavar="[SCENARIO.toml]", required=False, type=click.Path(path_type=Path)
)
@click.option(
    "-o",
    "--output",
    required=True,
    type=click.Path(path_type=Path),
    metavar="RUN.mp4|RUN.gif",
    help="Film to write: .gif (Pillow) or .mp4 (H.264, needs imageio-ffmpeg).",
)
@click.option(
    "--frames",
    type=click.IntRange(min=1),
    default=40,
    show_default=True,
    metavar="N",
    help="Number of frames, evenly spaced over [run] duration (the last at the end).",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0.0, min_open=True),
    default=10.0,
    show_default=True,
    metavar="F",
    help="Frames per second of the film.",
)
@click.option(
    "--size",
    "window_size",
    default="960x720",
    show_default=True,
    metavar="WIDTHxHEIGHT",
    callback=_frame_size,
    help="Frame size in pixels.",
)
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE", help=_SET_HELP)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
@_user_errors
def animate(scenario_file, output, frames, fps, window_size, overrides, quiet):
    """Film one eruption as it advances: the lava on the 3-D terrain, the clock in a corner.

    Without SCENARIO.toml, films the built-in synthetic stratovolcano. The output path is
    checked before the simulation starts; the film is written only once complete.
    """
    from .animate import animate as film
    from .animate import check_film_path

    scenario = _load_scenario(scenario_file, overrides)
    out = check_film_path(output)
    written = film(
        scenario, out, frames=frames, fps=fps, window_size=window_size, progress=not quiet
    )
    click.echo(f"wrote {written}")


# --------------------------------------------------------------------------------------------
# bench
# --------------------------------------------------------------------------------------------


@main.group()
def bench():
    """Measure the solver on this machine."""


@bench.command("accuracy")
@click.option("--quick", is_flag=True, help="Fewer, coarser rows: under 3 minutes, not 20.")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("."),
    show_default=True,
    metavar="DIR",
    help="Folder of accuracy_cost.csv and accuracy_pareto.png (created if missing).",
)
@_user_errors
def bench_accuracy(quick, out_dir):
    """Sweep the [numerics] choices against analytical solutions: error vs cost.

    Each row (particle spacing, smoothing, time-step factors, integrator, terrain gradient,
    viscosity smoothing, gradient correction, the accuracy presets) runs the constant-volume,
    constant-flux and inclined-plane benchmarks, scored against Huppert (1982), and is timed
    on this machine. Writes the rows to accuracy_cost.csv and the Pareto plot of error against
    wall time to accuracy_pareto.png, and prints the summary (machine, convergence order,
    presets). docs/accuracy.md reports a full run.
    """
    from .accuracy import run_accuracy_sweep, summary_markdown

    def report(r):
        status = "" if r["status"] == "ok" else f"  [{r['status'][:100]}]"
        click.echo(
            f"{r['name']:<22} error {r['error']:.4f}  {r['wall_time_s']:7.2f} s  "
            f"{r['particle_steps']:.3g} particle-steps{status}"
        )

    res = run_accuracy_sweep(out_dir, quick=quick, report=report)
    click.echo("")
    click.echo(summary_markdown(res), nl=False)
    click.echo("wrote " + ", ".join(str(f) for f in res.files))


if __name__ == "__main__":  # python -m lavahazard.cli
    main()
