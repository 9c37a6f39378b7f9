"""Particle crowding in the grid step: the recorded map against the heights the grid solved.

Usage: ``python benchmarks/bench_crowding.py [--days D] [--scenario FILE] [--set KEY=VALUE ...]
[--json out.json]``.

Runs a grid-step scenario (default ``scenarios/ten_day_eruption.toml``, the Picard step) twice in
one process, once as it is and once with the transport's sub-cell velocity switched off
(``lavahazard.lubrication_grid.transport(..., subcell=False)``), and prints for each:

- the largest height the grid *solved* (the end of a step, over all tries) and the largest
  height its *deposit* started from (the particles spread over their kernels at a step's start):
  a deposit far above what the solve leaves is a crowd of particles the transport brought
  together within a cell, which the next solve spreads out again;
- the particles' largest SPH thickness over the steps, and the mean over the steps of its 99.5th
  percentile;
- what the maps recorded: the largest maximum thickness, the nodes over 30 m, the footprint
  (maximum thickness > 0.1 m) and its runout from the first vent;
- the steps, the tries and the wall time (the compiling run of an hour comes first).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

import lavahazard as lh
import lavahazard.lubrication_grid as lg
from lavahazard.implicit_steps import ImplicitSteps

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--days", type=float, default=4.0)
    p.add_argument("--scenario", default=str(ROOT / "scenarios" / "ten_day_eruption.toml"))
    p.add_argument("--set", action="append", default=[], help="scenario override KEY=VALUE")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    sc = lh.Scenario.from_toml(a.scenario).with_overrides(
        [f"run.duration={a.days * 86400.0}", "run.output_times=[]", *a.set]
    )
    lh.simulate(sc.with_overrides(["run.duration=3600"]))  # compile
    rows = [_measure(sc, subcell) for subcell in (True, False)]
    for r in rows:
        print(
            f"subcell {r['subcell']}: {r['wall_s']:.1f} s, {r['steps']} steps ({r['tries']} tries); "
            f"grid solved max {r['solved_max_m']:.1f} m, deposit max {r['deposit_start_max_m']:.1f} m; "
            f"SPH max {r['sph_max_m']:.0f} m, 99.5 % {r['sph_p995_mean_m']:.1f} m; recorded max "
            f"{r['recorded_max_m']:.1f} m, {r['nodes_over_30m']} nodes > 30 m, "
            f"{r['area_ha']:.1f} ha, runout {r['runout_m']:.0f} m"
        )  # fmt: skip
    if a.json:
        machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
        Path(a.json).write_text(json.dumps({"machine": machine, "rows": rows}, indent=1))


def _measure(sc, subcell):
    """One run, with or without the sub-cell velocity; the row of figures."""
    heights, sph = [], []
    advance_picard, advance, transport = lg.advance_picard, lg.advance, lg.transport
    step = ImplicitSteps.step

    def picard(op, h_start, dt, **kw):
        res = advance_picard(op, h_start, dt, **kw)
        heights.append((float(h_start.max()), float(res.h_end.max())))
        return res

    def newton(op, h_start, dt, **kw):
        res = advance(op, h_start, dt, **kw)
        heights.append((float(h_start.max()), float(res.h_end.max())))
        return res

    def moved(*args, **kw):
        kw["subcell"] = kw.get("subcell", False) and subcell
        return transport(*args, **kw)

    def stepped(self, s, dt_cap):
        dt = step(self, s, dt_cap)
        if s.n:
            sph.append((float(s.thickness.max()), float(np.percentile(s.thickness, 99.5))))
        return dt

    lg.advance_picard, lg.advance, lg.transport = picard, newton, moved
    ImplicitSteps.step = stepped
    try:
        t0 = time.perf_counter()
        ds = lh.simulate(sc)
        wall = time.perf_counter() - t0
    finally:
        lg.advance_picard, lg.advance, lg.transport = advance_picard, advance, transport
        ImplicitSteps.step = step
    h, s = np.array(heights), np.array(sph)
    mt = np.nan_to_num(ds.max_lava_thickness.values)
    footprint = mt > 0.1
    x, y = np.meshgrid(ds.x.values, ds.y.values)
    vent = sc.vents[0]
    dx = float(ds.x.values[1] - ds.x.values[0])
    return {
        "subcell": subcell,
        "wall_s": wall,
        "steps": int(ds.attrs["n_steps"]),
        "tries": len(heights),
        "solved_max_m": float(h[:, 1].max()),
        "deposit_start_max_m": float(h[:, 0].max()),
        "sph_max_m": float(s[:, 0].max()),
        "sph_p995_mean_m": float(s[:, 1].mean()),
        "recorded_max_m": float(mt.max()),
        "nodes_over_30m": int((mt > 30.0).sum()),
        "area_ha": float(footprint.sum()) * dx * dx / 1e4,
        "runout_m": float(np.hypot(x - vent.x, y - vent.y)[footprint].max(initial=0.0)),
    }


if __name__ == "__main__":
    main()
