"""A steady stream down an inclined plane against Smith's (1973) similarity solution.

Usage::

    python benchmarks/smith_source.py [--integrators picard,newton,euler,heun] [--spacings 10,5]
        [--seeds 1,2] [--json out.json]

5 m3/s of Newtonian lava (10^3 Pa s) from a 10 m vent on a uniform 5 degree plane (10 m raster,
1.8 km down, 0.8 km across) for six hours, each integrator, particle spacing and seed. Across
the stream every 100 m from 200 to 1 000 m below the vent: the half-width by the
thickness-weighted second moment, ``b = sqrt(5 <y^2>)``, against Smith's
``b = [(14/3) cot(a) (35 Q / (32 A))^(1/3) x]^(3/7)``
(:func:`lavahazard.analytical.smith_source_half_width`), and the mean ratio over 500-1 000 m,
which ``tests/validation/test_smith_source.py`` bounds. Also wall time and steps.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import lavahazard as lh
from lavahazard.analytical import smith_source_half_width

RATE, VISCOSITY, SLOPE = 5.0, 1000.0, 5.0
VENT = (100.0, 400.0)
SECTIONS = np.arange(200.0, 1001.0, 100.0)
JUDGED = (500.0, 1000.0)
STEPS = {
    "picard": ["numerics.integrator=implicit", "numerics.implicit_step=picard"],
    "newton": ["numerics.integrator=implicit", "numerics.implicit_step=newton"],
    "euler": ["numerics.integrator=euler"],
    "heun": ["numerics.integrator=heun"],
}


def scene(overrides=()):
    """The steady-source scene, with scenario overrides (``KEY=VALUE``)."""
    return lh.Scenario.from_dict({
        "run": {"duration": 6 * 3600.0, "output_times": []},
        "terrain": {"kind": "plane", "shape": [81, 181], "spacing": 10.0, "slope_deg": SLOPE,
                    "aspect_deg": 90.0},
        "lava": {"viscosity": VISCOSITY},
        "vents": [{"x": VENT[0], "y": VENT[1], "radius": 10.0, "effusion_rate": RATE}],
        "physics": {"effects": ["viscous"]},
        "numerics": {"particle_spacing": 10.0},
        "output": {"record_interval": 600.0},
    }).with_overrides(list(overrides))  # fmt: skip


def half_widths(ds):
    """Half-width (m) of the stream at each of :data:`SECTIONS`, from its thickness at the end."""
    h = np.nan_to_num(ds.lava_thickness.values)
    x, y = ds.x.values - VENT[0], ds.y.values - VENT[1]
    out = []
    for xs in SECTIONS:
        col = h[:, int(np.argmin(np.abs(x - xs)))]
        mean = float((col * y).sum() / col.sum())
        out.append(float(np.sqrt(5.0 * (col * (y - mean) ** 2).sum() / col.sum())))
    return np.array(out)


def half_width_ratio(overrides=()):
    """Mean of the stream's half-width over Smith's across :data:`JUDGED`, and the widths."""
    ds = lh.simulate(scene(overrides), progress=False)
    b = half_widths(ds)
    smith = smith_source_half_width(SECTIONS, RATE, VISCOSITY, SLOPE)
    judged = (SECTIONS >= JUDGED[0]) & (SECTIONS <= JUDGED[1])
    widths = {f"{x:.0f} m": round(float(w), 1) for x, w in zip(SECTIONS, b, strict=True)}
    return float(np.mean(b[judged] / smith[judged])), widths


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--integrators", default="picard,newton,euler,heun")
    p.add_argument("--spacings", default="10")
    p.add_argument("--seeds", default="1")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    smith = smith_source_half_width(SECTIONS, RATE, VISCOSITY, SLOPE)
    print(
        "Smith's half-width (m): "
        + ", ".join(f"{x:.0f} m {w:.1f}" for x, w in zip(SECTIONS, smith, strict=True))
    )
    rows = []
    for name in a.integrators.split(","):
        for sp in a.spacings.split(","):
            for seed in a.seeds.split(","):
                over = [*STEPS[name], f"numerics.particle_spacing={sp}", f"run.seed={seed}"]
                t0 = time.perf_counter()
                ratio, widths = half_width_ratio(over)
                wall = time.perf_counter() - t0
                rows.append({"integrator": name, "spacing_m": float(sp), "seed": int(seed),
                             "ratio": ratio, "half_widths_m": widths, "wall_s": wall})  # fmt: skip
                print(f"{name:7s} {sp:>4s} m seed {seed}: mean b / b_Smith over 500-1000 m "
                      f"{ratio:.3f}; {', '.join(f'{k} {v}' for k, v in widths.items())}; {wall:.0f} s")  # fmt: skip
    if a.json:
        meta = {
            "machine": platform.processor() or platform.machine(),
            "python": platform.python_version(),
        }
        with open(a.json, "w") as f:
            json.dump({"meta": meta, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
