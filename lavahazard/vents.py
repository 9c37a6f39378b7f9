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
from dataclasses import dataclass, replace

import numpy as np

from .sph import emission as _emission

__all__ = ["Vent", "VentEmitter", "curve_volume"]


def curve_volume(times, rates, t0, t1):
    """Exact integral (m3) of a piecewise-linear effusion curve from ``t0`` to ``t1`` (s).

    The rate is ``rates`` at ``times`` (s, non-decreasing; a repeated time is a step), linear
    between them and zero before the first and after the last point
    (:func:`lavahazard.sph.emission.curve_volume`).
    """
    return float(
        _emission.curve_volume(
            np.asarray(times, dtype=np.float64), np.asarray(rates, dtype=np.float64),
            float(t0), float(t1),
        )
    )  # fmt: skip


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

    def __post_init__(self):
        for name in ("times", "rates"):
            object.__setattr__(
                self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            )

    @classmethod
    def constant(cls, x, y, radius, rate, x2=None, y2=None):
        """A vent with a constant effusion rate ``rate`` (m3 s-1) from ``t = 0``."""
        return cls(x, y, radius, np.array([0.0, np.inf]), np.array([rate, rate], float), x2, y2)

    @classmethod
    def from_curve(cls, x, y, radius, curve, x2=None, y2=None):
        """A vent with a piecewise-linear effusion curve ``[(t s, Q m3 s-1), ...]``."""
        curve = np.asarray(curve, dtype=float)
        return cls(x, y, radius, curve[:, 0].copy(), curve[:, 1].copy(), x2, y2)

    @classmethod
    def from_section(cls, v, t0=0.0):
        """The vent a scenario's ``[[vents]]`` table describes, opening at ``t0`` (s).

        ``v`` is a :class:`lavahazard.scenario.VentSection`: its constant rate, or its curve
        (``effusion_curve``, or the one ``effusion_decay`` makes), with times counted from
        ``t0``.
        """
        curve = v.curve
        if curve is None:
            vent = cls.constant(v.x, v.y, v.radius, v.effusion_rate, v.x2, v.y2)
        else:
            vent = cls.from_curve(v.x, v.y, v.radius, curve, v.x2, v.y2)
        return replace(vent, times=vent.times + float(t0)) if t0 else vent

    @property
    def is_fissure(self) -> bool:
        """True for a fissure (segment) vent."""
        return self.x2 is not None

    def rate(self, t: float) -> float:
        """Effusion rate (m3 s-1) at time ``t`` (s)."""
        return float(_emission.rate_at(self.times, self.rates, float(t)))

    def volume_between(self, t0: float, t1: float) -> float:
        """Erupted volume (m3) between ``t0`` and ``t1`` (s): the exact integral of ``Q``."""
        return float(_emission.volume_between(self.times, self.rates, float(t0), float(t1)))

    def time_to_volume(self, t: float, volume: float) -> float:
        """Shortest time (s) after ``t`` (s) in which the vent erupts ``volume`` (m3); inf if never.

        :func:`lavahazard.sph.emission.time_to_volume`.
        """
        return float(_emission.time_to_volume(self.times, self.rates, float(t), float(volume)))

    def erupts_after(self, t: float) -> bool:
        """True if the vent still erupts some volume after time ``t`` (s)."""
        return bool(_emission.erupts_after(self.times, self.rates, float(t)))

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

    Each vent keeps a queue of candidate points, drawn from the emitter's generator in blocks
    of :data:`CANDIDATE_BLOCK` particles (``n_candidates`` points each, in the vent's area);
    the Python :meth:`emit` and the compiled explicit loop (:mod:`lavahazard.sph.explicit`)
    take their candidates from the same queues, so a seed gives the same placements whichever
    runs.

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
        k = len(self.vents)
        self.backlog = np.zeros(k)
        self.requested = np.zeros(k)
        shape = (k, CANDIDATE_BLOCK, self.n_candidates)
        self.candidates_x = np.zeros(shape)
        self.candidates_y = np.zeros(shape)
        #: each queue holds particles ``candidates_next[k]:candidates_filled[k]``
        self.candidates_next = np.zeros(k, dtype=np.intp)
        self.candidates_filled = np.zeros(k, dtype=np.intp)

    def top_up(self, k: int, need: int = 1, ahead: bool = True) -> None:
        """Make vent ``k``'s queue hold candidates for at least ``need`` particles.

        The unused ones move to the front and new ones, drawn in order, follow them: the
        points a vent gets are one sequence of its generator, however the queue is refilled.
        ``ahead`` draws a whole :data:`CANDIDATE_BLOCK` (the compiled loop, which draws nothing
        else from the generator); without it exactly ``need``, so that the generator's other
        draws (the implicit step's :meth:`lavahazard.grid_step.GridStep.new_particles`) keep
        their place in its sequence.
        """
        vent = self.vents[k]
        first, last = self.candidates_next[k], self.candidates_filled[k]
        left = last - first
        size = max(CANDIDATE_BLOCK, need) if ahead else max(need, left)
        if size > self.candidates_x.shape[1]:
            grow = (len(self.vents), size, self.n_candidates)
            for name in ("candidates_x", "candidates_y"):
                old = getattr(self, name)
                new = np.zeros(grow)
                new[:, : old.shape[1]] = old
                setattr(self, name, new)
        cx, cy = self.candidates_x[k], self.candidates_y[k]
        cx[:left] = cx[first:last].copy()
        cy[:left] = cy[first:last].copy()
        for p in range(left, size):
            cx[p], cy[p] = vent.sample(self.rng, self.n_candidates)
        self.candidates_next[k] = 0
        self.candidates_filled[k] = size

    def add_vent(self, vent: Vent) -> None:
        """Add a vent (with an empty backlog and candidate queue) to a running emitter."""
        self.vents.append(vent)
        self.backlog = np.append(self.backlog, 0.0)
        self.requested = np.append(self.requested, 0.0)
        for name in ("candidates_x", "candidates_y"):
            old = getattr(self, name)
            setattr(self, name, np.concatenate([old, np.zeros((1,) + old.shape[1:])]))
        self.candidates_next = np.append(self.candidates_next, 0)
        self.candidates_filled = np.append(self.candidates_filled, 0)

    def geometry(self) -> np.ndarray:
        """Each vent's bounding box ``x_lo, x_hi, y_lo, y_hi`` (m), shape ``(k, 4)``."""
        return np.array([v.reach() for v in self.vents], dtype=np.float64).reshape(-1, 4)

    def active(self, t: float) -> bool:
        """True while some vent still has volume to give after ``t`` (s)."""
        return any(v.erupts_after(t) for v in self.vents)

    def curves(self):
        """The vents' effusion curves concatenated, as the compiled emission takes them.

        Returns ``times, rates, offsets``: vent ``k``'s curve is ``offsets[k]:offsets[k + 1]``.
        """
        if not self.vents:
            return np.zeros(0), np.zeros(0), np.zeros(1, dtype=np.intp)
        times = np.concatenate([v.times for v in self.vents])
        rates = np.concatenate([v.rates for v in self.vents])
        offsets = np.cumsum([0] + [v.times.size for v in self.vents]).astype(np.intp)
        return times, rates, offsets

    def due(self, t0, t1):
        """The whole particles the vents owe between ``t0`` and ``t1`` (s), without placing them.

        The volume is counted as :meth:`emit` counts it (``requested``, ``backlog``); the
        implicit step's Newton solve puts the particles where it carried their lava
        (:meth:`lavahazard.grid_step.GridStep.new_particles`).
        """
        total = 0
        for k, vent in enumerate(self.vents):
            dv = vent.volume_between(t0, t1)
            self.requested[k] += dv
            self.backlog[k] += dv
            n = int(math.floor(self.backlog[k] / self.particle_volume * (1.0 + 1e-12)))
            self.backlog[k] = max(self.backlog[k] - n * self.particle_volume, 0.0)
            total += n
        return total

    def emit(self, t0, t1, x, y):
        """Particles due between ``t0`` and ``t1`` (s), placed away from ``x, y``.

        :func:`lavahazard.sph.emission.emit_particles`, after topping up the queues it draws on.

        Returns
        -------
        new_x, new_y : ndarray of float
            Positions (m) of the new particles, each of volume ``particle_volume``.
        """
        for k, vent in enumerate(self.vents):
            dv = vent.volume_between(t0, t1)
            due = int(math.floor((self.backlog[k] + dv) / self.particle_volume * (1.0 + 1e-12)))
            if due > self.candidates_filled[k] - self.candidates_next[k]:
                self.top_up(k, due, ahead=False)
        times, rates, offsets = self.curves()
        return _emission.emit_particles(
            float(t0), float(t1), np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64),
            times, rates, offsets, self.geometry(), self.backlog, self.requested,
            self.candidates_x, self.candidates_y, self.candidates_next, self.particle_volume,
            2.0 * self.spacing,
        )  # fmt: skip


#: Particles' worth of candidate points a vent's queue is refilled with at a time.
CANDIDATE_BLOCK = 64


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
