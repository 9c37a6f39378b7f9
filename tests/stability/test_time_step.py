"""The time step keeps within its stability limits, and a collapse of the step is an error.

Every hard case checks ``dt <= C_diff min l^2 / D`` and the advective limit after each step
(:class:`stability_invariants.StepWatch`); here, the solver's own counters of which limit chose
each step are checked on a plain lava scene, and a collapse of the step below the floor the
scene implies must stop the run with a :class:`lavahazard.SolverError` that says where and why,
instead of hanging.
"""

import math
import re
import tomllib
from pathlib import Path

import pytest
from stability_invariants import lubrication_speed, run_case, scene

import lavahazard as lh
from lavahazard.simulation import build_solver

TEN_DAYS = Path(__file__).resolve().parents[2] / "scenarios" / "ten_day_eruption.toml"

H0, MU = 2.0, 1.0e4  # m, Pa s
BOX = {"shape": "box", "x_min": 40.0, "x_max": 60.0, "y_min": 40.0, "y_max": 60.0, "thickness": H0}

#: Cases an integrator cannot pass (conftest.py): strict xfails with the measured figure.
INTEGRATOR_XFAIL = {
    ("test_steps_respect_their_limits_and_are_counted", "picard"): (
        "the implicit steps are chosen by its accuracy controller, not by the explicit limits "
        "these counters count: 0 diffusive, 0 advective and 1 capped of 8 steps"
    ),
    ("test_step_collapse_stops_with_where_and_why[implied-floor]", "picard"): (
        "no collapse: the implicit steps are accurate above the implied floor of the explicit "
        "limit, so the case's premise does not hold for this integrator (as for the Newton step)"
    ),
    ("test_steps_respect_their_limits_and_are_counted", "implicit"): (
        "the implicit steps are chosen by its accuracy controller, not by the explicit limits "
        "these counters count: 0 diffusive, 0 advective and 1 capped of 9 steps (its own "
        "counters are the extra implicit_steps and dt_over_explicit)"
    ),
    ("test_step_collapse_stops_with_where_and_why[implied-floor]", "implicit"): (
        "no collapse: the implied floor, 1e-6 C_diff l0^2 / D(h_ref) = 3.1 s, is a floor for the "
        "explicit limit; the implicit steps are accurate above it (9 steps for the 600 s), so "
        "the case's premise, a floor above what the scene needs, does not hold for this "
        "integrator"
    ),
}


def _spreading(integrator, duration=600.0, **numerics):
    return scene(
        duration=duration,
        integrator=integrator,
        terrain={"kind": "flat", "shape": [21, 21], "spacing": 5.0},
        lava={"viscosity": MU},
        initial=BOX,
        numerics={"particle_spacing": 2.5, **numerics},
    )


@pytest.mark.timeout(600)
def test_steps_respect_their_limits_and_are_counted(integrator, report):
    """A 2 m thick body spreading on flat ground for 600 s: every step is no longer than its
    diffusive and advective limits (the watch, every step), the counters account for every step
    (diffusive + advective + capped = steps), and, as for any lava flow (``docs/physics.md``),
    the diffusive limit chooses almost all of them (90 % or more), each within 1e-9 of it.

    Bound: the lubrication speed of a column of ``1.25 h0`` on a vertical surface (the body's
    walls at release), 5.1 m/s; ``h <= 1.25 h0`` (maximum principle plus the SPH margin).
    Measured: 0.61 m/s, 2.03 m; 63 of 64 steps diffusion-limited, the last one capped.
    """
    ds, watch = run_case(
        _spreading(integrator),
        speed_bound=lubrication_speed(1.25 * H0, 1.0, MU),
        thickness_bound=1.25 * H0,
    )
    c = watch.solver.counters
    report(
        f"{watch.summary()}; counters: {c.n_diffusive_limited} diffusive, "
        f"{c.n_advective_limited} advective, {c.n_capped} capped of {c.n_steps} steps"
    )
    assert c.n_diffusive_limited + c.n_advective_limited + c.n_capped == c.n_steps == watch.n_steps
    assert c.n_diffusive_limited >= 0.9 * c.n_steps
    assert watch.n_dt_checked == watch.n_steps
    assert 1.0 - 1e-9 <= watch.max_dt_over_diffusive_limit <= 1.0 + 1e-9


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    "numerics",
    [
        pytest.param({"min_dt": 100.0}, id="min-dt"),
        # the floor the scene implies, 1e-6 C_diff l0^2 / D(h_ref), with h_ref = 1 cm for a 2 m
        # body: the floor (3.1 s) lies above the diffusive limit the body needs (0.4 s)
        pytest.param({"particle_thickness": 0.01}, id="implied-floor"),
    ],
)
def test_step_collapse_stops_with_where_and_why(numerics, integrator):
    """A floor above what the scene needs: the run stops at its first step with a SolverError
    naming the time, the limit that collapsed, the particle's position (inside the body), its
    thickness and speed, and what to change. For the implicit integrator the limit is its
    accuracy controller's: the message names the time, the floor and the step's local error
    (a property of the whole lava, not of one particle)."""
    sc = _spreading(integrator, **numerics)
    try:
        lh.simulate(sc)
    except lh.SolverError as exc:
        message = str(exc)
    else:
        raise AssertionError("the run finished: no SolverError for the floor")
    assert "time step collapsed" in message
    assert re.search(r"floor \d\.\d+e[+-]\d+ s", message)
    assert re.search(r"at t = 0 s", message)
    assert "min_dt" in message
    if integrator in ("implicit", "picard"):
        assert re.search(r"local error of [\d.e+-]+ of the volume, above the bound", message)
        return
    assert "diffusive limit" in message
    where = re.search(
        r"particle \((-?[\d.]+), (-?[\d.]+)\) m with thickness ([\d.e+-]+) m", message
    )
    assert where, message
    x, y, h = (float(v) for v in where.groups())
    assert BOX["x_min"] <= x <= BOX["x_max"] and BOX["y_min"] <= y <= BOX["y_max"]
    assert 0.0 < h <= 1.25 * H0
    assert re.search(r"speed [\d.e+-]+ m/s", message)


#: The crater of :func:`test_a_ponding_crater_steps_at_its_own_diffusive_limit`: rim radius (m),
#: depth (m) and the vent's rate (m3/s).
CRATER_RADIUS, CRATER_DEPTH, CRATER_RATE = 60.0, 15.0, 20.0
#: ``C_diff`` and ``eta`` of the pond's reference step count: the defaults its bound was
#: measured with, fixed here so that a change of either default is judged like any other.
POND_C_DIFF, POND_ETA = 0.1, 2.0


@pytest.mark.timeout(600)
def test_a_ponding_crater_steps_at_its_own_diffusive_limit(report):
    """Hot lava ponding in a crater, as in the ten-day scene with the well-mixed heat model from
    day 4.5 on, with that scene's lava, effects and particle spacing, explicit Euler (the
    reference) and every other setting at its default: the step count stays within 1.5 times
    the pond's own diffusive limit.

    A vent on the floor of a paraboloid crater (rim radius ``R`` 60 m, depth ``d`` 15 m) erupts
    ``q`` = 20 m3/s for 600 s. The pond, level, is ``h(t) = sqrt(2 d q t / (pi R^2))`` deep (the
    paraboloid's volume ``pi R^2 h^2 / (2 d)``), 5.6 m at the end, like the ten-day scene's
    crater pond (3.8-6.3 m at 1 135 C, whose steps fell to 0.001-0.009 s). At its deepest
    particle the explicit limit is ``C_diff l^2 / D`` with ``l = eta sqrt(V / h)`` and
    ``D = rho g h^3 / (3 mu)``, i.e. ``K / h^4`` with ``K = 3 C_diff eta^2 V mu / (rho g)``, so the
    pond needs ``N_ref = int h^4 / K dt = (2 d q / (pi R^2))^2 T^3 / (3 K)`` steps at the
    eruption viscosity (cooling only thickens the lava and lengthens the steps), with
    ``C_diff = 0.1`` and ``eta = 2`` (:data:`POND_C_DIFF`, :data:`POND_ETA`). Measured: 0.93
    ``N_ref`` (30 848 steps) with the scene's crust and latent heat; with the well-mixed heat
    model 0.90 (29 908 steps), and 0.85-1.06 with the spiky gradient, the push at
    0.45, 0.9 or none, without the well-balanced term or the gradient correction; 1.65 with
    ``c_diff = 0.05`` (54 769 steps). A default that makes this pond half as stiff again as its
    own physics fails here.
    """
    shipped = tomllib.loads(TEN_DAYS.read_text())
    duration = 600.0
    sc = scene(
        duration=duration,
        integrator="euler",  # the guard is on the explicit step, the reference
        terrain={"kind": "bowl", "shape": [25, 25], "spacing": 10.0, "depth": CRATER_DEPTH,
                 "radius": CRATER_RADIUS},
        lava=shipped["lava"],
        vents=[{"x": 120.0, "y": 120.0, "radius": 15.0,
                "effusion_curve": [[0.0, CRATER_RATE], [duration, CRATER_RATE]]}],
        physics=shipped["physics"],
        numerics={"particle_spacing": shipped["numerics"]["particle_spacing"]},
    )  # fmt: skip
    s, _, _ = build_solver(sc)
    s.prepare()
    s.advance(duration)
    assert s.t == pytest.approx(duration)
    assert s.outflow_volume == 0.0
    lava = s.lava
    k = 3.0 * POND_C_DIFF * POND_ETA**2 * s.numerics.particle_volume * lava.viscosity
    k /= lava.density * lava.gravity
    rise = 2.0 * CRATER_DEPTH * CRATER_RATE / (math.pi * CRATER_RADIUS**2)
    n_ref = rise**2 * duration**3 / (3.0 * k)
    depth = math.sqrt(rise * duration)
    n_steps = s.counters.n_steps
    report(
        f"{n_steps} steps = {n_steps / n_ref:.2f} N_ref ({n_ref:.0f}); pond {depth:.2f} m deep, "
        f"thickest particle {s.thickness.max():.2f} m, last step {s.counters.dt_last:.2e} s"
    )
    # the pond is there: as deep as the crater's volume makes it
    assert s.thickness.max() == pytest.approx(depth, rel=0.15)
    assert n_steps <= 1.5 * n_ref
