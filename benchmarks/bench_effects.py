"""What each effect costs: step time per effect, isothermal step time against an older solver, compile times.

Usage::

    python benchmarks/bench_effects.py [--baseline-src DIR] [--json out.json]

``--baseline-src`` is a checkout of lavahazard from before the effects were added (for example
``git worktree add /tmp/lh-base 4fe72f4``); the isothermal step is then timed with that code
and with this one in alternating subprocesses on the same scene, best of several blocks.
Compile times are measured in fresh processes with an empty Numba cache.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

_STEP = r"""
import json, sys, time
import numpy as np
from landlab import RasterModelGrid
from lavahazard.terrain import terrain_arrays
from lavahazard.solver import SPHSolver, LavaProperties, Numerics
from lavahazard.vents import lattice_in_cylinder
kw = json.loads(sys.argv[1])
g = RasterModelGrid((201, 201), xy_spacing=2.5)
g.add_zeros("topographic__elevation", at="node")
ta = terrain_arrays(g)
px, py = lattice_in_cylinder(250.0, 250.0, 60.0, kw["spacing"])
vol = np.full(px.size, 5.0 * kw["spacing"] ** 2)
extra = {}
if kw["effects"] is not None:
    from lavahazard.effects import Effects
    extra["effects"] = Effects.from_names(kw["effects"])
lava = LavaProperties(density=2500.0, viscosity=1e4, gravity=9.81, **kw.get("lava", {}))
sol = SPHSolver(ta, lava, Numerics(particle_spacing=kw["spacing"], particle_thickness=5.0), initial=(px, py, vol), **extra)
for _ in range(20):
    sol.step(1e9)
best = 1e9
for _ in range(kw["blocks"]):
    t0 = time.perf_counter()
    for _ in range(kw["steps"]):
        sol.step(1e9)
    best = min(best, (time.perf_counter() - t0) / kw["steps"])
print(json.dumps({"ms_per_step": best * 1e3, "n": int(sol.n)}))
"""

_COMPILE = r"""
import json, sys, time
t0 = time.perf_counter()
import lavahazard as lh
sc = lh.Scenario.default().with_overrides(["run.duration=60", "run.output_times=[]", "numerics.particle_spacing=10.0",
     "lava.yield_strength=200", "physics.effects=" + json.dumps(json.loads(sys.argv[1]))])
t1 = time.perf_counter()
lh.simulate(sc)
t2 = time.perf_counter()
lh.simulate(sc)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_run_s": t2 - t1, "second_run_s": t3 - t2}))
"""

EFFECTS = {
    "isothermal (viscous)": ["viscous"],
    "bingham": ["viscous", "bingham"],
    "cooling": ["viscous", "cooling"],
    "cooling + crust": ["viscous", "cooling", "crust"],
    "cooling + heat_diffusion": ["viscous", "cooling", "heat_diffusion"],
    "cooling + temperature_viscosity": ["viscous", "cooling", "temperature_viscosity"],
    "cooling + solidification": ["viscous", "cooling", "solidification"],
    "inertia": ["viscous", "inertia"],
    "all": [
        "viscous",
        "bingham",
        "cooling",
        "crust",
        "heat_diffusion",
        "temperature_viscosity",
        "solidification",
        "inertia",
    ],
}


def _run(code, arg, env=None):
    out = subprocess.run(
        [sys.executable, "-c", code, json.dumps(arg)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline-src", default=None)
    p.add_argument(
        "--spacing",
        type=float,
        default=1.0,
        help="particle spacing (m): 1 m gives ~11 000 particles",
    )
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--json", default=None)
    p.add_argument("--skip-compile", action="store_true")
    a = p.parse_args(argv)
    res = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "python": platform.python_version(),
    }
    base = dict(spacing=a.spacing, steps=20, blocks=3)
    if a.baseline_src:
        env_old = dict(os.environ, PYTHONPATH=a.baseline_src, NUMBA_CACHE_DIR=tempfile.mkdtemp())
        old, new = [], []
        _run(_STEP, dict(base, effects=None), env_old)  # compile once
        for _ in range(a.rounds):
            old.append(_run(_STEP, dict(base, effects=None), env_old)["ms_per_step"])
            new.append(_run(_STEP, dict(base, effects=["viscous"]))["ms_per_step"])
        res["isothermal_vs_baseline"] = {
            "baseline_ms": min(old),
            "current_ms": min(new),
            "ratio": min(new) / min(old),
            "baseline_all": old,
            "current_all": new,
        }
        print(
            f"isothermal step: before the effects {min(old):.2f} ms, now {min(new):.2f} ms, ratio {min(new) / min(old):.3f}",
            flush=True,
        )
    steps = {}
    for name, fx in EFFECTS.items():
        lava = {"yield_strength": 200.0} if "bingham" in fx else {}
        r = min(
            (_run(_STEP, dict(base, effects=fx, lava=lava)) for _ in range(a.rounds)),
            key=lambda d: d["ms_per_step"],
        )
        steps[name] = r
        print(f"{name}: {r['ms_per_step']:.2f} ms/step ({r['n']} particles)", flush=True)
    res["step_ms"] = steps
    if not a.skip_compile:
        comp = {}
        for name, fx in EFFECTS.items():
            env = dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp())
            cold = _run(_COMPILE, fx, env)
            warm = _run(_COMPILE, fx, env)
            comp[name] = {"cold": cold, "cached": warm}
            print(
                f"{name}: first run {cold['first_run_s']:.1f} s with an empty cache, {warm['first_run_s']:.1f} s from the cache, "
                f"second run in the same process {cold['second_run_s']:.2f} s",
                flush=True,
            )
        res["compile"] = comp
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
