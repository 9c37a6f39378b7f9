"""The lubrication law's range in a run: the lava's reduced Reynolds number and the advisory.

The lubrication (Stokes) law assumes the lava's inertia negligible. Its measure is the reduced
Reynolds number ``Re* = (h / l) Re = 3 |u| M / (g l)``: the distance a column travels while
basal drag brings it to its lubrication speed (``|u| M / g``, the drag time ``M / g =
h^2 / (3 nu)``), over the smoothing length ``l``, times 3. Every step records it
(:func:`lavahazard.sph.motion.reduced_reynolds`): the largest value, where it was, and the share
of the lava above :data:`REYNOLDS_ADVISORY`, integrated over time. A run in which more than
:data:`REYNOLDS_ADVISORY_SHARE` of the lava was above it, on average, says so in its dataset
(``lubrication_advisory``): the ``inertia`` effect would change that flow.
"""

from __future__ import annotations

import math

from .sph.motion import reduced_reynolds

__all__ = ["REYNOLDS_ADVISORY", "REYNOLDS_ADVISORY_SHARE", "LubricationRange"]

#: Reduced Reynolds number above which a particle is outside the lubrication law's range, and
#: the share of the lava (by volume, averaged over the run) beyond which the run is flagged
#: (:meth:`LubricationRange.advisory`). A share, not the largest value: a released body's
#: vertical walls exceed ``Re* = 1`` for a moment, as a dam break does (the constant-volume
#: validation reaches 18 in its first second), and so do a few particles in a vent's emission
#: noise; a watery or fast-fed flow exceeds it over much of its volume.
REYNOLDS_ADVISORY = 1.0
REYNOLDS_ADVISORY_SHARE = 0.05


class LubricationRange:
    """The largest reduced Reynolds number of a run, where it was, and the share above 1.

    Attributes
    ----------
    max : float
        The largest ``Re*`` so far (1).
    share_time : float
        The share of the volume above :data:`REYNOLDS_ADVISORY`, integrated over the simulated
        time (s).
    t, x, y, thickness, speed : float
        Where and when the largest was: time (s), position (m), the column's thickness (m) and
        speed (m s-1); NaN before any.
    """

    def __init__(self):
        self.max = 0.0
        self.share_time = 0.0
        self.t = self.x = self.y = self.thickness = self.speed = math.nan

    def keep(self, re, t, x, y, thickness, speed):
        """Keep ``re`` and where it was (t s, x and y m, thickness m, speed m s-1) if largest."""
        if re > self.max:
            self.max, self.t, self.x, self.y = float(re), float(t), float(x), float(y)
            self.thickness, self.speed = float(thickness), float(speed)

    def track(self, s, ux, uy, mob, dt):
        """Record a step of ``dt`` (s) of the solver ``s`` with velocities ``ux, uy`` (m s-1).

        ``mob`` is the particles' mobility (m s-1); the step's share above the threshold counts
        for ``dt``.
        """
        re, i, share = reduced_reynolds(
            ux, uy, mob, s.smoothing, s.volume, s.lava.gravity, REYNOLDS_ADVISORY
        )
        if i >= 0:
            self.keep(re, s.t, s.x[i], s.y[i], s.thickness[i], math.hypot(ux[i], uy[i]))
        self.share_time += share * dt

    def share(self, t):
        """Share of the lava, by volume and averaged over the ``t`` (s) simulated, above 1."""
        return self.share_time / t if t > 0.0 else 0.0

    def advisory(self, t, inertia):
        """Why the lubrication law was out of its range in a run of ``t`` (s), or None.

        None with the ``inertia`` effect (``inertia`` true), which does not need the law to
        hold, or when at most :data:`REYNOLDS_ADVISORY_SHARE` of the lava (:meth:`share`) was
        above :data:`REYNOLDS_ADVISORY`: the run overestimates the lava's speed where it was.
        """
        share = self.share(t)
        if inertia or share <= REYNOLDS_ADVISORY_SHARE:
            return None
        return (
            f"the lubrication (Stokes) law was used outside its range: {share:.1%} of the lava "
            f"(by volume, averaged over the {t:.6g} s simulated) had a reduced Reynolds "
            f"number 3|u|M/(g l) above {REYNOLDS_ADVISORY:g}, up to {self.max:.3g} at "
            f"t = {self.t:.6g} s, ({self.x:.1f}, {self.y:.1f}) m (thickness "
            f"{self.thickness:.3g} m, speed {self.speed:.3g} m/s): the flow is inertial there "
            "and its speed overestimated; add 'inertia' to [physics] effects"
        )

    def attrs(self, t, inertia) -> dict:
        """The dataset's attributes of the range, for a run of ``t`` (s).

        ``max_reduced_reynolds``, ``inertial_volume_share`` and, when :meth:`advisory` has one,
        ``lubrication_advisory``.
        """
        attrs = {"max_reduced_reynolds": self.max, "inertial_volume_share": self.share(t)}
        advisory = self.advisory(t, inertia)
        if advisory is not None:
            attrs["lubrication_advisory"] = advisory
        return attrs
