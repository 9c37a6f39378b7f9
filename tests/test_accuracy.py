"""The accuracy-vs-cost sweep's machinery, on tiny rows (the full sweep is docs/accuracy.md)."""

import csv
import math

import numpy as np
import pytest

from lavahazard import accuracy_sweep as acc
from lavahazard.analytical import level_crossing
from lavahazard.scenario import PRESETS, SCHEMA

TINY_CASES = (
    acc.ConstantVolume(radius=20.0, thickness=2.0, duration=60.0, size=100.0, spacing=5.0),
    acc.ConstantFlux(rate=2.0, vent_radius=4.0, duration=60.0, size=60.0, spacing=5.0),
    acc.InclinedPlane(length=20.0, thickness=1.0, width=40.0, duration=300.0, spacing=4.0),
)


def test_pareto_front_hand_example():
    # (cost, error): d is beaten by b; e ties b on cost and loses on error; f equals c
    # (neither dominates the other); g is the cheapest but the worst
    cost = [1.0, 2.0, 4.0, 3.0, 2.0, 4.0, 0.5]
    error = [0.30, 0.10, 0.05, 0.20, 0.15, 0.05, 0.90]
    front = acc.pareto_front(cost, error)
    assert front.tolist() == [True, True, True, False, False, True, True]


def test_pareto_front_single_point_and_dominated_chain():
    assert acc.pareto_front([3.0], [0.1]).tolist() == [True]
    assert acc.pareto_front([1.0, 2.0, 3.0], [0.1, 0.2, 0.3]).tolist() == [True, False, False]


def test_convergence_order_recovers_a_power_law():
    s = np.array([1.0, 2.0, 4.0, 8.0])
    assert acc.convergence_order(s, 0.01 * s**1.5) == pytest.approx(1.5)
    # the sign of the error does not matter
    assert acc.convergence_order(s, -0.01 * s**2) == pytest.approx(2.0)


def test_level_crossing_interpolates_the_last_downslope_crossing():
    x = np.arange(6.0)
    p = np.array([0.0, 1.0, 1.0, 0.8, 0.2, 0.0])
    assert level_crossing(x, p, 0.5) == pytest.approx(3.5)
    assert math.isnan(level_crossing(x, p, 2.0))
    assert level_crossing(x, np.ones(6), 0.5) == 5.0


def test_presets_fill_unset_keys_and_explicit_keys_win():
    case = TINY_CASES[0]
    assert SCHEMA["numerics"]["accuracy"].default == "balanced"
    for name, preset in PRESETS.items():
        nm = case.scenario({"accuracy": name}).numerics
        assert nm.accuracy == name
        for key, value in preset.items():
            assert getattr(nm, key) == value, (name, key)
    # an explicit key wins over the preset; the others still come from it
    fast = PRESETS["fast"]
    key = next(k for k, v in fast.items() if isinstance(v, float))
    nm = case.scenario({"accuracy": "fast", key: 0.123}).numerics
    assert getattr(nm, key) == 0.123
    for other, value in fast.items():
        if other != key:
            assert getattr(nm, other) == value
    # balanced is the schema's defaults: a scenario without the key runs it
    for key, value in PRESETS["balanced"].items():
        assert SCHEMA["numerics"][key].default == value


def test_tiny_sweep_writes_the_csv_and_the_plot(tmp_path):
    rows = [
        acc.Row("balanced", "baseline", {"particle_spacing": 6.0}),
        acc.Row("s=8", "spacing", {"particle_spacing": 8.0}),
        acc.Row("preset fast", "preset", {"particle_spacing": 6.0, "accuracy": "fast"}),
    ]
    res = acc.run_accuracy_sweep(
        tmp_path, rows=rows, cases=TINY_CASES, warm_up=False, reference_dx=1.0
    )
    assert [f.name for f in res.files] == ["accuracy_cost.csv", "accuracy_pareto.png"]
    assert (tmp_path / "accuracy_pareto.png").stat().st_size > 10_000
    with (tmp_path / "accuracy_cost.csv").open() as f:
        reader = csv.DictReader(f)
        table = list(reader)
    columns = list(acc.CSV_COLUMNS) + [
        f"{c.name}_{k}"
        for c in TINY_CASES
        for k in ("wall_time_s", "cpu_time_s", "n_steps", "particle_steps", "n_particles",
                  "outflow_fraction")
    ]  # fmt: skip
    assert reader.fieldnames == columns
    assert [r["name"] for r in table] == ["balanced", "s=8", "preset fast"]
    for r in table:
        assert r["status"] == "ok"
        errors = [float(r[m]) for m in acc.METRICS]
        assert all(math.isfinite(e) for e in errors)
        # the row's error is the RMS of its four signed errors (to the CSV's 6 digits)
        assert float(r["error"]) == pytest.approx(math.sqrt(np.mean(np.square(errors))), rel=1e-5)
        assert float(r["wall_time_s"]) > 0 and int(r["particle_steps"]) > 0
        assert r["pareto"] in ("True", "False")
    # the preset row reports the values the run used: the preset's
    assert table[2]["accuracy"] == "fast"
    assert float(table[2]["c_diff"]) == PRESETS["fast"]["c_diff"]
    assert float(table[0]["relative_error"]) == 1.0
    assert any(r["pareto"] == "True" for r in table)
    assert set(res.bias) == {*acc.METRICS, "slope_centroid_err"}
    assert "| preset fast | 6 |" in acc.summary_markdown(res)


def test_a_run_past_its_time_limit_fails_its_row_only():
    slow = acc.Row("slow", "x", {"particle_spacing": 4.0})
    # compiled first: with a fresh Numba cache the limit's alarms can fall in Numba's compiler,
    # which swallows them, and where this test is its worker's first to compile the explicit
    # loop the run ends within 0.1 s of the last alarm as "ok"
    acc.run_row(slow, TINY_CASES[:1])
    r = acc.run_row(slow, TINY_CASES[:1], time_limit=1e-3)
    assert r["status"].startswith("constant_volume: timeout")
    assert math.isnan(r["error"])
    results = [r, acc.run_row(acc.Row("ok", "baseline", {"particle_spacing": 8.0}), TINY_CASES[:1])]
    acc.finish_rows(results)
    assert [x["pareto"] for x in results] == [False, True]
