"""``benchmarks/footprint_frequencies.py``: seed ensembles of footprints, against hand counts."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "footprint_frequencies.py"


@pytest.fixture(scope="module")
def ff():
    spec = importlib.util.spec_from_file_location("footprint_frequencies", PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fp(*bits):
    return np.array([bits], dtype=bool)


def test_two_groups_against_hand_counts(ff):
    """Frequencies (1, 1/2, 0, 0) and (1/2, 1, 1, 0): sum min 1, sum max 3; no node is held by
    more than half of both groups' runs; run-against-run Jaccard indices by hand."""
    g1 = ("one", [_fp(1, 1, 0, 0), _fp(1, 0, 0, 0)])
    g2 = ("two", [_fp(1, 1, 1, 0), _fp(0, 1, 1, 0)])
    within1, within2, across = ff.compare([g1, g2])
    assert within1["within"] == [pytest.approx(1 / 2)]
    assert within2["within"] == [pytest.approx(2 / 3)]
    assert across["frequency_similarity"] == pytest.approx(1 / 3)
    assert across["majority_jaccard"] == 0.0  # {0} against {1, 2}
    assert across["all_runs_jaccard"] == 0.0
    assert across["across"] == pytest.approx([2 / 3, 1 / 3, 1 / 3, 0.0])


def test_groups_from_saved_footprints_by_seed(ff, tmp_path):
    """Keys ``integrator|days|seed`` of several files are grouped by spec and the seeds asked."""
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    np.savez(a, **{"implicit|10|1": _fp(1, 1), "implicit@5|10|1": _fp(1, 0)})
    np.savez(b, **{"implicit|10|2": _fp(0, 1)})
    runs = ff._load([a, b])
    groups = ff._groups(runs, ["implicit:1,2", "implicit@5:1"])
    assert [name for name, _ in groups] == ["implicit|10 seeds 1,2", "implicit@5|10 seeds 1"]
    assert [len(fps) for _, fps in groups] == [2, 1]
    # the same spec and seeds as the default grouping
    assert [len(fps) for _, fps in ff._groups(runs, None)] == [2, 1]
    with pytest.raises(SystemExit, match="no run of seed 3"):
        ff._groups(runs, ["implicit:1,3"])
    with pytest.raises(SystemExit, match="matches no runs"):
        ff._groups(runs, ["euler"])
