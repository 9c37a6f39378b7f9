"""What recording the hazard maps costs: every step against as the lava moves.

Usage::

    python benchmarks/bench_recording.py [--quick] [--json out.json]

Each case runs twice in the same process after a warm-up run (compilation excluded): with
``[output] record_travel = 0`` (the maps sampled after every step, the baseline) and with the
default ``record_travel`` (a record whenever a particle may have moved that many raster
spacings). For each: the wall time, the share of it spent in :meth:`GridRecorder.record`, the
records and steps, the arrival-time resolution the run reports, and against the every-step run:
the largest arrival-time difference, the share of reached nodes late by more than the
resolution, and the largest loss of maximum thickness beyond 15 m of the vents (within it the
every-step record also catches each fresh particle's peak before it spreads).
``--quick`` leaves out the 2 m constant-flux case (about 4 minutes of every-step recording).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from lavahazard import Scenario, recording, simulate
from lavahazard.scenario import SCHEMA

ROOT = Path(__file__).resolve().parents[1]
CASES = [
    ("Quickstart (default scenario)", None, []),
    ("Huppert constant volume, 4 m", "huppert_constant_volume.toml", ["numerics.particle_spacing=4.0"]),
    ("Huppert constant volume, 2 m", "huppert_constant_volume.toml", []),
    ("Huppert constant flux, 4 m", "huppert_constant_flux.toml", ["numerics.particle_spacing=4.0"]),
    ("Huppert constant flux, 2 m", "huppert_constant_flux.toml", []),
]  # fmt: skip

_spent = {"record": 0.0}
_record = recording.GridRecorder.record


def _timed_record(self, t, solver):
    t0 = time.perf_counter()
    _record(self, t, solver)
    _spent["record"] += time.perf_counter() - t0


def _run(sc):
    _spent["record"] = 0.0
    t0 = time.perf_counter()
    ds = simulate(sc, progress=False)
    wall = time.perf_counter() - t0
    return ds, wall, _spent["record"]


def _away_from_vents(ds, sc, reach=15.0):
    x, y = np.meshgrid(ds.x.values, ds.y.values)
    far = np.ones(x.shape, dtype=bool)
    for v in sc.vents:
        far &= np.hypot(x - v.x, y - v.y) > reach
    return far


def run(quick=False):
    recording.GridRecorder.record = _timed_record
    default = SCHEMA["output"]["record_travel"].default
    rows = []
    try:
        for label, path, overrides in CASES:
            if quick and label.endswith("flux, 2 m"):
                continue
            sc = (
                Scenario.default()
                if path is None
                else Scenario.from_toml(ROOT / "scenarios" / path)
            )
            sc = sc.with_overrides(overrides) if overrides else sc
            simulate(sc.with_overrides(["run.duration=5", "run.output_times=[]"]), progress=False)
            every, w0, r0 = _run(sc.with_overrides(["output.record_travel=0"]))
            moving, w1, r1 = _run(sc.with_overrides([f"output.record_travel={default}"]))
            a0, a1 = every.arrival_time.values, moving.arrival_time.values
            reached = np.isfinite(a0) & np.isfinite(a1)
            late = a1[reached] - a0[reached]
            res = float(moving.attrs["arrival_time_resolution_s"])
            m0, m1 = every.max_lava_thickness.values, moving.max_lava_thickness.values
            far = (m0 > sc.output.thickness_threshold) & _away_from_vents(every, sc)
            rows.append({
                "case": label,
                "steps": int(every.attrs["n_steps"]),
                "wall_every_s": w0, "record_share_every": r0 / w0,
                "records_every": int(every.attrs["n_records"]),
                "wall_s": w1, "record_share": r1 / w1, "records": int(moving.attrs["n_records"]),
                "arrival_resolution_s": res,
                "arrival_late_max_s": float(late.max()) if late.size else 0.0,
                "share_late_beyond_resolution": float(np.mean(late > res + 1e-9)),
                "footprint_equal": bool(np.array_equal(np.isfinite(a0), np.isfinite(a1))),
                "max_thickness_loss_away": float(np.max((m0[far] - m1[far]) / m0[far])),
            })  # fmt: skip
            print(rows[-1], flush=True)
    finally:
        recording.GridRecorder.record = _record
    return {"machine": platform.platform(), "processor": platform.processor(),
            "record_travel": default, "rows": rows}  # fmt: skip


def markdown(res):
    lines = [
        f"record_travel = {res['record_travel']} raster spacings; {res['machine']}",
        "",
        "| case | steps | every step: wall (s), recording | as the lava moves: wall (s), "
        "recording, records | arrival resolution (s) | latest arrival (s) | late beyond it "
        "| max thickness lost, away from vents |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        lines.append(
            f"| {r['case']} | {r['steps']} | {r['wall_every_s']:.1f}, "
            f"{100 * r['record_share_every']:.0f} % | {r['wall_s']:.1f}, "
            f"{100 * r['record_share']:.0f} %, {r['records']} | {r['arrival_resolution_s']:.3g} "
            f"| {r['arrival_late_max_s']:.3g} | {100 * r['share_late_beyond_resolution']:.2f} % "
            f"| {100 * r['max_thickness_loss_away']:.1f} % |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    res = run(quick=args.quick)
    res["markdown"] = markdown(res)
    print(res["markdown"])
    if args.json:
        args.json.write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
