"""The lava at the vent: the implicit integrator against explicit Euler on the constant-flux case.

Usage::

    python benchmarks/implicit_vent.py [--steps newton,picard] [--seeds 1,2,3] [--json out.json]

``scenarios/huppert_constant_flux.toml`` (10 m3/s from a 5 m vent on flat ground) at 2, 4 and
8 m particles, 600 s at 2 m and 1800 s otherwise, with both integrators: the volume on the
raster within 10 m of the vent, the mean and largest thickness there, the largest thickness
anywhere, the 0.01 m threshold front and the steps. Explicit Euler is the reference (steps at
its diffusive limit); ``--steps`` names the grid steps measured against it (``[numerics]
implicit_step``, default both). Each runs once per seed of the vents' particle placement
(``[run] seed``, default 1, 2, 3): the table gives the mean over the seeds and, for the
volume, its range.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from lavahazard import Scenario, simulate

ROOT = Path(__file__).resolve().parents[1]
CASES = [(2.0, 600.0), (4.0, 1800.0), (8.0, 1800.0)]
VENT = (250.0, 250.0)
NEAR = 10.0  # m


def measure(spacing, duration, integrator, step="newton", seed=1):
    sc = Scenario.from_toml(ROOT / "scenarios" / "huppert_constant_flux.toml").with_overrides(
        [
            f"run.duration={duration}",
            "run.output_times=[]",
            f"numerics.particle_spacing={spacing}",
            f"numerics.integrator={integrator}",
            f"numerics.implicit_step={step}",
            f"run.seed={seed}",
        ]
    )
    t0 = time.perf_counter()
    ds = simulate(sc, progress=False)
    wall = time.perf_counter() - t0
    h = ds.lava_thickness.values
    x, y = np.meshgrid(ds.x.values, ds.y.values)
    r = np.hypot(x - VENT[0], y - VENT[1])
    cell = float(ds.x[1] - ds.x[0]) ** 2
    near = r <= NEAR
    return {
        "spacing_m": spacing, "duration_s": duration, "seed": seed,
        "integrator": integrator if integrator == "euler" else f"{integrator} ({step})",
        "vent_volume_m3": float(h[near].sum() * cell), "vent_mean_thickness_m": float(h[near].mean()),
        "vent_max_thickness_m": float(h[near].max()),
        "max_thickness_m": float(h.max()), "front_001_m": float(r[h > 0.01].max()),
        "steps": int(ds.attrs["n_steps"]), "wall_s": wall,
    }  # fmt: skip


def run(steps=("newton", "picard"), seeds=(1, 2, 3)):
    rows = []
    for s, d in CASES:
        for seed in seeds:
            rows.append(measure(s, d, "euler", seed=seed))
            rows += [measure(s, d, "implicit", step, seed) for step in steps]
    return {"machine": platform.platform(), "rows": rows}


def markdown(res):
    """One line per spacing and integrator: means over the seeds, the volume's range."""
    lines = [
        "| particles | time | integrator | within 10 m of the vent (m3) | against Euler "
        "| mean there (m) | max there (m) | max (m) | front, 0.01 m (m) | steps |",
        "|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    groups = {}
    for r in res["rows"]:
        groups.setdefault((r["spacing_m"], r["duration_s"], r["integrator"]), []).append(r)
    for (spacing, duration, integrator), rs in groups.items():
        m = {k: float(np.mean([r[k] for r in rs])) for k in rs[0] if k.endswith(("_m", "_m3"))}
        vol = [r["vent_volume_m3"] for r in rs]
        euler = groups[(spacing, duration, "euler")]
        ref = float(np.mean([r["vent_volume_m3"] for r in euler]))
        lines.append(
            f"| {spacing:g} m | {duration:g} s | {integrator} "
            f"| {m['vent_volume_m3']:.0f} ({min(vol):.0f}-{max(vol):.0f}) "
            f"| {100.0 * (m['vent_volume_m3'] / ref - 1.0):+.1f} % "
            f"| {m['vent_mean_thickness_m']:.2f} | {m['vent_max_thickness_m']:.2f} "
            f"| {m['max_thickness_m']:.2f} | {m['front_001_m']:.1f} "
            f"| {np.mean([r['steps'] for r in rs]):.0f} |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", default="newton,picard", help="grid steps, comma-separated")
    ap.add_argument("--seeds", default="1,2,3", help="[run] seed of each run, comma-separated")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    res = run(tuple(args.steps.split(",")), tuple(int(v) for v in args.seeds.split(",")))
    res["markdown"] = markdown(res)
    print(res["markdown"])
    if args.json:
        args.json.write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
