"""The implicit (Stokes-limit) integrator against Huppert (1982), and at absurd step sizes.

The grid solve's cases run with each of its steps (``[numerics] implicit_step``): SDIRK2 with
Newton stages and the linearly implicit Picard step.
"""

import dataclasses
import functools
from pathlib import Path

import numpy as np
import pytest

import lavahazard as lh
from lavahazard import analytical as an
from lavahazard.errors import LavaHazardWarning
from lavahazard.simulation import build_solver

ROOT = Path(__file__).resolve().parents[2]
TIMES = (600.0, 1800.0, 3600.0)
STEPS = ("newton", "picard")


def _expected_failure(*values, reason):
    """A parameter set that fails its assertion, as a strict expected failure with the reason."""
    return pytest.param(
        *values, marks=pytest.mark.xfail(strict=True, raises=AssertionError, reason=reason)
    )


def _steps(**reasons):
    """:data:`STEPS` as parameters, each step named in ``reasons`` an expected failure."""
    return [_expected_failure(s, reason=reasons[s]) if s in reasons else s for s in STEPS]


def _run(case, spacing, *extra, step="newton"):
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / f"huppert_{case}.toml")
    sc = sc.with_overrides([
        f"numerics.particle_spacing={spacing}", "numerics.integrator=implicit",
        f"numerics.implicit_step={step}", *extra,
    ])  # fmt: skip
    return sc, lh.simulate(sc)


def _check_constant_volume(sc, ds):
    """Moment fronts within 3 % of Huppert's, the budget exact, every solve converged."""
    volume = np.pi * 50.0**2 * 5.0
    exact = an.constant_volume_front(np.array(TIMES), volume, sc.lava.viscosity, sc.lava.density)
    for t, r_exact in zip(TIMES, exact):
        h = ds.lava_thickness_snapshots.sel(time=t).values
        r = an.moment_front(h, ds.x.values, ds.y.values, (200.0, 200.0), an.CONSTANT_VOLUME_MOMENT)
        assert r == pytest.approx(r_exact, rel=0.03), t
    assert ds.attrs["volume_error"] <= 1e-12
    assert ds.attrs["implicit_solve_max_residual"] <= 1e-6


@pytest.mark.parametrize("step", STEPS)
def test_implicit_constant_volume_front(step):
    """Measured: fronts +0.46 / +0.34 / +0.29 % (Newton, 16 steps), +0.07 / -0.14 / -0.20 %
    (Picard, 17 steps)."""
    sc, ds = _run("constant_volume", 4.0, step=step)
    _check_constant_volume(sc, ds)
    a = ds.attrs
    # far fewer steps than the explicit solver needs for the same case (606 at 4 m)
    assert a["n_steps"] < 100


@pytest.mark.parametrize(
    "step",
    _steps(
        picard="Picard step: the front -3.51 % of Huppert's (the reference -1.67 %, "
        "within the bound), but the centroid +1.63 % against the reference's -2.68 % "
        "(bound 1.5 %): the first-order step carries the current's bulk ahead of it (the transport "
        "without its sub-cell velocity: -1.38 % and +1.46 %)",
    ),
)
def test_grid_implicit_slope_current_keeps_pace_with_the_thin_layer_reference(step):
    """The accuracy sweep's inclined plane (a box on a 10-degree slope, 2 m) with the grid
    implicit step: front and centroid against the 1-D thin-layer solution (0.25 m cells).

    Measured: front -3.85 % and centroid -2.13 % of Huppert's similarity solution, the
    reference -1.67 % and -2.68 % (with the face mobility capped at the upwind cell's alone the
    current would be slow throughout: -5.2 % and -4.9 %). Of the front's 2.2 % lag behind the
    reference, 0.3 % is the grid's (the grid alone: -2.00 %) and the rest comes with the
    particles."""
    from lavahazard import accuracy_sweep as acc

    case = acc.InclinedPlane()
    ref = case.reference_errors()
    got, _ = acc.run_case(
        case, {"particle_spacing": 2.0, "integrator": "implicit", "implicit_step": step}
    )
    assert got["slope_front_err"] == pytest.approx(ref["slope_front_err"], abs=0.03)
    assert got["slope_centroid_err"] == pytest.approx(ref["slope_centroid_err"], abs=0.015)


def _ten_days(*overrides):
    """``scenarios/ten_day_eruption.toml`` with ``overrides``, no snapshots, simulated."""
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / "ten_day_eruption.toml")
    return lh.simulate(sc.with_overrides(["run.output_times=[]", *overrides]))


@pytest.mark.parametrize("step", STEPS)
def test_grid_implicit_on_the_ten_day_cone_at_5m(step):
    """The ten-day scene's first half hour with 5 m particles (steep flanks, cooling lava,
    steps of up to 180 s), where the Gauss-Seidel sweeps of one stage can fill a chain of dry
    cells on the flank (residual 0.7 -> 3e3) and Newton's iterates run away from there (heights
    to 1e183) unless the stage stops them: the run finishes, its lava budget exact."""
    ds = _ten_days("run.duration=1800", "numerics.integrator=implicit",
                   f"numerics.implicit_step={step}", "numerics.particle_spacing=5.0")  # fmt: skip
    a = ds.attrs
    assert a["simulated_time_s"] == pytest.approx(1800.0)
    assert a["volume_error"] <= 1e-12
    assert a["emitted_volume_m3"] > 1000.0
    for v in ("lava_thickness", "max_lava_thickness"):
        vals = ds[v].values
        assert np.all(np.isfinite(vals[~np.isnan(vals)]))
    # a flow on the cone's flank, not a tower on the vent: measured 1.76 m at its thickest
    assert np.nanmax(ds.max_lava_thickness.values) < 2.5


def _runout(ds, vent_x=2250.0, threshold=0.1):
    """Farthest reach east of the vent (m) of the nodes the lava covered above ``threshold``."""
    covered = ds.max_lava_thickness.values > threshold
    return float(ds.x.values[np.nonzero(covered.any(axis=0))[0].max()]) - vent_x


@functools.cache
def _cooling_runout(integrator, step="newton"):
    """Runout of six hours of the ten-day scene with cooling and solidification."""
    ds = _ten_days("run.duration=21600", f"numerics.integrator={integrator}",
                   f"numerics.implicit_step={step}",
                   'physics.effects=["cooling", "solidification"]')  # fmt: skip
    assert ds.attrs["volume_error"] <= 1e-12
    return _runout(ds)


@pytest.mark.parametrize("step", STEPS)
def test_grid_implicit_cooling_lava_runs_as_far_as_explicit(step):
    """Six hours of the ten-day scene with well-mixed cooling and solidification (constant
    viscosity, the scene's latent heat), 10 m particles: the flow's runout down the cone within
    15 % of explicit Euler's (the reference: steps of a second or less resolve the cooling as the
    lava thins).

    Measured: explicit 660 m, Newton 660 m, Picard 590 m. Each implicit step cools the particles
    at the thickness of its end: at the thickness of its start, a lobe thinning within steps of
    minutes cools too slowly (without the latent heat: 580 m against explicit Euler's 370 m)."""
    assert _cooling_runout("implicit", step) == pytest.approx(_cooling_runout("euler"), rel=0.15)


#: Why the Picard step's vent holds too much (its strict xfails below).
PICARD_NEW_PARTICLES = (
    "its new particles move from their vent points by a random share of the step's "
    "displacement there (GridStep.new_particles), and a flow diverging from a vent has little "
    "mean velocity over the vent's own cells; put where its solve carried the lava, as the "
    "Newton step's are, they hold -6 to -3 % at 2 to 8 m, but the default scene's hour then "
    "runs 550 m instead of 590 m (explicit Euler 650 m) and lava with cooling 560 m instead of "
    "590 m against Euler's 660 m"
)
#: Seeds of the vents' particle placement the vent checks average over: the lava near a vent
#: is a few particles' worth, and two seeds of one grid step differ by up to 14 % at 4 m.
VENT_SEEDS = (1, 2, 3)


@functools.cache
def _vent(spacing, duration, integrator, step="newton", seed=1):
    """Constant flux, 10 m3/s: the volume (m3) on the raster within 10 m of the vent and the
    largest thickness there (m)."""
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / "huppert_constant_flux.toml")
    sc = sc.with_overrides([
        f"run.duration={duration}", "run.output_times=[]",
        f"numerics.particle_spacing={spacing}", f"numerics.integrator={integrator}",
        f"numerics.implicit_step={step}", f"run.seed={seed}",
    ])  # fmt: skip
    ds = lh.simulate(sc)
    assert ds.attrs["volume_error"] <= 1e-12
    x, y = np.meshgrid(ds.x.values, ds.y.values)
    near = np.hypot(x - 250.0, y - 250.0) <= 10.0
    h = ds.lava_thickness.values[near]
    return float(h.sum()) * 2.5**2, float(h.max())


def _vent_mean(spacing, duration, integrator, step="newton"):
    """:func:`_vent` averaged over :data:`VENT_SEEDS`."""
    runs = [_vent(spacing, duration, integrator, step, seed) for seed in VENT_SEEDS]
    return tuple(float(np.mean(v)) for v in zip(*runs))


@pytest.mark.parametrize(
    ("spacing", "duration", "step"),
    [
        (2.0, 600.0, "newton"),
        (2.0, 600.0, "picard"),
        (4.0, 1800.0, "newton"),
        _expected_failure(
            4.0,
            1800.0,
            "picard",
            reason="Picard step at 4 m: 709 m3 within 10 m of the vent against explicit "
            "Euler's 629 m3 (+12.8 %, seeds 1-3: 679-758 m3): " + PICARD_NEW_PARTICLES,
        ),
        _expected_failure(
            8.0,
            1800.0,
            "newton",
            reason="Newton step at 8 m: 582 m3 within 10 m of the vent against explicit "
            "Euler's 690 m3 (-15.6 %, seeds 1-3: 563-609 m3); too little, not a pile: the "
            "solve's own cells, 8 m wide over a 5 m vent, hold about 520-540 m3 within 10 m at "
            "its last steps' ends (seed 1), and the particles follow them",
        ),
        _expected_failure(
            8.0,
            1800.0,
            "picard",
            reason="Picard step at 8 m: 868 m3 within 10 m of the vent against explicit "
            "Euler's 690 m3 (+25.8 %, seeds 1-3: 715-1 135 m3): " + PICARD_NEW_PARTICLES,
        ),
    ],
)
def test_grid_implicit_vent_holds_what_explicit_steps_hold(spacing, duration, step):
    """Constant flux, 10 m3/s: the lava within 10 m of the vent within 10 % of explicit Euler's,
    with no pile: the largest thickness there at most 1.5 times Euler's (the mean over three
    seeds of the vents' placement, each).

    Measured (``python benchmarks/implicit_vent.py``, ``docs/validation.md``), volume and
    largest thickness against explicit Euler's: Newton at 2 m (600 s) -0.2 %, 1.09 times, at
    4 m (1 800 s) +5.2 %, 1.29 times; Picard at 2 m -2.6 %, 1.28 times. Newton's new
    particles, moved from their vent points by a random share of the step's displacement as
    Picard's are, piled up: at 4 m +25 % and 2.1 times Euler's largest thickness (seeds 1-5).
    """
    held, highest = _vent_mean(spacing, duration, "implicit", step)
    held_euler, highest_euler = _vent_mean(spacing, duration, "euler")
    assert held == pytest.approx(held_euler, rel=0.10)
    assert highest <= 1.5 * highest_euler


@pytest.mark.parametrize(
    "step",
    _steps(
        picard="Picard step: median step 18.8 min l^2/D, below 20 (the first-order "
        "estimate is larger than SDIRK2's at the same step)",
    ),
)
def test_grid_implicit_constant_volume_at_2m_takes_long_steps(step):
    """The grid solve at 2 m (default tolerance 0.1): fronts within 3 % (measured +0.26 / +0.03
    / -0.88 %) with a median step 21.5 times min l^2/D over the uncapped steps (27 times the
    explicit scheme's measured stability limit 0.8 l^2/D; 86 times the issue's l^2/(4D)); the
    50-fold target over the measured limit is reached only below 2 m (docs/performance.md)."""
    sc, ds = _run("constant_volume", 2.0, step=step)
    _check_constant_volume(sc, ds)
    a = ds.attrs
    assert a["implicit_step"] == step
    assert a["implicit_dt_over_explicit_limit_median"] >= 20.0
    assert a["n_steps"] < 30


def _check_constant_flux(sc, ds):
    """Moment fronts within 5 % of Huppert's, the budget exact."""
    moment = an.constant_flux_profile()[1]
    exact = an.constant_flux_front(np.array(TIMES), 10.0, sc.lava.viscosity, sc.lava.density)
    for t, r_exact in zip(TIMES, exact):
        h = ds.lava_thickness_snapshots.sel(time=t).values
        r = an.moment_front(h, ds.x.values, ds.y.values, (250.0, 250.0), moment)
        assert r == pytest.approx(r_exact, rel=0.05), t
    assert ds.attrs["volume_error"] <= 1e-12


@pytest.mark.parametrize("step", STEPS)
def test_implicit_constant_flux_front(step):
    """Measured: Newton -0.12 / -0.01 / -0.12 %, 23 steps; Picard +2.16 / +2.18 / +2.19 %, 34
    steps (docs/validation.md). The Newton step was 19.3 % ahead at 600 s while it trusted the
    explicit limit of the empty scene's first, lone particle (lavahazard.grid_step)."""
    _check_constant_flux(*_run("constant_flux", 4.0, step=step))


#: The explicit scheme's measured stability limit, in units of min l^2/D (docs/performance.md).
EXPLICIT_STABLE = 0.8


@pytest.mark.parametrize(
    ("case", "spacing", "step"),
    [
        ("constant_volume", 1.0, "newton"),
        ("constant_flux", 2.0, "newton"),
        _expected_failure(
            "constant_volume",
            1.0,
            "picard",
            reason="Picard step at 1 m: the 600 s front 95.2 m against Huppert's 102.4 m "
            "(-7.1 %, bound 3 %)",
        ),
        ("constant_flux", 2.0, "picard"),
    ],
)
def test_grid_implicit_steps_are_50_times_the_explicit_limit(case, spacing, step):
    """Issue 6's first acceptance: both validations within their tolerances with a median step
    at least 50 times the explicit scheme's measured stability limit (0.8 min l^2/D), over the
    steps not cut by an output time. Measured (benchmarks/implicit_huppert.py): constant volume
    at 1 m, 76.9 min l^2/D (96 limits), fronts +0.19 / -0.17 / -0.31 %, 20 steps, 102-128 s here;
    constant flux at 2 m, 159 (199 limits), +0.27 / +0.48 / +0.19 %, 32 steps, 30 s. The ratio
    grows as 1/l^2: at 2 m the constant-volume release reaches 27 limits only (its last steps
    are as long as the output intervals)."""
    sc, ds = _run(case, spacing, step=step)
    check = _check_constant_volume if case == "constant_volume" else _check_constant_flux
    check(sc, ds)
    assert ds.attrs["implicit_dt_over_explicit_limit_median"] >= 50.0 * EXPLICIT_STABLE


@pytest.mark.parametrize("step", STEPS)
@pytest.mark.parametrize("dt", [600.0, 3600.0])
def test_grid_implicit_is_stable_for_absurd_steps(dt, step):
    """The grid solve forced to trial steps of 600 s and 3600 s (10^2-10^4 times the explicit
    limit) with its error controller switched off: every step is finite, the budget exact,
    nothing leaves the raster, and the lava spreads no further than physics allows (the exact
    front is 128 m at 3600 s; a step that long cannot be accurate, but it must be safe)."""
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / "huppert_constant_volume.toml").with_overrides(
        ["numerics.particle_spacing=4.0", "numerics.integrator=implicit",
         f"numerics.implicit_step={step}"]
    )  # fmt: skip
    solver, _, _ = build_solver(sc)
    solver.numerics = dataclasses.replace(solver.numerics, implicit_tolerance=1e9)
    explicit = float(np.min(solver.smoothing**2 / solver.lava.diffusivity(solver.thickness)))
    assert dt / explicit > 1e2
    while solver.t < 3600.0 - 1e-9:
        solver.steps.grid.dt_next = dt
        solver.step(3600.0 - solver.t)
        for a in (solver.x, solver.y, solver.thickness, solver.ux, solver.uy):
            assert np.all(np.isfinite(a))
        assert solver.volume_error() <= 1e-12
    assert solver.counters.n_steps <= 3600.0 / dt + 1
    assert solver.outflow_volume == 0.0
    r2 = (
        np.sum(solver.volume * ((solver.x - 200.0) ** 2 + (solver.y - 200.0) ** 2))
        / solver.volume.sum()
    )
    r = np.sqrt(r2 / an.CONSTANT_VOLUME_MOMENT)
    assert 60.0 < r < 160.0


def _short(viscosity, integrator):
    sc = lh.Scenario.from_toml(ROOT / "scenarios" / "huppert_constant_volume.toml").with_overrides([
        "numerics.particle_spacing=4.0", f"numerics.integrator={integrator}",
        "run.duration=600", "run.output_times=[600.0]", f"lava.viscosity={viscosity}",
    ])  # fmt: skip
    return lh.simulate(sc)


def test_implicit_tracks_the_reduced_reynolds_number():
    """The lubrication advisory holds for the implicit integrator too: a lava ten thousand times
    more fluid than the release's (1 Pa s) gets it with the share of its volume above Re* = 1
    that the explicit solver finds (measured 10.3 % and 12.3 % over 600 s), and at 10^4 Pa s
    neither does (0 and 0.02 %). The implicit step's Re* is that of the grid's velocity at the
    step's end (lavahazard.grid_step): the largest, 0.64, is below the explicit
    solver's 4.95, which it finds at the 5 m cylinder's sharp edge at t = 0."""
    explicit = _short(1.0e4, "euler").attrs
    implicit = _short(1.0e4, "implicit").attrs
    assert "lubrication_advisory" not in implicit
    assert implicit["inertial_volume_share"] < 0.01
    assert 0.0 < implicit["max_reduced_reynolds"] <= explicit["max_reduced_reynolds"]
    with pytest.warns(LavaHazardWarning, match="add 'inertia'"):
        fluid = _short(1.0, "implicit").attrs
    assert "reduced Reynolds number" in fluid["lubrication_advisory"]
    with pytest.warns(LavaHazardWarning, match="add 'inertia'"):
        fluid_explicit = _short(1.0, "euler").attrs
    assert fluid["inertial_volume_share"] == pytest.approx(
        fluid_explicit["inertial_volume_share"], rel=0.2
    )


def _cone_foot(integrator, step="newton"):
    """Six hours of crusted lava down a small cone onto the plain at its foot.

    A 300 m cone, its foot 500 m from the summit, on a 1.6 km raster of 10 m cells; a vent
    100 m east of the summit erupts 5 m3/s after a half-hour ramp, with the ten-day scene's
    lava (10^3 Pa s at 1 150 C, tenfold per 58 K, solidus 980 C) and heat model (``cooling``,
    ``crust``, ``temperature_viscosity``, ``solidification``), 10 m particles. The flow runs
    down the flank and its cold front stalls where the flank meets the plain. Returns the
    largest SPH thickness (m) of a particle sampled every ten minutes, and the solver.
    """
    numerics = {"integrator": integrator, "particle_spacing": 10.0}
    if integrator == "implicit":
        numerics["implicit_step"] = step
    sc = lh.Scenario.from_dict({
        "run": {"duration": 21600.0, "output_times": []},
        "terrain": {"kind": "cone", "shape": [161, 161], "spacing": 10.0, "height": 300.0,
                    "base_radius": 500.0, "crater_radius": 20.0, "crater_depth": 5.0,
                    "n_gullies": 0, "roughness": 0.0},
        "lava": {"density": 2500.0, "viscosity": 1.0e3, "eruption_temperature": 1423.15,
                 "solidus_temperature": 1253.15, "viscosity_law": "exponential",
                 "viscosity_b": 0.04},
        "vents": [{"x": 900.0, "y": 800.0, "radius": 15.0,
                   "effusion_curve": [[0.0, 0.0], [1800.0, 5.0], [21600.0, 5.0]]}],
        "physics": {"effects": ["cooling", "crust", "temperature_viscosity", "solidification"]},
        "numerics": numerics,
    })  # fmt: skip
    s, _, _ = build_solver(sc)
    s.prepare()
    largest = 0.0
    for t in np.arange(600.0, 21600.0 + 1.0, 600.0):
        s.advance(t)
        largest = max(largest, float(s.thickness.max(initial=0.0)))
    assert s.t == pytest.approx(21600.0)
    assert s.volume_error() <= 1e-12
    return largest, s


@functools.cache
def _cone_foot_explicit():
    return _cone_foot("euler")[0]


@pytest.mark.parametrize("step", STEPS)
def test_grid_implicit_holds_no_column_at_a_cold_front_on_a_break_of_slope(step):
    """Where a cold front stalls at the foot of a cone, the grid step's particles stay as thin
    as explicit Euler's: their largest SPH thickness at most twice explicit Euler's.

    The grid step moves the particles with a velocity smooth over a cell; before its
    separation push was spaced by the grid's thickness, particles brought together stayed
    together and piled into columns there. Measured: explicit Euler 2.71 m; the Newton step
    3.61 m, the Picard step 4.27 m (7.12 m when every particle of a cell follows the map alike,
    without GridStep._own_mobility). The front reaches the foot: the lava
    lies beyond 520 m from the summit (measured 647-676 m).
    """
    largest, s = _cone_foot("implicit", step)
    assert np.hypot(s.x - 800.0, s.y - 800.0).max() > 520.0
    assert largest <= 2.0 * _cone_foot_explicit()


def test_picard_particles_hold_the_heights_the_grid_solved(monkeypatch):
    """Three days of the ten-day scene (the Picard step): after every step's move, the
    particles deposited on the grid (each over its kernel, as the next step deposits them)
    reach at most three times the largest height the step solved.

    Measured: at most 1.65 times (99th percentile 1.45). Following the
    corrector's own face volumes, which circulate round piles draining within a step, the
    particles gathered in crowds: up to 11.1 times (99th percentile 3.5) over the same three
    days, and deposits of 331 m in one 10 m cell over the ten days where the grid solved 31 m.
    """
    import lavahazard.lubrication_grid as lg
    from lavahazard.grid_step import GridStep

    sc = lh.Scenario.from_toml(ROOT / "scenarios" / "ten_day_eruption.toml").with_overrides(
        ["run.duration=259200", "run.output_times=[]"]
    )
    assert sc.numerics.implicit_step == "picard"
    ratios = []
    step = GridStep.step

    def stepped(self, s, dt_cap):
        res = step(self, s, dt_cap)
        op, h_end = res.supply[0], res.supply[3]
        g = op.grid
        # where the step moves the particles, before the separation push
        x, y = s.x + res.dt * res.ux, s.y + res.dt * res.uy
        rad = np.maximum(s.smoothing, g.dx)
        held = lg.deposit_kernel(x, y, rad, s.volume / g.dx**2, g.x0, g.y0, g.dx, *op.shape,
                                 np.zeros(op.shape))  # fmt: skip
        ratios.append(float(held.max()) / float(h_end.max()))
        return res

    monkeypatch.setattr(GridStep, "step", stepped)
    ds = lh.simulate(sc)
    assert ds.attrs["volume_error"] <= 1e-12
    assert len(ratios) > 500
    assert max(ratios) <= 3.0
