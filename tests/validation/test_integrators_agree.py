"""The implicit integrator against explicit Euler on the same short scene, law by law.

The default scene (the Quickstart's stratovolcano, 20 m3/s on the cone's upper flank) for an
hour at its 5 m particles, seed 1, with three sets of effects: the Newtonian law, Bingham
(200 Pa yield strength), and the hot lava of the whole-eruption scenes (cooling, crust,
temperature-dependent viscosity, solidification). Each integrator's footprint (the nodes the
lava covered more than 0.1 m thick) and runout (``front_runout_m``) are compared with explicit
Euler's.

The bound is the project's target for one flow whichever integrator runs it (``docs/performance.md``,
the ten-day eruption): footprints with a Jaccard index of at least 0.85 and runouts within 10 %.
What it rests on, measured on this scene with ``python benchmarks/integrator_agreement.py
--variants shipped,euler/4,max_dt=30,max_dt=10`` (seeds 1 and 2, ``docs/validation.md``):

- explicit Euler is converged in time: with a quarter of its step (``c_diff`` 0.0625, ``cfl``
  0.1) the runouts are the same and the footprints' Jaccard against the shipped step 0.96-0.98;
  not in space: its steady stream down a slope is 18 % narrower than Smith's (1973) similarity
  solution at 10 m particles, the implicit steps' within 5 % (``test_smith_source.py``);
- two seeds of one integrator differ by a Jaccard of 0.97-0.98 (Euler), 0.96-0.97 (Newton),
  0.92-0.95 (Picard);
- what stays between the integrators when the implicit steps are cut to 10 s is the grid's own
  error, its cells one particle spacing wide: runouts 590-600 m against Euler's 650 m (530 against
  580 m for hot lava), Jaccard 0.855-0.876. At 2.5 m particles the Newtonian runouts are 630 m
  (Newton step) and 640 m (Euler), Jaccard 0.96.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

import lavahazard as lh

#: The scene's effects and the overrides each needs.
LAWS = {
    "newtonian": (["viscous"], []),
    "bingham": (["viscous", "bingham"], ["lava.yield_strength=200"]),
    "hot": (["viscous", "cooling", "crust", "temperature_viscosity", "solidification"], []),
}
INTEGRATORS = {
    "euler": ["numerics.integrator=euler"],
    "newton": ["numerics.integrator=implicit", "numerics.implicit_step=newton"],
    "picard": ["numerics.integrator=implicit", "numerics.implicit_step=picard"],
    # the Picard step with its steps cut to 30 s: what is left of its gap once its time error goes
    "picard@30s": [
        "numerics.integrator=implicit", "numerics.implicit_step=picard", "numerics.max_dt=30",
    ],
}  # fmt: skip
MIN_JACCARD = 0.85
RUNOUT_RTOL = 0.10


@functools.cache
def _flow(law, integrator):
    """Footprint (bool raster) and runout (m) of the scene's hour with ``law`` and ``integrator``."""
    effects, extra = LAWS[law]
    sc = lh.Scenario.default().with_overrides([
        "run.duration=3600", "run.output_times=[]", "run.seed=1",
        f"physics.effects={json.dumps(effects)}", *extra, *INTEGRATORS[integrator],
    ])  # fmt: skip
    ds = lh.simulate(sc, progress=False)
    assert ds.attrs["volume_error"] <= 1e-12
    return np.nan_to_num(ds.max_lava_thickness.values) > 0.1, float(ds.attrs["front_runout_m"])


#: The Picard step at its shipped tolerance, seed 1 (Euler: 650, 650 and 580 m). Its steps are
#: about 70 s (50 in the hour), and its error estimate, the difference of its predictor and
#: corrector, misses most of its time error: cut to 30 s (twice the steps) it passes
#: (``picard@30s``).
PICARD_SHORT = {
    "newtonian": "runout 570 m (-12 %), Jaccard 0.80",
    "bingham": "runout 570 m (-12 %), Jaccard 0.79",
    "hot": "runout 530 m (-9 %), Jaccard 0.84",
}


def _cases():
    for law in LAWS:
        yield pytest.param(law, "newton", id=f"{law}-newton")
        yield pytest.param(
            law, "picard", id=f"{law}-picard",
            marks=pytest.mark.xfail(strict=True, raises=AssertionError,
                                    reason=f"Picard step: {PICARD_SHORT[law]}"),
        )  # fmt: skip
        yield pytest.param(law, "picard@30s", id=f"{law}-picard@30s")


@pytest.mark.parametrize(("law", "step"), list(_cases()))
def test_the_implicit_flow_is_the_explicit_one(law, step):
    """The implicit step's footprint and runout against explicit Euler's (module docstring)."""
    ref_fp, ref_runout = _flow(law, "euler")
    fp, runout = _flow(law, step)
    jaccard = (fp & ref_fp).sum() / (fp | ref_fp).sum()
    assert jaccard >= MIN_JACCARD, f"Jaccard {jaccard:.3f} against Euler"
    assert runout == pytest.approx(ref_runout, rel=RUNOUT_RTOL), (
        f"runout {runout:.0f} m against Euler's {ref_runout:.0f} m"
    )
