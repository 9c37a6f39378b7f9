"""Hard case 8: a long run, 1e5 steps: no drift in the budget, no growth in the step time."""

import math

import numpy as np
import pytest
from stability_invariants import (
    physical_speed_bound,
    raster_relief,
    run_case,
    scene,
    steepest_slope,
    terrain_grid,
    vent_thickness,
)

RATE, MU, RADIUS = 0.2, 1.0e3, 1.5  # m3 s-1, Pa s, m
RECORD = 100.0  # s, [output] record_interval
DT = 0.2  # s: [numerics] max_dt, below the scene's own limits, so the step count is exact
WARM_UP = 1500  # steps (300 s): loading the compiled kernels and filling the slope (200 s)


@pytest.mark.timeout(600)
@pytest.mark.parametrize(
    "n_steps",
    [pytest.param(10_000, id="ci"), pytest.param(100_000, id="full", marks=pytest.mark.slow)],
)
def test_long_run_without_drift(n_steps, integrator, report):
    """A 0.2 m3/s vent on a small 20 degree slope (4 x 8 cells of 2.5 m) whose lava leaves by the
    downhill edge: after about 200 s the slope holds a steady 75 particles, each emitted, carried
    down and removed as outflow, so that the budget adds up thousands of emissions and removals
    while the work per step stays the same.

    Bound: :func:`vent_thickness` times 1.5, 0.75 m; the speed at most
    :func:`physical_speed_bound` of that column over the slope's relief, 4.7 m/s.

    The time step is checked against its limits on every tenth step (the other invariants on
    every step).

    Case check. Budget: exact to 1e-12 at every step (the watch), and at the end the emitted
    volume is a whole number of particles and the outflow is too, to 1e-9 particle. Step time:
    the mean CPU time of a step (the process's, all its threads: a wall time also counts the
    time other jobs on the machine take) over the last 10 % of the run is less than twice that
    over the first 10 % (after a warm-up of 1500 steps, 300 s, while the slope fills) -- a
    behaviour check with a generous factor, not a speed assertion; the two windows' mean
    particle counts are reported and must be within 20 % of each other (the same work per
    step).
    """
    sc = scene(
        duration=n_steps * DT,
        integrator=integrator,
        terrain={"kind": "plane", "shape": [5, 9], "spacing": 2.5, "slope_deg": 20.0},
        lava={"viscosity": MU},
        vents=[{"x": 3.0, "y": 5.0, "radius": RADIUS, "effusion_rate": RATE}],
        numerics={"particle_spacing": 1.0, "max_dt": DT},
        output={"record_interval": RECORD},
    )
    grid = terrain_grid(sc)
    low, high = raster_relief(grid)
    h_max = 1.5 * vent_thickness(RATE, MU, RADIUS, math.hypot(20.0, 10.0), steepest_slope(grid))
    bound = physical_speed_bound(h_max, MU, high - low)
    landings = int(n_steps * DT / RECORD) + 1  # a short step lands on each recording time
    ds, watch = run_case(
        sc,
        speed_bound=bound,
        thickness_bound=h_max,
        max_steps=n_steps + landings + 10,
        why="(physical_speed_bound)",
        check_every=10,
    )
    s = watch.solver
    # the first steps, before any particle, are the vent's emission time (2 s), not max_dt
    assert abs(watch.n_steps - n_steps) <= landings + 10
    v_p = s.numerics.particle_volume
    emitted, removed = s.emitted_volume / v_p, s.outflow_volume / v_p
    assert emitted == pytest.approx(round(emitted), abs=1e-9)
    assert removed == pytest.approx(round(removed), abs=1e-9)
    assert round(emitted) - round(removed) == s.n
    cpu = np.asarray(watch.step_cpu[WARM_UP:])
    count = np.asarray(watch.step_particles[WARM_UP:])
    k = len(cpu) // 10
    first, last = float(cpu[:k].mean()), float(cpu[-k:].mean())
    n_first, n_last = float(count[:k].mean()), float(count[-k:].mean())
    report(
        f"{watch.summary()}; {round(emitted)} particles emitted, {round(removed)} removed, "
        f"{s.n} active; step CPU time first 10 % {first * 1e6:.0f} us ({n_first:.0f} particles), "
        f"last 10 % {last * 1e6:.0f} us ({n_last:.0f} particles), x {last / first:.2f}"
    )
    assert abs(n_last - n_first) <= 0.2 * n_first
    assert s.outflow_volume > 0.5 * s.emitted_volume
    assert last < 2.0 * first
