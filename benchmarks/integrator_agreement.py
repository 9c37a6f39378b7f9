"""The implicit integrator against explicit Euler on the default scene, law by law.

Usage::

    python benchmarks/integrator_agreement.py [--laws newtonian,bingham,hot] [--spacings 5]
        [--seeds 1,2] [--variants shipped,euler/4,max_dt=30,max_dt=10] [--json out.json]

An hour of the default scene (``Scenario.default()``) with each set of effects of
``tests/validation/test_integrators_agree.py`` (``LAWS``), each particle spacing and seed, run by
explicit Euler and the implicit integrator's Newton and Picard steps. Variants: ``shipped`` (the
settings as shipped), ``euler/4`` (Euler with a quarter of its step: ``c_diff`` 0.0625,
``cfl`` 0.1, to show it converged in time), ``max_dt=S`` (the implicit steps cut to ``S``
seconds, to separate their time error from their grid's). Prints wall time, steps, runout,
footprint area (nodes > 0.1 m) and largest thickness of each run, and the footprint's Jaccard
index against the shipped Euler run of the same law, spacing and seed, and against the other
seed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import lavahazard as lh

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "validation"))
from test_integrators_agree import INTEGRATORS, LAWS  # noqa: E402

VARIANTS = {
    "shipped": {"euler": [], "newton": [], "picard": []},
    "euler/4": {"euler": ["numerics.c_diff=0.0625", "numerics.cfl=0.1"]},
}


def _variant(name):
    if name.startswith("max_dt="):
        s = float(name.split("=", 1)[1])
        return {k: [f"numerics.max_dt={s}"] for k in ("newton", "picard")}
    return VARIANTS[name]


def run(laws, spacings, seeds, variants):
    rows, footprints = [], {}
    for law in laws:
        effects, extra = LAWS[law]
        for sp in spacings:
            for variant in variants:
                for integrator, more in _variant(variant).items():
                    for seed in seeds:
                        sc = lh.Scenario.default().with_overrides([
                            "run.duration=3600", "run.output_times=[]", f"run.seed={seed}",
                            f"numerics.particle_spacing={sp}",
                            f"physics.effects={json.dumps(effects)}", *extra,
                            *INTEGRATORS[integrator], *more,
                        ])  # fmt: skip
                        t0 = time.perf_counter()
                        ds = lh.simulate(sc, progress=False)
                        wall = time.perf_counter() - t0
                        mt = np.nan_to_num(ds.max_lava_thickness.values)
                        fp = mt > 0.1
                        footprints[law, sp, variant, integrator, seed] = fp
                        ref = footprints.get((law, sp, "shipped", "euler", seed))
                        rows.append({
                            "law": law, "spacing_m": sp, "variant": variant,
                            "integrator": integrator, "seed": seed, "wall_s": wall,
                            "steps": int(ds.attrs["n_steps"]),
                            "runout_m": float(ds.attrs["front_runout_m"]),
                            "area_nodes": int(fp.sum()), "max_thickness_m": float(mt.max()),
                            "jaccard_vs_euler": _jaccard(fp, ref),
                        })  # fmt: skip
                        print(_line(rows[-1]), flush=True)
    for r in rows:  # against the other seed of the same run
        others = [
            footprints[k] for k in footprints
            if k[:4] == (r["law"], r["spacing_m"], r["variant"], r["integrator"])
            and k[4] != r["seed"]
        ]  # fmt: skip
        fp = footprints[r["law"], r["spacing_m"], r["variant"], r["integrator"], r["seed"]]
        r["jaccard_vs_other_seed"] = _jaccard(fp, others[0]) if others else None
    return rows


def _jaccard(a, b):
    if b is None:
        return None
    return float((a & b).sum() / (a | b).sum())


def _line(r):
    j = r["jaccard_vs_euler"]
    return (
        f"{r['law']:9s} {r['spacing_m']:>4} m {r['variant']:9s} {r['integrator']:7s} seed "
        f"{r['seed']}: {r['wall_s']:6.1f} s {r['steps']:6d} steps, runout {r['runout_m']:5.0f} m, "
        f"area {r['area_nodes']:4d} nodes, max {r['max_thickness_m']:5.2f} m, "
        f"J vs Euler {'-' if j is None else f'{j:.3f}'}"
    )


def markdown(rows):
    out = [
        "| law | particles | variant | integrator | seed | wall | steps | runout | area (nodes) "
        "| largest | J vs Euler | J vs other seed |",
        "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    f = lambda v: "–" if v is None else f"{v:.3f}"  # noqa: E731
    for r in rows:
        out.append(
            f"| {r['law']} | {r['spacing_m']} m | {r['variant']} | {r['integrator']} | "
            f"{r['seed']} | {r['wall_s']:.1f} s | {r['steps']} | {r['runout_m']:.0f} m | "
            f"{r['area_nodes']} | {r['max_thickness_m']:.2f} m | {f(r['jaccard_vs_euler'])} | "
            f"{f(r['jaccard_vs_other_seed'])} |"
        )
    return "\n".join(out)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--laws", default="newtonian,bingham,hot")
    p.add_argument("--spacings", default="5")
    p.add_argument("--seeds", default="1,2")
    p.add_argument("--variants", default="shipped")
    p.add_argument("--json")
    a = p.parse_args(argv)
    rows = run(
        a.laws.split(","), [float(s) for s in a.spacings.split(",")],
        [int(s) for s in a.seeds.split(",")], a.variants.split(","),
    )  # fmt: skip
    text = markdown(rows)
    print(text)
    if a.json:
        machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
        Path(a.json).write_text(json.dumps({"machine": machine, "rows": rows, "markdown": text},
                                           indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
