"""The area the lava radiates from, per cubic metre, as each integrator's heat law sees it.

Usage::

    python benchmarks/radiating_area.py [--hours 12] [--seed 1] [--integrators implicit,euler]
        [--json out.json]

A column of volume ``V`` and thickness ``h`` loses its heat over ``V / h``, so ``sum V / h``
over ``sum V`` (the volume-weighted mean of ``1 / h``, m-1) is the flow's radiating area per
cubic metre, and the faster it cools. ``scenarios/ten_day_eruption.toml`` for ``--hours``,
every hour: for explicit Euler with ``h`` the particles' SPH thickness (what its heat law
sees); for the implicit integrator with ``h`` the grid's thickness under each particle at the
step's end (what its heat law sees, :class:`lavahazard.grid_step.GridStepResult`), read from
the last step before the hour, beside the same particles' SPH thickness. Also the solidified
volume. Explicit Euler takes about 12 minutes for 12 hours on a 2-core machine, the Picard
step seconds. ``docs/performance.md`` ("Why the Picard step freezes more lava") gives the
figures.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

import lavahazard as lh
from lavahazard import grid_step
from lavahazard.eruption import Eruption

ROOT = Path(__file__).resolve().parents[1]


def measure(integrator, hours, seed):
    """Hourly rows of one run: time, volumes, and the mean ``1 / h`` of each thickness.

    The run is the scene's own (:class:`lavahazard.eruption.Eruption`, its records every
    ``record_interval``), read at the first record boundary of each hour.
    """
    eruption = Eruption.from_scenario(_scenario(integrator, hours, seed))
    solver = eruption.solver
    seen = {}
    step = grid_step.GridStep.step

    def reading_step(self, s, dt_cap):  # the heat law's thickness of each implicit step
        res = step(self, s, dt_cap)
        seen["grid"] = _mean_inverse(s.volume, res.thickness)
        seen["sph"] = _mean_inverse(s.volume, s.thickness)
        return res

    rows = []
    t0 = time.perf_counter()

    def read(stop_index, last_record):
        if solver.t < 3600.0 * (len(rows) + 1) - 1e-6 or not solver.n:
            return
        v = solver.volume
        sph = _mean_inverse(v, solver.thickness)
        rows.append({
            "integrator": integrator, "hour": len(rows) + 1, "t_s": solver.t, "seed": seed,
            "active_m3": float(v.sum()), "solidified_m3": float(solver.solidified_volume),
            "inv_h_heat": seen.get("grid", sph), "inv_h_sph": seen.get("sph", sph),
            "wall_s": time.perf_counter() - t0,
        })  # fmt: skip

    grid_step.GridStep.step = reading_step
    try:
        eruption.advance(hours * 3600.0, on_boundary=read)
    finally:
        grid_step.GridStep.step = step
    return rows


def _mean_inverse(volume, thickness):
    """``sum V / h`` over ``sum V`` (m-1): the radiating area per cubic metre."""
    return float(np.sum(volume / thickness) / np.sum(volume))


def _scenario(integrator, hours, seed):
    return lh.Scenario.from_toml(ROOT / "scenarios" / "ten_day_eruption.toml").with_overrides([
        f"run.duration={hours * 3600.0}", "run.output_times=[]",
        f"numerics.integrator={integrator}", f"run.seed={seed}",
    ])  # fmt: skip


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hours", type=int, default=12)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--integrators", default="implicit,euler")
    p.add_argument("--json", type=Path)
    a = p.parse_args(argv)
    rows = {}
    for integrator in a.integrators.split(","):
        rows[integrator] = measure(integrator, a.hours, a.seed)
    print(f"ten-day scene, seed {a.seed}; mean 1/h (m-1) the heat law sees, volume-weighted")
    ref = rows.get("euler")
    for integrator, rs in rows.items():
        for r in rs:
            line = (
                f"{integrator:8s} {r['hour']:3d} h (t = {r['t_s']:.0f} s): heat {r['inv_h_heat']:.3f}, SPH "
                f"{r['inv_h_sph']:.3f}, solidified {r['solidified_m3']:.3g} m3"
            )
            if ref is not None and integrator != "euler":
                e = ref[r["hour"] - 1]["inv_h_heat"]
                line += (
                    f"; against Euler's: heat {r['inv_h_heat'] / e:.2f}, "
                    f"SPH {r['inv_h_sph'] / e:.2f}"
                )
            print(line)
        print(f"{integrator}: {rs[-1]['wall_s']:.1f} s of wall time")
    if a.json:
        meta = {
            "machine": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        }
        a.json.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
