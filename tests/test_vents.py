"""Tests of lavahazard.vents: effusion curves, particle emission and placement, lattices.

Expected volumes are hand-computed areas under piecewise-linear curves (triangles and
rectangles) or scipy quadrature of ``np.interp``; particle counts follow from the volume;
placement is checked geometrically (disc, capsule) and by nearest-neighbour distances
measured with scipy's cKDTree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate
from scipy.spatial import cKDTree

from lavahazard.vents import Vent, VentEmitter, lattice_in_box, lattice_in_cylinder

# Q: 0 -> 100 m3/s over 10 s, 100 until 30 s, back to 0 at 40 s. Total 500 + 2000 + 500.
CURVE = [(0.0, 0.0), (10.0, 100.0), (30.0, 100.0), (40.0, 0.0)]


@pytest.mark.parametrize(
    ("t0", "t1", "expected"),
    [
        (0.0, 40.0, 3000.0),
        (-100.0, 1e6, 3000.0),  # nothing before the first point or after the last
        (0.0, 10.0, 500.0),  # rising triangle
        (0.0, 5.0, 125.0),  # 0.5 * 5 s * 50 m3/s
        (5.0, 35.0, 2750.0),  # 3000 - 125 - 125
        (12.0, 13.0, 100.0),  # plateau
        (8.0, 12.0, 0.5 * (80.0 + 100.0) * 2.0 + 200.0),  # across a knot
        (35.0, 40.0, 125.0),  # falling triangle
        (40.0, 50.0, 0.0),
        (-5.0, 0.0, 0.0),
    ],
)
def test_volume_between_piecewise_linear_hand_values(t0, t1, expected):
    v = Vent.from_curve(0.0, 0.0, 1.0, CURVE)
    assert v.volume_between(t0, t1) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_curve_starting_later_and_rate_values():
    v = Vent.from_curve(0.0, 0.0, 1.0, [(100.0, 4.0), (200.0, 4.0)])
    assert v.volume_between(0.0, 150.0) == pytest.approx(200.0)
    assert v.rate(50.0) == 0.0 and v.rate(150.0) == 4.0 and v.rate(250.0) == 0.0
    assert v.erupts_after(150.0) and not v.erupts_after(200.0)


def test_constant_rate():
    v = Vent.constant(1.0, 2.0, 3.0, 2.5)
    assert v.volume_between(0.0, 10.0) == pytest.approx(25.0, rel=1e-15)
    assert v.volume_between(-10.0, 4.0) == pytest.approx(10.0, rel=1e-15)  # from t = 0 only
    assert v.volume_between(1e6, 1e6 + 2.0) == pytest.approx(5.0, rel=1e-9)
    assert v.rate(-1.0) == 0.0 and v.rate(7.0) == 2.5
    assert v.erupts_after(1e9)
    assert not Vent.constant(0.0, 0.0, 1.0, 0.0).erupts_after(0.0)


@st.composite
def curves(draw):
    n = draw(st.integers(2, 8))
    gaps = draw(st.lists(st.floats(0.1, 50.0), min_size=n, max_size=n))
    times = np.cumsum(gaps) - gaps[0] + draw(st.floats(0.0, 20.0))
    rates = draw(st.lists(st.floats(0.0, 500.0), min_size=n, max_size=n))
    return list(zip(times.tolist(), rates, strict=True))


@settings(max_examples=100, deadline=None)
@given(curves(), st.floats(-20.0, 400.0), st.floats(0.0, 400.0))
def test_volume_between_is_the_integral_of_the_rate(curve, t0, span):
    v = Vent.from_curve(0.0, 0.0, 1.0, curve)
    t1 = t0 + span
    times, rates = np.array(curve).T
    knots = [t for t in times if t0 < t < t1]
    ref, _ = integrate.quad(
        lambda t: np.interp(t, times, rates, left=0.0, right=0.0), t0, t1, points=knots or None,
        limit=200, epsabs=1e-10, epsrel=1e-12,
    )  # fmt: skip
    assert v.volume_between(t0, t1) == pytest.approx(ref, rel=1e-9, abs=1e-7)


def test_step_in_the_curve():
    # A repeated time is a step in Q: the volume across it must not divide 0 by 0 (a NaN
    # volume, and erupts_after() False while the vent erupts).
    v = Vent.from_curve(0.0, 0.0, 1.0, [(0.0, 10.0), (10.0, 10.0), (10.0, 0.0), (20.0, 0.0)])
    assert v.volume_between(0.0, 15.0) == pytest.approx(100.0, rel=1e-14)
    assert v.volume_between(5.0, 10.0) == pytest.approx(50.0, rel=1e-14)
    up = Vent.from_curve(0.0, 0.0, 1.0, [(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (20.0, 4.0)])
    assert up.volume_between(0.0, 20.0) == pytest.approx(40.0, rel=1e-14)
    assert up.erupts_after(5.0)


@pytest.mark.parametrize(
    ("t0", "volume", "expected"),
    [
        (0.0, 125.0, 5.0),  # the rising triangle: 0.5 * 10 m3/s2 * s^2 = 125 at s = 5
        (0.0, 500.0, 10.0),  # to the knot
        (0.0, 700.0, 12.0),  # the triangle and 2 s of plateau
        (-100.0, 125.0, 105.0),  # nothing erupts before the first point
        (35.0, 125.0, 5.0),  # the falling triangle to its end
        (35.0, 93.75, 2.5),  # 50 * 2.5 - 0.5 * 10 * 2.5^2 on the falling side
        (0.0, 3000.0, 40.0),  # the whole curve
        (0.0, 3000.1, math.inf),  # more than it ever gives
        (12.0, 0.0, 0.0),
    ],
)
def test_time_to_volume_hand_values(t0, volume, expected):
    v = Vent.from_curve(0.0, 0.0, 1.0, CURVE)
    assert v.time_to_volume(t0, volume) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_time_to_volume_of_a_constant_rate_and_a_step():
    c = Vent.constant(0.0, 0.0, 1.0, 2.5)
    assert c.time_to_volume(3.0, 10.0) == pytest.approx(4.0, rel=1e-15)
    assert c.time_to_volume(-2.0, 10.0) == pytest.approx(6.0, rel=1e-15)  # from t = 0 only
    assert Vent.constant(0.0, 0.0, 1.0, 0.0).time_to_volume(0.0, 1.0) == math.inf
    up = Vent.from_curve(0.0, 0.0, 1.0, [(0.0, 0.0), (10.0, 0.0), (10.0, 4.0), (20.0, 4.0)])
    assert up.time_to_volume(0.0, 8.0) == pytest.approx(12.0, rel=1e-14)


@settings(max_examples=100, deadline=None)
@given(curves(), st.floats(-20.0, 300.0), st.floats(1e-3, 1.0))
def test_time_to_volume_inverts_volume_between(curve, t0, share):
    # the time found erupts the volume asked, and no shorter time does
    v = Vent.from_curve(0.0, 0.0, 1.0, curve)
    left = v.volume_between(t0, np.inf)
    volume = share * left
    dt = v.time_to_volume(t0, volume)
    if left <= 0.0:
        assert dt == 0.0
        return
    assert math.isfinite(dt)
    assert v.volume_between(t0, t0 + dt) == pytest.approx(volume, rel=1e-9, abs=1e-9)
    assert v.volume_between(t0, t0 + 0.999 * dt) < volume or dt == 0.0


# --- emission counts -----------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0.01, 50.0),
    st.floats(0.1, 20.0),
    st.lists(st.floats(1e-3, 5.0), min_size=1, max_size=60),
)
def test_emitter_emits_whole_particles_and_keeps_the_rest(rate, vp, dts):
    v = Vent.constant(0.0, 0.0, 5.0, rate)
    em = VentEmitter([v], vp, 1.0, seed=1)
    t = 0.0
    n_total = 0
    x = np.empty(0)
    y = np.empty(0)
    for dt in dts:
        nx, ny = em.emit(t, t + dt, x, y)
        assert nx.shape == ny.shape
        n_total += nx.size
        x, y = np.r_[x, nx], np.r_[y, ny]
        t += dt
        # owed volume is less than one particle and never (beyond round-off) negative
        assert -1e-12 * vp <= em.backlog[0] < vp
    total = rate * t
    assert em.requested[0] == pytest.approx(total, rel=1e-12)
    assert n_total * vp + em.backlog[0] == pytest.approx(total, rel=1e-12, abs=1e-12)
    exact = total / vp
    if abs(exact - round(exact)) > 1e-9 * max(exact, 1.0):  # away from a float tie
        assert n_total == math.floor(exact)


def test_emitter_exact_count_hand_value():
    # 3 m3/s for 10 s in 0.1 s steps = 30 m3; particles of 4 m3 -> 7 particles, 2 m3 owed
    em = VentEmitter([Vent.constant(0.0, 0.0, 5.0, 3.0)], 4.0, 1.0, seed=0)
    n = sum(em.emit(k * 0.1, (k + 1) * 0.1, np.empty(0), np.empty(0))[0].size for k in range(100))
    assert n == 7
    assert em.backlog[0] == pytest.approx(2.0, rel=1e-9)


def test_each_vent_keeps_its_own_backlog():
    a = Vent.constant(0.0, 0.0, 1.0, 1.0)
    b = Vent.constant(50.0, 0.0, 1.0, 2.5)
    em = VentEmitter([a, b], 1.0, 0.5, seed=0)
    x, _ = em.emit(0.0, 3.2, np.empty(0), np.empty(0))
    assert x.size == 3 + 8
    assert (x < 25.0).sum() == 3 and (x > 25.0).sum() == 8
    np.testing.assert_allclose(em.backlog, [0.2, 0.0], atol=1e-12)


# --- placement ------------------------------------------------------------------------


def test_new_particles_inside_the_disc():
    v = Vent.constant(10.0, -4.0, 6.0, 1.0)
    x, y = VentEmitter([v], 1.0, 1.0, seed=3).emit(0.0, 300.0, np.empty(0), np.empty(0))
    assert x.size == 300
    assert np.all(np.hypot(x - 10.0, y + 4.0) <= 6.0)
    # they fill it, not a corner of it: each quadrant holds about a quarter
    q = np.histogram2d(x - 10.0, y + 4.0, bins=[[-6, 0, 6], [-6, 0, 6]])[0]
    assert q.min() > 0.15 * x.size


def test_new_particles_inside_the_fissure_capsule():
    # segment (0, 0) -> (30, 10), half-width 2: distance to the segment <= 2
    v = Vent.constant(0.0, 0.0, 2.0, 1.0, x2=30.0, y2=10.0)
    assert v.is_fissure
    x, y = VentEmitter([v], 1.0, 1.0, seed=4).emit(0.0, 200.0, np.empty(0), np.empty(0))
    ax, ay = 30.0, 10.0
    s = np.clip((x * ax + y * ay) / (ax * ax + ay * ay), 0.0, 1.0)
    dist = np.hypot(x - s * ax, y - s * ay)
    assert np.all(dist <= 2.0 + 1e-12)
    # spread along the whole fissure
    assert s.min() < 0.1 and s.max() > 0.9
    assert v.reach() == (-2.0, 32.0, -2.0, 12.0)


def nearest_distance(x, y):
    d, _ = cKDTree(np.column_stack([x, y])).query(np.column_stack([x, y]), k=2)
    return d[:, 1]


# Measured on an empty disc vent of radius 10 s with 16 candidates (seeds 0-9):
# the smallest nearest-neighbour distance is >= 0.75 s up to half the disc's capacity
# (pi R^2 / s^2 particles) and >= 0.50 s when filled to capacity. Uniform random placement
# (one candidate) puts particles within ~0.05 s of each other already at a tenth of it.
@pytest.mark.parametrize(("fill", "bound"), [(0.25, 1.0), (0.5, 0.7), (1.0, 0.45)])
def test_best_candidate_keeps_particles_apart_while_there_is_room(fill, bound):
    s = 2.0
    radius = 10.0 * s
    n = int(fill * math.pi * radius**2 / s**2)
    worst = np.inf
    for seed in range(10):
        em = VentEmitter([Vent.constant(0.0, 0.0, radius, 1.0)], 1.0, s, seed=seed)
        x, y = em.emit(0.0, n + 0.5, np.empty(0), np.empty(0))
        assert x.size == n
        worst = min(worst, nearest_distance(x, y).min() / s)
    assert worst >= bound


def test_random_placement_is_worse():
    s = 2.0
    radius = 10.0 * s
    n = int(0.1 * math.pi * radius**2 / s**2)
    em = VentEmitter([Vent.constant(0.0, 0.0, radius, 1.0)], 1.0, s, seed=0, n_candidates=1)
    x, y = em.emit(0.0, n + 0.5, np.empty(0), np.empty(0))
    best = VentEmitter([Vent.constant(0.0, 0.0, radius, 1.0)], 1.0, s, seed=0)
    bx, by = best.emit(0.0, n + 0.5, np.empty(0), np.empty(0))
    assert nearest_distance(x, y).min() < 0.5 * nearest_distance(bx, by).min()


def test_incremental_emission_avoids_existing_particles():
    # one particle per call, the previous ones passed back in as the flow's particles
    s = 2.0
    radius = 10.0 * s
    em = VentEmitter([Vent.constant(0.0, 0.0, radius, 1.0)], 1.0, s, seed=0)
    x = np.empty(0)
    y = np.empty(0)
    for k in range(150):
        nx, ny = em.emit(float(k), k + 1.0, x, y)
        x, y = np.r_[x, nx], np.r_[y, ny]
    assert x.size == 150
    assert nearest_distance(x, y).min() >= 0.7 * s


def test_emission_is_reproducible_with_a_seed():
    v = Vent.constant(0.0, 0.0, 5.0, 1.0)
    a = VentEmitter([v], 1.0, 1.0, seed=42).emit(0.0, 20.0, np.empty(0), np.empty(0))
    b = VentEmitter([v], 1.0, 1.0, seed=42).emit(0.0, 20.0, np.empty(0), np.empty(0))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_active():
    em = VentEmitter([Vent.from_curve(0.0, 0.0, 1.0, CURVE)], 1.0, 1.0)
    assert em.active(0.0) and em.active(39.0) and not em.active(40.0)


# --- initial lattices -----------------------------------------------------------------


def test_lattice_in_cylinder():
    x, y = lattice_in_cylinder(5.0, -3.0, 20.0, 2.0)
    assert np.all(np.hypot(x - 5.0, y + 3.0) <= 20.0)
    assert x.size == pytest.approx(math.pi * 20.0**2 / 2.0**2, rel=0.03)
    np.testing.assert_allclose(nearest_distance(x, y), 2.0, rtol=1e-12)


def test_lattice_in_box():
    x, y = lattice_in_box(0.0, 10.0, 0.0, 4.0, 1.0)
    assert x.size == 40
    assert x.min() == pytest.approx(0.5) and x.max() == pytest.approx(9.5)
    assert y.min() == pytest.approx(0.5) and y.max() == pytest.approx(3.5)
