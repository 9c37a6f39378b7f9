"""The Picard step's sparse LU (``lavahazard.grid_lu``) against SciPy's SuperLU on the ten-day scene's systems.

Usage: ``python benchmarks/bench_grid_lu.py [--days D] [--every K] [--spacing L] [--json out.json]``.
Runs ``D`` days (default 10) of ``scenarios/ten_day_eruption.toml`` (particles ``L`` m apart,
default the scene's 10 m) and keeps every ``K``-th
system the grid step assembles (its predictor's and corrector's ``I + dt (L + A)`` and the
loop-free volumes' shifted Laplacian), then factorises each with both solvers, interleaved,
best of three, and solves one right-hand side: the Picard system's own, or a random change
summing to zero for the Laplacian. SuperLU is called as the Newton step calls it
(``lubrication_grid._csc_lu``: symmetric minimum-degree order, diagonal pivots). Prints per kind
the mean unknowns, factorisation and solve times, the factors' entries (below the diagonal
for ours; L plus U for SuperLU's) and the largest residual relative to the right-hand side.
It also factorises each system with the grid LU in SuperLU's own order (its minimum-degree
column permutation, given to :func:`lavahazard.grid_lu._factor_in_order` and timed without the
order's cost): what a minimum-degree order would buy the grid LU's elimination.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

import lavahazard as lh
import lavahazard.lubrication_grid as lg
from lavahazard import grid_lu
from lavahazard.io import atomic_output

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--days", type=float, default=10.0)
    p.add_argument("--every", type=int, default=25)
    p.add_argument("--spacing", type=float, default=None, help="particle spacing (m)")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    systems = _capture(a.days, a.every, a.spacing)
    rows = {}
    rng = np.random.default_rng(0)
    for kind, n_cols, cells, data, indices, indptr, rhs in systems:
        m = cells.size
        matrix = sp.csc_matrix((data, indices, indptr), shape=(m, m))
        if rhs is None:
            rhs = rng.standard_normal(m)
            rhs -= rhs.mean()
        ours = _best(grid_lu.factor, cells, n_cols, data, indices, indptr)
        superlu = _best(lg._csc_lu, data, indices, indptr)
        f = grid_lu.factor(cells, n_cols, data, indices, indptr)
        s = lg._csc_lu(data, indices, indptr)
        if f is None:
            rows.setdefault(kind, []).append(dict(m=m, fallback=1))
            continue
        # the grid LU's elimination in SuperLU's order (argsort of its column permutation: the
        # old index at each position), and in its own nested dissection, the order given
        md_order = np.argsort(s.perm_c).astype(np.int64)
        nd_order = grid_lu.nested_dissection(cells // n_cols, cells % n_cols)
        csc = (data, indices.astype(np.int64), indptr.astype(np.int64))
        in_md = _best(grid_lu._factor_in_order, md_order, *csc)
        in_nd = _best(grid_lu._factor_in_order, nd_order, *csc)
        md_fill = int(grid_lu._factor_in_order(md_order, *csc)[1][-1])
        scale = float(np.max(np.abs(rhs)))
        rows.setdefault(kind, []).append(
            dict(
                m=m,
                fallback=0,
                ours_ms=1e3 * ours,
                superlu_ms=1e3 * superlu,
                ours_solve_ms=1e3 * _best(f.solve, rhs),
                superlu_solve_ms=1e3 * _best(s.solve, rhs),
                ours_fill=int(f._factors[1][-1]),
                superlu_fill=int(s.L.nnz + s.U.nnz),
                ours_in_own_order_ms=1e3 * in_nd,
                ours_in_superlu_order_ms=1e3 * in_md,
                ours_in_superlu_order_fill=md_fill,
                ours_residual=float(np.max(np.abs(matrix @ f.solve(rhs) - rhs))) / scale,
                superlu_residual=float(np.max(np.abs(matrix @ s.solve(rhs) - rhs))) / scale,
            )
        )
    summary = {}
    for kind, rs in rows.items():
        ok = [r for r in rs if not r["fallback"]]
        mean = {k: float(np.mean([r[k] for r in ok])) for k in ok[0] if k != "fallback"}
        worst = {
            k: float(np.max([r[k] for r in ok])) for k in ("ours_residual", "superlu_residual")
        }
        summary[kind] = dict(systems=len(rs), fallbacks=len(rs) - len(ok), mean=mean, worst=worst)
        print(
            f"{kind}: {len(rs)} systems ({len(rs) - len(ok)} fell back), {mean['m']:.0f} unknowns;"
            f" factorise {mean['ours_ms']:.2f} ms against SuperLU {mean['superlu_ms']:.2f} ms"
            f" ({mean['superlu_ms'] / mean['ours_ms']:.2f}x), solve {mean['ours_solve_ms']:.3f}"
            f" against {mean['superlu_solve_ms']:.3f} ms; entries {mean['ours_fill']:.0f} below"
            f" the diagonal against SuperLU's {mean['superlu_fill']:.0f} in L + U; largest"
            f" residual {worst['ours_residual']:.1e} against {worst['superlu_residual']:.1e};"
            f" the grid LU's elimination, the order given: {mean['ours_in_own_order_ms']:.2f} ms"
            f" in its own order, {mean['ours_in_superlu_order_ms']:.2f} ms and"
            f" {mean['ours_in_superlu_order_fill']:.0f} entries below the diagonal in SuperLU's"
        )
    if a.json:
        out = dict(machine=platform.processor() or platform.machine(), days=a.days, kinds=summary)
        with atomic_output(a.json) as tmp:
            Path(tmp).write_text(json.dumps(out, indent=1))


def _best(f, *args, n=3):
    """The shortest of ``n`` calls ``f(*args)`` (s)."""
    best = np.inf
    for _ in range(n):
        t = time.perf_counter()
        f(*args)
        best = min(best, time.perf_counter() - t)
    return best


def _capture(days, every, spacing=None):
    """Every ``every``-th system of ``days`` days of the scene: ``(kind, n_cols, cells, csc..., rhs)``."""
    kept = []
    seen = {"picard": 0, "laplacian": 0}
    assembly, potential = lg._picard_assembly, lg._potential_system

    def keep(kind, n_cols, cells, data, indices, indptr, rhs):
        seen[kind] += 1
        if seen[kind] % every == 0 and cells.size:
            copy = None if rhs is None else rhs.copy()
            kept.append(
                (kind, n_cols, cells.copy(), data.copy(), indices.copy(), indptr.copy(), copy)
            )

    def picard(op, *args):
        out = assembly(op, *args)
        keep("picard", op.shape[1], *out[:5])
        return out

    def laplacian(*args):
        out = potential(*args)
        keep("laplacian", args[5], *out, None)
        return out

    scene = lh.Scenario.from_toml(ROOT / "scenarios" / "ten_day_eruption.toml")
    over = [f"run.duration={days * 86400.0}", "run.output_times=[]"]
    if spacing is not None:
        over.append(f"numerics.particle_spacing={spacing}")
    scene = scene.with_overrides(over)
    lg._picard_assembly, lg._potential_system = picard, laplacian
    try:
        lh.simulate(scene)
    finally:
        lg._picard_assembly, lg._potential_system = assembly, potential
    return kept


if __name__ == "__main__":
    main()
