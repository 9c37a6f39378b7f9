"""Linear stability of the lake at rest as the smoothing length goes from fixed to variable.

Usage: ``python benchmarks/lake_at_rest_stability.py [--density-l variable|uniform]
[--gradient-form adjoint|spiky] [--step 0.01] [--to 0.4]``.

The case of ``tests/stability/test_closed_pit.py::test_lake_at_rest`` (3000 m3 in a 5 m deep,
30 m paraboloid pit, 2.5 m particles) is run with a fixed smoothing length until it is at rest
(8000 s; the particles then move at 1e-13 of the levelling speed). From that state the
smoothing lengths are blended towards the variable ones, ``l = l0 + a (l_var - l0)``, with
``l_var = eta sqrt(V/h)`` converged on the state and then frozen per particle, for ``a`` from 0 up
to ``--to``. At each ``a`` the rest state is followed by Newton's method on the lubrication
velocities (``u(x) = 0``, least squares: the rest states form a family), and the eigenvalues of
the Jacobian ``du/dx`` there are computed: a positive real part is a mode that grows, so a rest
state the dynamics cannot settle in.

``--density-l uniform`` sums the heights with the fixed ``l0`` for every particle while the
gradient keeps the blended lengths, to tell which of the two makes the rest state unstable.
No separation push (it is not differentiable); Euler-step details do not enter.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

import lavahazard as lh
from lavahazard.simulation import build_solver
from lavahazard.sph.density import column_thickness
from lavahazard.sph.motion import surface_gradient
from lavahazard.sph.neighbours import CELL_FRACTION, build_cell_list

CENTRE = (40.0, 40.0)


def lake_scenario(variable, duration, gradient_form="adjoint"):
    """The hard case's lake (see the module docstring)."""
    return lh.Scenario.from_dict({
        "run": {"duration": duration, "output_times": []},
        "terrain": {"kind": "bowl", "shape": [33, 33], "spacing": 2.5, "depth": 5.0,
                    "radius": 30.0},
        "lava": {"viscosity": 1.0e5},
        "vents": [{"x": 40.0, "y": 40.0, "radius": 4.0,
                   "effusion_curve": [[0.0, 15.0], [200.0, 15.0], [201.0, 0.0]]}],
        "numerics": {"particle_spacing": 2.5, "variable_smoothing": variable,
                     "gradient_form": gradient_form},
        "output": {"record_interval": 0.0},
    })  # fmt: skip


def velocities(solver, x, y, smoothing, density_l=None, adapt=0):
    """Lubrication velocities (m/s) at positions ``x, y`` with per-particle ``smoothing`` (m).

    ``adapt`` > 0 first converges ``l = eta sqrt(V/h)`` (that many passes) and returns it;
    ``density_l`` (m), when given, is the one length the heights are summed with.
    """
    n = x.size
    l_cells = max(float(smoothing.max()), density_l or 0.0)
    cells = build_cell_list(x, y, CELL_FRACTION * l_cells * 1.5)
    o = cells.order
    back = np.empty_like(o)
    back[o] = np.arange(n)
    xo, yo, vo, lo = x[o], y[o], solver.volume[o], smoothing[o].copy()
    args = (cells.cell_start, cells.x_min, cells.y_min, cells.cell_size, cells.n_cx, cells.n_cy)
    nm = solver.numerics
    h = np.empty(n)
    for _ in range(adapt):
        column_thickness(
            xo, yo, vo, lo, *args, h, True, nm.smoothing_factor, solver.l_min, solver.l_max
        )
    column_thickness(xo, yo, vo, lo if density_l is None else np.full(n, density_l), *args, h)
    tz, tgx, tgy = solver.terrain_at(xo, yo)
    gx, gy, mob, px, py = (np.empty(n) for _ in range(5))
    mu, tau = solver.rheology_arrays()
    surface_gradient(
        xo, yo, vo, h, lo, tz, tgx, tgy, *args, nm.well_balanced, nm.gradient_correction,
        nm.gradient_form == "adjoint", gx, gy,
        solver.effects.rheology, solver.lava.density, solver.lava.gravity, mu, tau, mob,
        0.0, nm.particle_spacing**2, px, py,
    )  # fmt: skip
    u = np.concatenate([(-mob * gx)[back], (-mob * gy)[back]])
    return u, lo[back]


def jacobian(f, z, eps=1e-4):
    """Central-difference Jacobian of ``f`` at ``z``."""
    out = np.empty((z.size, z.size))
    for k in range(z.size):
        zp, zm = z.copy(), z.copy()
        zp[k] += eps
        zm[k] -= eps
        out[:, k] = (f(zp) - f(zm)) / (2.0 * eps)
    return out


def rest_state(f, z, iterations=25, tol=1e-9, max_move=0.5):
    """Newton (least squares, damped, moves capped at ``max_move`` m) on ``f(z) = 0``."""
    for _ in range(iterations):
        r = f(z)
        if np.abs(r).max() < tol:
            break
        dz = np.linalg.lstsq(jacobian(f, z), -r, rcond=1e-8)[0]
        big = np.abs(dz).max()
        if big > max_move:
            dz *= max_move / big
        step = 1.0
        for _ in range(8):
            if np.abs(f(z + step * dz)).max() < np.abs(r).max():
                break
            step *= 0.5
        z = z + step * dz
    return z, float(np.abs(f(z)).max())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--density-l", choices=("variable", "uniform"), default="variable")
    p.add_argument("--gradient-form", choices=("adjoint", "spiky"), default="spiky")
    p.add_argument("--step", type=float, default=0.01)
    p.add_argument("--to", type=float, default=0.4)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    solver, _, _ = build_solver(lake_scenario(False, 8000.0, a.gradient_form))
    while solver.t < 8000.0 - 1e-9:
        solver.step(8000.0 - solver.t)
    x0, y0 = solver.x.copy(), solver.y.copy()
    n = x0.size
    solver.numerics = replace(
        solver.numerics, variable_smoothing=True, gradient_form=a.gradient_form
    )
    solver.l_min, solver.l_max = solver.l0 / 4.0, solver.l0 * 4.0
    _, l_var = velocities(solver, x0, y0, solver.smoothing, adapt=20)
    density_l = solver.l0 if a.density_l == "uniform" else None
    print(
        f"{n} particles at rest with l = {solver.l0:g} m; variable l on that state "
        f"{l_var.min():.2f}-{l_var.max():.2f} m; heights summed with "
        f"{'l0' if density_l else 'the blended l'}"
    )
    z = np.concatenate([x0, y0])
    rows = []
    for blend in np.arange(a.step, a.to + 1e-9, a.step):
        ell = solver.l0 + blend * (l_var - solver.l0)

        def f(zz, ell=ell):
            return velocities(solver, zz[:n], zz[n:], ell, density_l=density_l)[0]

        z_new, residual = rest_state(f, z)
        if residual > 1e-9:
            print(f"a = {blend:.2f}: no rest state found (residual {residual:.1e} m/s); stop")
            rows.append({"a": float(blend), "found": False, "residual": residual})
            break
        z = z_new
        ev = np.linalg.eigvals(jacobian(f, z))
        growing = int(np.sum(ev.real > 1e-6))
        rows.append({"a": float(blend), "found": True, "growing_modes": growing,
                     "max_growth_rate": float(ev.real.max())})  # fmt: skip
        print(
            f"a = {blend:.2f}: rest state found; {growing} growing modes of {ev.size}, "
            f"largest growth rate {ev.real.max():.2e} 1/s"
        )
    if a.json:
        Path(a.json).write_text(json.dumps({"density_l": a.density_l, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
