"""The grid step's particle transport: its bounded sub-step against an unbounded one.

Usage: ``python benchmarks/bench_transport.py [--hours H] [--scenario FILE] [--set KEY=VALUE ...]``.

Runs ``H`` hours (default 24) of a scene with the Picard grid step (by default the ten-day
eruption, ``scenarios/ten_day_eruption.toml``: the crust, the latent heat, the Picard step) and,
at every step, moves the particles twice along the same map
(:func:`lavahazard.lubrication_grid.transport`): with the shortest sub-step
:data:`~lavahazard.lubrication_grid.MIN_SUBSTEP` (what the run uses) and with ``1e-5``, where a
point may take up to 10^5 sub-steps before its move is bounded. Prints the time of each, the
share of the step's wall time they take, and how far their end positions differ (in cells): the
cost and the effect of the bound, measured in the same run.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import lavahazard as lh
import lavahazard.lubrication_grid as lg

ROOT = Path(__file__).resolve().parents[1]

UNBOUNDED = 1.0e-5


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hours", type=float, default=24.0)
    p.add_argument("--scenario", default=str(ROOT / "scenarios" / "ten_day_eruption.toml"))
    p.add_argument("--set", action="append", default=[], help="scenario override KEY=VALUE")
    a = p.parse_args(argv)
    sc = lh.Scenario.from_toml(a.scenario).with_overrides(
        [*a.set, f"run.duration={a.hours * 3600.0}", "run.output_times=[]"]
    )
    lh.simulate(sc.with_overrides(["run.duration=3600"]))  # compile

    original = lg.transport
    wall = {"bounded": 0.0, "unbounded": 0.0}
    moves = []  # per call: end-position differences (cells)

    def both(op, x, y, radius, moved, h_start, h_end, **kw):
        kw.pop("min_substep", None)
        t0 = time.perf_counter()
        ux, uy = original(op, x, y, radius, moved, h_start, h_end, min_substep=UNBOUNDED, **kw)
        t1 = time.perf_counter()
        bx, by = original(op, x, y, radius, moved, h_start, h_end, **kw)
        t2 = time.perf_counter()
        wall["unbounded"] += t1 - t0
        wall["bounded"] += t2 - t1
        moves.append(np.hypot(bx - ux, by - uy) / op.grid.dx)
        return bx, by

    lg.transport = both
    try:
        t0 = time.perf_counter()
        ds = lh.simulate(sc)
        total = time.perf_counter() - t0
    finally:
        lg.transport = original
    d = np.concatenate(moves) if moves else np.zeros(0)
    run_wall = total - wall["unbounded"]  # the run as it is, without the comparison's transport
    print(f"{a.hours:g} h, {ds.attrs['n_steps']} steps, {len(moves)} transports, "
          f"run {run_wall:.1f} s (transport included once)")  # fmt: skip
    for k in ("bounded", "unbounded"):
        share = wall[k] / (run_wall - wall["bounded"] + wall[k])
        bound = lg.MIN_SUBSTEP if k == "bounded" else UNBOUNDED
        print(f"  MIN_SUBSTEP {bound:.3g}: "
              f"transport {wall[k]:.2f} s, {100 * share:.1f} % of the run")  # fmt: skip
    if d.size:
        print(f"  end positions, bounded vs unbounded, over {d.size} particle moves: "
              f"differ by > 0.01 cell {100 * np.mean(d > 0.01):.2f} %, "
              f"> 0.5 cell {100 * np.mean(d > 0.5):.2f} %, largest {d.max():.2f} cells")  # fmt: skip


if __name__ == "__main__":
    main()
