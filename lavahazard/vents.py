"""Vents: point and fissure sources with an effusion rate ``Q(t)``.

Vents emit particles of fixed volume. The volume erupted between two times is the exact
integral of the piecewise-linear ``Q(t)``. Each vent keeps what it owes (the backlog,
less than one particle volume) and emits a particle whenever a whole particle volume is
due. A new particle goes to the best of a few random candidate points in the vent
(Mitchell's best-candidate sampling: the candidate farthest from every existing
particle), so new particles never land on top of each other or of old ones while there
is room, and when the vent is crowded they fill the largest gaps: the thickness at the
vent rises smoothly instead of spiking.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Vent", "VentEmitter", "curve_volume"]


def curve_volume(times, rates, t0, t1):
    """Exact integral (m3) of a piecewise-linear effusion curve from ``t0`` to ``t1`` (s).

    The rate is ``rates`` at ``times`` (s, non-decreasing; a repeated time is a step), linear
    between them and zero before the first and after the last point; the trapezoid rule on
    each segment clipped to the interval is exact for it.
    """
    times = np.asarray(times, dtype=np.float64)
    rates = np.asarray(rates, dtype=np.float64)
    ta, tb = times[:-1], times[1:]
    a = np.clip(ta, t0, t1)
    b = np.clip(tb, t0, t1)
    seg = (b > a) & (tb > ta)  # a repeated time (a step in Q) is a segment of no length
    if not seg.any():
        return 0.0
    ta, tb, a, b = ta[seg], tb[seg], a[seg], b[seg]
    qa0, qb0 = rates[:-1][seg], rates[1:][seg]
    span = tb - ta  # fractions of the segment, not slopes: no overflow for tiny segments
    qa = qa0 + (qb0 - qa0) * ((a - ta) / span)
    qb = qa0 + (qb0 - qa0) * ((b - ta) / span)
    return float(0.5 * np.sum((qa + qb) * (b - a)))


@dataclass(frozen=True)
class Vent:
    """A point vent (disc of ``radius``) or a fissure from ``(x, y)`` to ``(x2, y2)``.

    Parameters
    ----------
    x, y : float
        Centre, or first end of a fissure (m).
    radius : float
        Radius of the disc, or half-width of the fissure (m).
    times, rates : ndarray of float
        Effusion curve: ``Q`` (m3 s-1) at ``times`` (s after onset), piecewise linear;
        zero before the first and after the last point. A constant rate is the curve
        ``([0, inf], [Q, Q])``.
    x2, y2 : float or None
        Second end of a fissure (m).
    """

    x: float
    y: float
    radius: float
    times: np.ndarray
    rates: np.ndarray
    x2: float | None = None
    y2: float | None = None

    @classmethod
    def constant(cls, x, y, radius, rate, x2=None, y2=None):
        """A vent with a constant effusion rate ``rate`` (m3 s-1) from ``t = 0``."""
        return cls(x, y, radius, np.array([0.0, np.inf]), np.array([rate, rate], float), x2, y2)

    @classmethod
    def from_curve(cls, x, y, radius, curve, x2=None, y2=None):
        """A vent with a piecewise-linear effusion curve ``[(t s, Q m3 s-1), ...]``."""
        curve = np.asarray(curve, dtype=float)
        return cls(x, y, radius, curve[:, 0].copy(), curve[:, 1].copy(), x2, y2)

    @property
    def is_fissure(self) -> bool:
        """True for a fissure (segment) vent."""
        return self.x2 is not None

    def rate(self, t: float) -> float:
        """Effusion rate (m3 s-1) at time ``t`` (s)."""
        if t < self.times[0] or t > self.times[-1]:
            return 0.0
        if np.isinf(self.times[-1]):
            return float(self.rates[0])
        return float(np.interp(t, self.times, self.rates))

    def volume_between(self, t0: float, t1: float) -> float:
        """Erupted volume (m3) between ``t0`` and ``t1`` (s): the exact integral of ``Q``."""
        if np.isinf(self.times[-1]):
            return float(self.rates[0]) * (max(t1, self.times[0]) - max(t0, self.times[0]))
        return curve_volume(self.times, self.rates, t0, t1)

    def erupts_after(self, t: float) -> bool:
        """True if the vent still erupts some volume after time ``t`` (s)."""
        if np.isinf(self.times[-1]):
            return bool(self.rates[0] > 0.0)
        return t < self.times[-1] and self.volume_between(t, float(self.times[-1])) > 0.0

    def sample(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` uniform random points in the vent's area (m)."""
        rad = self.radius * np.sqrt(rng.random(n))
        ang = 2.0 * np.pi * rng.random(n)
        px = rad * np.cos(ang)
        py = rad * np.sin(ang)
        if self.is_fissure:
            s = rng.random(n)
            px = px + self.x + s * (self.x2 - self.x)
            py = py + self.y + s * (self.y2 - self.y)
        else:
            px = px + self.x
            py = py + self.y
        return px, py

    def reach(self) -> tuple[float, float, float, float]:
        """Bounding box ``(x_min, x_max, y_min, y_max)`` of the vent (m)."""
        xs = [self.x] if not self.is_fissure else [self.x, self.x2]
        ys = [self.y] if not self.is_fissure else [self.y, self.y2]
        r = self.radius
        return min(xs) - r, max(xs) + r, min(ys) - r, max(ys) + r


class VentEmitter:
    """Turns the vents' erupted volume into new particles of volume ``particle_volume``.

    Parameters
    ----------
    vents : sequence of Vent
    particle_volume : float
        Volume of each emitted particle (m3).
    spacing : float
        Nominal particle spacing (m); sets how far around the vent existing particles
        are looked at.
    seed : int
        Seed of the candidate-point generator (runs are reproducible).
    n_candidates : int
        Candidates per new particle.
    """

    def __init__(self, vents, particle_volume, spacing, seed=0, n_candidates=16):
        self.vents = list(vents)
        self.particle_volume = float(particle_volume)
        self.spacing = float(spacing)
        self.rng = np.random.default_rng(seed)
        self.n_candidates = int(n_candidates)
        self.backlog = np.zeros(len(self.vents))
        self.requested = np.zeros(len(self.vents))

    def active(self, t: float) -> bool:
        """True while some vent still has volume to give after ``t`` (s)."""
        return any(v.erupts_after(t) for v in self.vents)

    def emit(self, t0, t1, x, y):
        """Particles due between ``t0`` and ``t1`` (s), placed away from ``x, y``.

        Returns
        -------
        new_x, new_y : ndarray of float
            Positions (m) of the new particles, each of volume ``particle_volume``.
        """
        out_x, out_y = [], []
        for k, vent in enumerate(self.vents):
            dv = vent.volume_between(t0, t1)
            self.requested[k] += dv
            self.backlog[k] += dv
            # whole particles due; a backlog within round-off of a whole particle counts as one
            n = int(math.floor(self.backlog[k] / self.particle_volume * (1.0 + 1e-12)))
            if n == 0:
                continue
            self.backlog[k] = max(self.backlog[k] - n * self.particle_volume, 0.0)
            x_lo, x_hi, y_lo, y_hi = vent.reach()
            pad = 2.0 * self.spacing
            near = (x > x_lo - pad) & (x < x_hi + pad) & (y > y_lo - pad) & (y < y_hi + pad)
            px = list(x[near])
            py = list(y[near])
            for _ in range(n):
                cx, cy = vent.sample(self.rng, self.n_candidates)
                if px:
                    ex = np.asarray(px)
                    ey = np.asarray(py)
                    d2 = (cx[:, None] - ex[None, :]) ** 2 + (cy[:, None] - ey[None, :]) ** 2
                    best = int(np.argmax(d2.min(axis=1)))
                else:
                    best = 0
                px.append(cx[best])
                py.append(cy[best])
                out_x.append(cx[best])
                out_y.append(cy[best])
        return np.asarray(out_x, dtype=float), np.asarray(out_y, dtype=float)


def lattice_in_cylinder(x, y, radius, spacing):
    """Square-lattice points of the given spacing inside a disc (m)."""
    n = int(math.ceil(radius / spacing)) + 1
    off = (np.arange(-n, n + 1) + 0.5) * spacing
    gx, gy = np.meshgrid(off, off)
    inside = gx**2 + gy**2 <= radius**2
    return gx[inside] + x, gy[inside] + y


def lattice_in_box(x_min, x_max, y_min, y_max, spacing):
    """Square-lattice points of the given spacing filling a box (m).

    The outer points lie half a spacing from the box's edges.
    """
    nx = max(int(round((x_max - x_min) / spacing)), 1)
    ny = max(int(round((y_max - y_min) / spacing)), 1)
    px = x_min + (np.arange(nx) + 0.5) * (x_max - x_min) / nx
    py = y_min + (np.arange(ny) + 0.5) * (y_max - y_min) / ny
    gx, gy = np.meshgrid(px, py)
    return gx.ravel(), gy.ravel()
