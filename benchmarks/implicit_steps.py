"""How large the implicit integrator's steps get, and what larger ones would cost (``docs/performance.md``).

Usage: ``python benchmarks/implicit_steps.py [--spacings 4,2,1] [--forced 0.1,0.3,1] [--json out.json]``.

Three measurements on the Huppert constant-volume release (``scenarios/huppert_constant_volume.toml``):

1. the default controller at several particle spacings: steps, rejections, the step over the
   explicit diffusive limit ``min l^2/D`` (median and maximum over the accepted steps not cut by
   an output time) and the moment-front error at 600 / 1800 / 3600 s;
2. forced trial steps ``dt = c t`` (``c`` the ``--forced`` factors) with the height controller off
   (``max_height_change = 10``) and the displacement bound at 4 and 10 smoothing lengths: the same
   figures, so that what a step of 50 times the limit would need can be read off;
3. backward Euler on the front's own law, ``dr/dt = K / (8 r^7)`` (the similarity solution
   ``r^8 = K t``), with steps ``c t``: the time error alone, a hand calculation;
4. the share of the simulated time spent in steps of at least 10 and 50 times the limit, and the
   time-weighted mean ratio, on the constant-volume (2 m) and constant-flux (4 m) releases: the
   median over steps is dominated by the many short steps that follow a rejection.

Forcing the trial step replaces the controller's proposal (``SPHSolver._dt_next``) before each
implicit step; everything else (rejection on the displacement bound, the solve) is the solver's.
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
from lavahazard import analytical as an
from lavahazard.solver import SPHSolver

ROOT = Path(__file__).resolve().parents[1]
TIMES = (600.0, 1800.0, 3600.0)


def _run(spacing, extra=(), forced=None, case="constant_volume", record=None):
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / f"huppert_{case}.toml").with_overrides(
        [f"numerics.particle_spacing={spacing}", "numerics.integrator=implicit", *extra]
    )
    original = SPHSolver._implicit

    def proposal(self, dt_cap):
        if forced is not None:
            self._dt_next = max(forced * self.t, 0.05)
        if record is None:
            return original(self, dt_cap)
        # the explicit limit min l^2/D at the start of the step, as the solver computes it
        mob = self._surface(self.x, self.y, self.thickness)[2]
        d = mob * self.thickness
        limit = float(np.min(self.smoothing**2 / np.where(d > 0.0, d, np.inf)))
        out = original(self, dt_cap)
        record.append((out[3], limit))
        return out

    SPHSolver._implicit = proposal
    try:
        t0 = time.perf_counter()
        ds = lh.simulate(sc)
        wall = time.perf_counter() - t0
    finally:
        SPHSolver._implicit = original
    lava = sc.lava
    if case == "constant_volume":
        volume = np.pi * 50.0**2 * 5.0
        exact = an.constant_volume_front(np.array(TIMES), volume, lava.viscosity, lava.density)
        centre, moment = (200.0, 200.0), an.CONSTANT_VOLUME_MOMENT
    else:
        exact = an.constant_flux_front(np.array(TIMES), 10.0, lava.viscosity, lava.density)
        centre, moment = (250.0, 250.0), an.constant_flux_profile()[1]
    errors = []
    for t, r_exact in zip(TIMES, exact, strict=True):
        h = ds.lava_thickness_snapshots.sel(time=t).values
        r = an.moment_front(h, ds.x.values, ds.y.values, centre, moment)
        errors.append(100.0 * (r / r_exact - 1.0))
    a = ds.attrs
    return {
        "case": case,
        "spacing_m": spacing,
        "forced_c": forced,
        "extra": list(extra),
        "steps": int(a["n_steps"]),
        "rejected": int(a.get("implicit_rejected_steps", 0)),
        "ratio_median": float(a["implicit_dt_over_explicit_limit_median"]),
        "ratio_max": float(a["implicit_dt_over_explicit_limit_max"]),
        "front_error_pct": errors,
        "wall_s": wall,
    }


def backward_euler_front_lag(c, t0=10.0, t_end=3600.0):
    """Relative front error (%) of backward Euler on ``dr/dt = K/(8 r^7)`` with steps ``c t``, at TIMES."""
    from scipy.optimize import brentq

    k = 1.0
    t, r = t0, t0**0.125
    out = {}
    while t < t_end - 1e-9:
        dt = min(c * t, min(m for m in TIMES if m > t + 1e-9) - t)
        r = brentq(lambda x, r=r, dt=dt: x - r - dt * k / (8.0 * x**7), r, 10.0 * r)
        t += dt
        for m in TIMES:
            if abs(t - m) < 1e-6:
                out[m] = 100.0 * (r / (k * t) ** 0.125 - 1.0)
    return [out[m] for m in TIMES]


def _show(row):
    e = " / ".join(f"{x:+.1f}" for x in row["front_error_pct"])
    what = f"{row['spacing_m']:g} m" + (f", dt = {row['forced_c']:g} t" if row["forced_c"] else "")
    what += "".join(f", {x}" for x in row["extra"] if "displacement" in x)
    print(
        f"{what:45s} {row['steps']:5d} steps ({row['rejected']:4d} rejected)  dt/limit median "
        f"{row['ratio_median']:5.1f} (max {row['ratio_max']:7.1f})  front {e} %  {row['wall_s']:6.1f} s"
    )


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spacings", default="4,2,1")
    p.add_argument("--forced", default="0.1,0.3,1")
    p.add_argument("--forced-spacing", type=float, default=2.0)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    rows = []
    print("1. the default controller")
    for s in (float(x) for x in a.spacings.split(",") if x):
        rows.append(_run(s))
        _show(rows[-1])
    print("2. forced trial steps c t, height controller off")
    for c in (float(x) for x in a.forced.split(",") if x):
        for disp in (4.0, 10.0):
            extra = ["numerics.max_height_change=10", f"numerics.max_displacement={disp}"]
            rows.append(_run(a.forced_spacing, extra, forced=c))
            _show(rows[-1])
    print("3. backward Euler on the front law alone, steps c t")
    lags = {}
    for c in (0.1, 0.3, 1.0, 1.5, 3.0):
        lags[c] = backward_euler_front_lag(c)
        print(f"   c = {c:4g}: " + " / ".join(f"{x:+.2f}" for x in lags[c]) + " %")
    print("4. the share of the simulated time in long steps (default controller)")
    shares = []
    for case, spacing in (("constant_volume", 2.0), ("constant_flux", 4.0)):
        steps = []
        row = _run(spacing, case=case, record=steps)
        dt, limit = (np.array(v) for v in zip(*steps, strict=True))
        ratio = dt / limit
        share = {
            "case": case,
            "spacing_m": spacing,
            "time_share_10x": float(dt[ratio >= 10.0].sum() / dt.sum()),
            "time_share_50x": float(dt[ratio >= 50.0].sum() / dt.sum()),
            "time_weighted_mean_ratio": float((ratio * dt).sum() / dt.sum()),
            "median_ratio_all_steps": float(np.median(ratio)),
            "front_error_pct": row["front_error_pct"],
        }
        shares.append(share)
        e = " / ".join(f"{x:+.1f}" for x in row["front_error_pct"])
        print(
            f"   {case} {spacing:g} m: {share['time_share_10x']:.0%} of the time in steps >= 10x, "
            f"{share['time_share_50x']:.0%} in steps >= 50x; time-weighted mean "
            f"{share['time_weighted_mean_ratio']:.1f}x, median over steps "
            f"{share['median_ratio_all_steps']:.1f}x; front {e} %"
        )
    if a.json:
        out = {
            "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs",
            "rows": rows,
            "backward_euler_front_lag_pct": {str(k): v for k, v in lags.items()},
            "time_shares": shares,
        }
        Path(a.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
