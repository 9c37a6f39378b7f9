"""The lateral spread of a stream: a steady source down an inclined plane against Smith (1973).

5 m3/s of Newtonian lava (10^3 Pa s) from a 10 m vent on a uniform 5 degree plane, 10 m raster,
10 m particles, six hours: by then the stream is steady over its first kilometre and its front
has left the plane (1.7 km). Far enough from the vent the thin-film equation's similarity
solution is a parabola across the stream whose half-width grows as ``x^(3/7)``
(:func:`lavahazard.analytical.smith_source_half_width`); the stream's half-width is measured
by the thickness-weighted second moment across it, ``b = sqrt(5 <y^2>)``, every 100 m from
500 to 1 000 m below the vent, and its mean ratio to Smith's must be within 10 % of 1.

Measured (seed 1; ``python benchmarks/smith_source.py``): the Picard step 0.961 (seed 2:
0.974), the Newton step 0.954; explicit Euler 0.822 (seed 2: 0.829), Heun 0.815, Euler with
``c_diff`` 0.025 and ``cfl`` 0.1 0.791, so its deficit is not its time step; at 5 m particles
Euler 0.889 and the Picard step 1.003. The explicit integrators' stream is too narrow: a strict
xfail. The implicit footprints of the whole-eruption scenes come out wider than explicit
Euler's as this stream does (``docs/validation.md``, "The lateral spread of a stream").

References
----------
Smith, P. C. (1973). A similarity solution for slow viscous flow down an inclined plane.
J. Fluid Mech. 58, 275-288. https://doi.org/10.1017/S0022112073002594
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from smith_source import STEPS, half_width_ratio  # noqa: E402

RTOL = 0.10


@pytest.mark.parametrize(
    "integrator",
    [
        "picard",
        "newton",
        pytest.param(
            "euler",
            marks=pytest.mark.xfail(
                strict=True, raises=AssertionError,
                reason="explicit Euler's stream is 18 % too narrow at 10 m particles "
                "(0.822 of Smith's half-width; 0.89 at 5 m)",
            ),
        ),
    ],
)  # fmt: skip
def test_a_steady_stream_widens_as_smiths(integrator):
    """The stream's mean half-width 500-1 000 m below the vent within 10 % of Smith's."""
    ratio, widths = half_width_ratio(STEPS[integrator])
    assert ratio == pytest.approx(1.0, abs=RTOL), json.dumps(widths)
