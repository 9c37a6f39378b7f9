"""A whole ten-day eruption of Piton de la Fournaise against its mapped flow (shared data).

``scenarios/piton_de_la_fournaise.toml``: the eruption's course and rates from the literature on
the volcano, DOWNFLOWGO's lava for these vents, nothing fitted to the outline
(``docs/validation.md``, "A whole eruption on a real volcano"). Skipped when the shared data
folder is absent (a fresh clone, CI).
"""

from pathlib import Path

import pytest

import lavahazard as lh

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data" / "piton_de_la_fournaise"
OUTLINE = SHARED / "example_lavaflow_outline.shp"

pytestmark = pytest.mark.skipif(
    not (SHARED / "srtm_48_17_utm.asc").is_file() or not OUTLINE.is_file(),
    reason=f"shared data absent: no Piton de la Fournaise DEM and outline in {SHARED}",
)

#: The mapped flow's reach east of its vents (m): the outline ends at x = 373 139 m, the vents
#: are at x = 369 059.9 m.
OUTLINE_REACH = 373139.0 - 369059.9
#: DOWNFLOWGO's cooling-limited runout for this vent at 10 m3/s and above, the distance to the
#: sea along its path (oryalava/DOWNFLOWGO, assets/outputs/vent_1/results_flowgo/).
FLOWGO_SEA = 7288.0


@pytest.fixture(scope="module")
def eruption():
    pytest.importorskip("shapely")
    return lh.simulate(lh.Scenario.from_toml(ROOT / "scenarios" / "piton_de_la_fournaise.toml"))


def test_the_whole_eruption_reaches_the_mapped_flow_and_keeps_its_lava(eruption):
    """The literature eruption covers most of the mapped flow and reaches its end.

    Bounds: the hit rate (share of the mapped area inundated) at least 0.5, the Jaccard index at
    least 0.3 (probabilistic lobe codes score 0.13-0.19 on this outline, the issue that asked
    for this check), and the front past the outline's reach but short of the sea, which
    DOWNFLOWGO's channel reaches at these rates. Measured: hit 0.63, Jaccard 0.39, runout 5.6 km.
    """
    from lavahazard.compare import footprint_fit

    fit = footprint_fit(eruption, OUTLINE)
    runout = float(eruption.attrs["front_runout_m"])
    assert fit.hit_rate >= 0.5, fit
    assert fit.jaccard >= 0.3, fit
    assert OUTLINE_REACH <= runout <= FLOWGO_SEA, runout
    assert eruption.attrs["front_stop_cause"] == "solidified"
    # every cubic metre erupted is accounted for, as lava, deposit or outflow
    emitted = float(eruption.attrs["emitted_volume_m3"])
    assert emitted == pytest.approx(30.0 * 0.8 * 86400.0, rel=0.01)  # integral of 30 exp(-t/0.8 d)
    assert abs(float(eruption.attrs["volume_error"])) < 1e-9
