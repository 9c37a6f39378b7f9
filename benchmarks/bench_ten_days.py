"""The ten-day eruption (``scenarios/ten_day_eruption.toml``) with the implicit and the explicit integrator.

Usage: ``python benchmarks/bench_ten_days.py [--days D] [--integrators euler,implicit]
[--baseline REV] [--json out.json]``. Prints, for each integrator, the wall time, the steps, the
step sizes and the volume budget, measured in the same run on the same machine. Each integrator
first runs ten minutes of the scene, so the timed run is the first after compilation.
``--baseline REV`` runs the same measurement first on git revision ``REV`` (a temporary
worktree, imported in a subprocess) and prints its rows beside these.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import lavahazard as lh

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--days", type=float, default=10.0)
    p.add_argument("--integrators", default="implicit,euler")
    p.add_argument("--json", default=None)
    p.add_argument("--baseline", default=None, help="git revision measured first, in a worktree")
    p.add_argument("--no-warmup", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    baseline = _baseline(a) if a.baseline else []
    base = lh.Scenario.from_toml(ROOT / "scenarios" / "ten_day_eruption.toml")
    duration = a.days * 86400.0
    rows = []
    for integ in a.integrators.split(","):
        sc = base.with_overrides(
            [f"run.duration={duration}", "run.output_times=[]", f"numerics.integrator={integ}"]
        )
        if not a.no_warmup:
            lh.simulate(sc.with_overrides(["run.duration=600"]))  # compile, once per machine
        t0 = time.perf_counter()
        ds = lh.simulate(sc)
        wall = time.perf_counter() - t0
        at = ds.attrs
        finite = all(
            np.all(np.isfinite(ds[v].values[np.isfinite(ds[v].values)])) for v in ds.data_vars
        )
        row = {
            k: (float(v) if isinstance(v, (int, float, np.number)) else str(v))
            for k, v in at.items()
            if k not in ("scenario", "history", "Conventions", "source", "title")
        }
        row.update(
            integrator=integ,
            days=a.days,
            wall_s=wall,
            finite=bool(finite),
            deposit_max_m=float(ds.deposit_thickness.max()),
            flow_area_m2=float((ds.max_lava_thickness > 0.1).sum()) * 100.0,
        )
        rows.append(row)
        print(
            f"{integ}: {wall:.1f} s wall, {row['n_steps']:.0f} steps, dt {row['dt_min_s']:.3g}..{row['dt_max_s']:.3g} s, "
            f"emitted {row['emitted_volume_m3']:.4g} m3, solidified {row['solidified_volume_m3']:.4g} m3, "
            f"volume error {row['volume_error']:.1e}, finite {finite}",
            flush=True,
        )
    for row in baseline:
        print(
            f"baseline {a.baseline} {row['integrator']}: {row['wall_s']:.1f} s wall, "
            f"{row['n_steps']:.0f} steps, volume error {row['volume_error']:.1e}"
        )
    if a.json:
        Path(a.json).write_text(
            json.dumps(
                {
                    "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
                    "rows": rows,
                    "baseline": {"revision": a.baseline, "rows": baseline} if a.baseline else None,
                },
                indent=1,
            )
        )


def _baseline(a):
    """This benchmark's rows at git revision ``a.baseline``, measured now in a worktree."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), a.baseline],
            check=True, capture_output=True,
        )  # fmt: skip
        try:
            out = Path(tmp) / "baseline.json"
            cmd = [sys.executable, str(tree / "benchmarks" / "bench_ten_days.py"),
                   "--days", str(a.days), "--integrators", a.integrators, "--json", str(out)]  # fmt: skip
            env = {**os.environ, "PYTHONPATH": str(tree)}
            warm = cmd[:3] + ["0.007"] + cmd[4:6]  # ten minutes: compile into the disk cache
            subprocess.run(warm, check=True, cwd=tree, env=env, capture_output=True)
            subprocess.run(cmd, check=True, cwd=tree, env=env)
            return json.loads(out.read_text())["rows"]
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                check=False, capture_output=True,
            )  # fmt: skip


if __name__ == "__main__":
    main()
