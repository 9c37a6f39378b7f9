"""Running one row of the accuracy sweep: each benchmark flow simulated, timed and scored.

A run goes through :func:`lavahazard.simulate` under a wall-clock limit; a run past it, or one
that stops with a :class:`lavahazard.LavaHazardError`, marks its row failed with the reason
instead of stopping the sweep.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import signal
import threading
import time
from collections.abc import Sequence

import numpy as np

from ..errors import LavaHazardError, caused_by
from .cases import METRICS, Case, case_metrics
from .rows import Row

#: The numerics keys a row reports (the values the run used, presets applied).
NUMERICS_COLUMNS = (
    "particle_spacing",
    "accuracy",
    "integrator",
    "cfl",
    "c_diff",
    "smoothing_factor",
    "variable_smoothing",
    "max_smoothing_ratio",
    "terrain_gradient",
    "well_balanced",
    "gradient_correction",
    "gradient_form",
    "viscosity_smoothing",
    "min_separation",
)


#: Wall-clock limit (s) of one benchmark run; a run past it counts as failed ("timeout").
RUN_TIME_LIMIT = 300.0


class RunTimeout(Exception):
    """A benchmark run went past its wall-clock limit."""


@contextlib.contextmanager
def _time_limit(seconds: float | None):
    """Raise :class:`RunTimeout` in the enclosed code after ``seconds`` (main thread only)."""
    if not seconds or threading.current_thread() is not threading.main_thread():
        yield
        return

    def alarm(signum, frame):
        raise RunTimeout(f"past the {seconds:g} s wall-clock limit of a benchmark run")

    previous = signal.signal(signal.SIGALRM, alarm)
    # and again every tenth of a second after: an exception raised while Numba's own Python
    # code runs (loading or writing its cache, say) can be swallowed there, and a short run
    # may end within a second of it (a fresh cache's 1 ms limit test passed as "ok")
    signal.setitimer(signal.ITIMER_REAL, seconds, 0.1)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


@functools.lru_cache(maxsize=16)
def _terrain(case: Case):
    """Build the case's Landlab grid once.

    Its construction (0.03 to 0.2 s, depending on Landlab's caches) is the same for every row
    and is not what a numerical choice costs. The Newtonian runs of the sweep read the grid
    and never write to it.
    """
    from ..terrain import load_terrain

    t = case.scenario({}).terrain
    grid, _ = load_terrain(
        t.kind, shape=t.shape, spacing=t.spacing, path=t.path, crs=t.crs,
        nodata_value=t.nodata_value, **t.params,
    )  # fmt: skip
    return grid


def run_case(case: Case, numerics: dict, time_limit: float | None = None) -> tuple[dict, object]:
    """Run one case; return its numbers (errors, cost) and the scenario's numerics."""
    import lavahazard

    scenario = case.scenario(numerics)
    grid = _terrain(case)
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    with _time_limit(time_limit):
        ds = lavahazard.simulate(scenario, grid=grid)
    wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu
    a = ds.attrs
    out = {
        f"{case.name}_wall_time_s": wall,
        f"{case.name}_cpu_time_s": cpu,
        f"{case.name}_n_steps": int(a["n_steps"]),
        f"{case.name}_particle_steps": int(a["particle_steps"]),
        f"{case.name}_n_particles": int(a["n_particles_final"]),
        f"{case.name}_outflow_fraction": float(a["outflow_volume_m3"])
        / float(a["emitted_volume_m3"]),
    }
    out.update(case.measure(ds))
    nm = scenario.numerics
    if nm.min_separation is None:  # the integrator's default, as the solver got it
        from ..solver import default_min_separation

        push = default_min_separation(nm.integrator)
        nm = dataclasses.replace(nm, min_separation=push)
    return out, nm


def run_row(row: Row, cases: Sequence[Case], *, time_limit: float | None = RUN_TIME_LIMIT) -> dict:
    """Run a row's cases and score them.

    Parameters
    ----------
    row : Row
    cases : sequence of Case
    time_limit : float or None
        Wall-clock limit of each run (s); a run past it stops the row (status ``timeout``).

    Returns
    -------
    dict
        The row's label, the numerics the runs used, the signed errors of :data:`METRICS`,
        ``error`` (their root mean square), the summed ``wall_time_s``, ``cpu_time_s``,
        ``n_steps`` and ``particle_steps``, the same per case, and ``status`` (``"ok"``, or
        the error that stopped a run, whose time is kept; the row's errors are then NaN).
    """
    result: dict = {"name": row.name, "group": row.group, "status": "ok"}
    for case in cases:
        t0 = time.perf_counter()
        try:
            numbers, numerics = run_case(case, row.numerics, time_limit)
        except (LavaHazardError, RunTimeout, SystemError) as exc:
            if isinstance(exc, SystemError) and not caused_by(exc, RunTimeout):
                raise
            what = "timeout" if caused_by(exc, RunTimeout) else type(exc).__name__
            result["status"] = f"{case.name}: {what}: {exc}".replace("\n", " ")
            result[f"{case.name}_wall_time_s"] = time.perf_counter() - t0
            break
        result.update(numbers)
        for key in NUMERICS_COLUMNS:
            result.setdefault(key, getattr(numerics, key, row.numerics.get(key)))
    for key in NUMERICS_COLUMNS:
        result.setdefault(key, row.numerics.get(key))
    errors = [result.get(m, math.nan) for m in METRICS if any(m in case_metrics(c) for c in cases)]
    ok = result["status"] == "ok" and errors and all(math.isfinite(e) for e in errors)
    result["error"] = float(np.sqrt(np.mean(np.square(errors)))) if ok else math.nan
    for what in ("wall_time_s", "cpu_time_s", "n_steps", "particle_steps"):
        result[what] = sum(result.get(f"{c.name}_{what}", 0) for c in cases)
    result["pareto_candidate"] = row.pareto
    return result


def compile_kernels(cases: Sequence[Case]) -> float:
    """Compile (or load from the cache) every kernel the rows use; return the seconds taken."""
    t0 = time.perf_counter()
    tiny = {"particle_spacing": 8.0}
    for numerics in (
        tiny,
        {**tiny, "integrator": "heun"},
        {**tiny, "viscosity_smoothing": 0.3},
        {**tiny, "terrain_gradient": "forward"},
        {**tiny, "terrain_gradient": "sobel"},
    ):
        for case in cases:
            run_case(case, numerics)
    return time.perf_counter() - t0
