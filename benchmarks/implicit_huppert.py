"""The grid implicit integrator on the Huppert (1982) releases: front errors, steps, Newton work.

Usage: ``python benchmarks/implicit_huppert.py [--cases cv:4,cv:2,cf:4] [--tolerances 0.1]
[--steps newton,picard] [--json out.json]``. For each case (``cv`` constant volume, ``cf``
constant flux), particle spacing (m) and grid step (``--steps newton,picard``, the
``numerics.implicit_step`` values), runs ``scenarios/huppert_*.toml`` with
``numerics.integrator = "implicit"`` and prints the moment-front errors at 600 / 1800 / 3600 s, the steps and rejections, the Newton
iterations and LU factorisations per step, the largest final residual, the step over the explicit
diffusive limit ``min l^2/D`` (median and maximum over the steps not cut by an output time) and
the wall time. The tables in ``docs/performance.md`` and ``docs/validation.md`` ("The implicit
integrator") come from it.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

import lavahazard as lh
from lavahazard import analytical as an

ROOT = Path(__file__).resolve().parents[1]
TIMES = (600.0, 1800.0, 3600.0)
CASES = {"cv": "constant_volume", "cf": "constant_flux"}


def front_errors(case, sc, ds):
    """Relative moment-front errors at ``TIMES`` (%), against Huppert's similarity solutions."""
    t = np.array(TIMES)
    if case == "cv":
        exact = an.constant_volume_front(
            t, np.pi * 50.0**2 * 5.0, sc.lava.viscosity, sc.lava.density
        )
        moment, centre = an.CONSTANT_VOLUME_MOMENT, (200.0, 200.0)
    else:
        exact = an.constant_flux_front(t, 10.0, sc.lava.viscosity, sc.lava.density)
        moment, centre = an.constant_flux_profile()[1], (250.0, 250.0)
    out = []
    for ti, r_exact in zip(TIMES, exact, strict=True):
        h = ds.lava_thickness_snapshots.sel(time=ti).values
        r = an.moment_front(h, ds.x.values, ds.y.values, centre, moment)
        out.append(100.0 * (r / r_exact - 1.0))
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="cv:4,cv:2,cf:4")
    p.add_argument("--tolerances", default="0.1")
    p.add_argument("--steps", default="newton", help="comma-separated implicit_step values")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    rows = []
    for item in a.cases.split(","):
        case, spacing = item.split(":")
        for tol, kind in itertools.product(a.tolerances.split(","), a.steps.split(",")):
            sc = lh.Scenario.from_toml(ROOT / "scenarios" / f"huppert_{CASES[case]}.toml")
            sc = sc.with_overrides([
                f"numerics.particle_spacing={spacing}", "numerics.integrator=implicit",
                f"numerics.implicit_tolerance={tol}", f"numerics.implicit_step={kind}",
            ])  # fmt: skip
            t0 = time.perf_counter()
            ds = lh.simulate(sc)
            wall = time.perf_counter() - t0
            at = ds.attrs
            steps = at["n_steps"]
            row = dict(
                case=CASES[case], spacing_m=float(spacing), tolerance=float(tol), step=kind,
                front_error_pct=front_errors(case, sc, ds), steps=steps,
                rejected=at["implicit_rejected_steps"],
                iterations_per_step=at["implicit_solve_iterations"] / steps,
                factorisations_per_step=at["implicit_solve_factorisations"] / steps,
                max_residual=at["implicit_solve_max_residual"],
                ratio_median=at["implicit_dt_over_explicit_limit_median"],
                ratio_max=at["implicit_dt_over_explicit_limit_max"],
                volume_error=at["volume_error"], wall_s=wall,
            )  # fmt: skip
            rows.append(row)
            errs = " / ".join(f"{e:+.2f}" for e in row["front_error_pct"])
            print(
                f"{row['case']} {spacing} m {kind} tol {tol}: fronts {errs} %, {steps} steps "
                f"({row['rejected']} rejected), {row['iterations_per_step']:.1f} Newton it/step, "
                f"{row['factorisations_per_step']:.1f} LU/step, residual {row['max_residual']:.1e}, "
                f"dt/limit median {row['ratio_median']:.1f} (max {row['ratio_max']:.1f}), "
                f"volume error {row['volume_error']:.1e}, {wall:.1f} s",
                flush=True,
            )
    if a.json:
        machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
        Path(a.json).write_text(json.dumps({"machine": machine, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
