"""What accuracy costs: the numerical choices swept against analytical solutions.

Each row of the sweep is one set of ``[numerics]`` values. It runs three benchmark
flows through :func:`lavahazard.simulate` and scores them against their analytical
solutions:

- ``constant_volume``: a cylinder of lava slumping on a flat plane (Huppert 1982, JFM):
  the front, by the second moment of the thickness map, and the centre thickness (the mean
  over the central disc ``r <= r_N / 4``);
- ``constant_flux``: a point vent of constant rate on a flat plane (Huppert 1982, JFM):
  the front, by the second moment;
- ``inclined_plane``: a wide box of lava released on a uniform slope, uniform across the
  slope in the middle (Huppert 1982, Nature): the front on the centre line, where the
  thickness crosses half of the similarity solution's front thickness.

and records the wall time, the steps and the particle-steps. From the rows come the
Pareto front of error against wall time (:func:`pareto_front`), the convergence order in
the particle spacing (:func:`convergence_order`) and the numbers behind the
``[numerics] accuracy`` presets. ``lavahazard bench accuracy`` and
``benchmarks/accuracy_cost.py`` run it; ``docs/accuracy.md`` reports it.

A similarity solution is what the thin-layer equation tends to, not what it gives from the
benchmark's start (a cylinder, a vent of finite radius, a box; and on the slope the
kinematic solution leaves out the pressure gradient). :meth:`Case.reference_errors` solves
the same thin-layer equation in 1-D (axisymmetric or across the slope) by finite volumes on
a fine grid, from the same start, and scores it with the same measures: the error a perfect
solver would get, i.e. the sweep's own measurement bias (:func:`reference_biases`).

References
----------
Huppert, H. E. (1982). The propagation of two-dimensional and axisymmetric viscous gravity
currents over a rigid horizontal surface. J. Fluid Mech. 121, 43-58.
https://doi.org/10.1017/S0022112082001797

Huppert, H. E. (1982). Flow and instability of a viscous current down a slope. Nature 300,
427-429. https://doi.org/10.1038/300427a0
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import datetime
import functools
import math
import os
import platform
import signal
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import analytical as an
from .errors import LavaHazardError

__all__ = [
    "Case",
    "ConstantVolume",
    "ConstantFlux",
    "InclinedPlane",
    "Row",
    "METRICS",
    "CSV_COLUMNS",
    "default_cases",
    "default_rows",
    "run_row",
    "sweep",
    "pareto_front",
    "convergence_order",
    "reference_biases",
    "thin_layer_1d",
    "write_csv",
    "plot_pareto",
    "machine",
    "run_accuracy_sweep",
    "summary_markdown",
]

#: The error columns, each a signed relative error against its analytical solution.
METRICS: tuple[str, ...] = ("cv_front_err", "cv_centre_err", "cf_front_err", "slope_front_err")

#: The numerics keys a row reports (the values the run used, presets applied).
_NUMERICS_COLUMNS = (
    "particle_spacing",
    "accuracy",
    "integrator",
    "cfl",
    "c_diff",
    "smoothing_factor",
    "variable_smoothing",
    "max_smoothing_ratio",
    "terrain_gradient",
    "well_balanced",
    "gradient_correction",
    "gradient_form",
    "viscosity_smoothing",
    "min_separation",
)

#: Time-step floor (s) of every benchmark run, 50 times below the smallest step a working
#: setting of the sweep takes (about 5e-4 s: constant volume, 1 m spacing, C_diff = 0.05).
MIN_DT = 1.0e-5
#: Wall-clock limit (s) of one benchmark run; a run past it counts as failed ("timeout").
RUN_TIME_LIMIT = 300.0

_DENSITY = 2500.0  # kg m-3
_VISCOSITY = 1.0e4  # Pa s: nu = 4 m2 s-1, as in the shipped Huppert scenarios
_GRAVITY = 9.81  # m s-2


# --------------------------------------------------------------------------------------------
# The benchmark flows
# --------------------------------------------------------------------------------------------


class Case:
    """A benchmark flow: a scenario without its numerics, and how to score a result.

    Subclasses define :attr:`name`, :meth:`scenario_dict` (the scenario, ``[numerics]``
    left out) and :meth:`measure` (errors from the result of :func:`lavahazard.simulate`).
    """

    name: str = ""

    def scenario_dict(self) -> dict:
        """Return the scenario as a dict of sections, without ``[numerics]``."""
        raise NotImplementedError

    def measure(self, ds) -> dict[str, float]:
        """Return the signed relative errors of a result against the analytical solution."""
        raise NotImplementedError

    def reference_errors(self, dx: float = 0.25) -> dict[str, float]:
        """Score the converged 1-D thin-layer solution of the case with :meth:`measure`'s measures.

        Parameters
        ----------
        dx : float
            Cell size of :func:`thin_layer_1d` (m).

        Returns
        -------
        dict
            Metric -> the signed relative error a perfect solver of the thin-layer equation
            would score: the measurement's own bias.
        """
        raise NotImplementedError

    def scenario(self, numerics: dict):
        """Validate the case's scenario with these ``[numerics]`` keys.

        Parameters
        ----------
        numerics : dict
            ``[numerics]`` keys; those not given come from the ``accuracy`` preset, except
            ``min_dt``, which is :data:`MIN_DT` unless given: a setting whose step collapses
            (particles clumping) then stops at once with a ``SolverError`` instead of
            creeping on for hours.

        Returns
        -------
        lavahazard.Scenario
        """
        from .scenario import Scenario

        data = self.scenario_dict()
        data["numerics"] = {"min_dt": MIN_DT, **numerics}
        return Scenario.from_dict(data, source=f"<accuracy case {self.name}>")


@dataclass(frozen=True)
class ConstantVolume(Case):
    """A cylinder of lava slumping on a horizontal plane (Huppert 1982, JFM).

    Scored at ``duration``: the front ``r_N`` from the second moment of the thickness map
    (``cv_front_err``) and the centre thickness, as the mean over the nodes within
    ``r_N / 4`` of the centre (``cv_centre_err``), each against the similarity solution. The
    mean over a disc of ~100 particles or more does not scatter with the particles'
    disorder as the single centre node does (by a few per cent, at every spacing).

    Parameters
    ----------
    radius, thickness : float
        The initial cylinder (m).
    duration : float
        Time of the comparison (s).
    size : float
        Side of the square terrain (m); the cylinder is at its centre.
    spacing : float
        Terrain (recording) node spacing (m).
    """

    radius: float = 50.0
    thickness: float = 5.0
    duration: float = 3600.0
    size: float = 400.0
    spacing: float = 2.5
    name: str = "constant_volume"

    @property
    def volume(self) -> float:
        """Volume of lava (m3)."""
        return math.pi * self.radius**2 * self.thickness

    def scenario_dict(self) -> dict:  # noqa: D102
        c = 0.5 * self.size
        n = int(round(self.size / self.spacing)) + 1
        return {
            "run": {"name": self.name, "duration": self.duration, "output_times": [self.duration]},
            "terrain": {"kind": "flat", "shape": [n, n], "spacing": self.spacing},
            "lava": {"density": _DENSITY, "viscosity": _VISCOSITY},
            "initial": {
                "shape": "cylinder",
                "x": c,
                "y": c,
                "radius": self.radius,
                "thickness": self.thickness,
            },  # fmt: skip
            "output": {"record_interval": self.duration},
        }

    def measure(self, ds) -> dict[str, float]:  # noqa: D102
        c = 0.5 * self.size
        t = self.duration
        h = ds.lava_thickness_snapshots.sel(time=t).values
        x, y = ds.x.values, ds.y.values
        r_exact = float(an.constant_volume_front(t, self.volume, _VISCOSITY, _DENSITY, _GRAVITY))
        r = an.moment_front(h, x, y, (c, c), an.CONSTANT_VOLUME_MOMENT)
        xx, yy = np.meshgrid(x - c, y - c)
        disc = np.hypot(xx, yy) <= 0.25 * r_exact
        return {
            "cv_front_err": r / r_exact - 1.0,
            "cv_centre_err": float(h[disc].mean()) / self._centre_exact() - 1.0,
        }

    def _centre_exact(self) -> float:
        """Mean similarity thickness over ``r <= r_N/4`` (m): ``12 (1 - (15/16)^(4/3)) h_0``."""
        h0 = float(
            an.constant_volume_profile(0.0, self.duration, self.volume, _VISCOSITY, _DENSITY)
        )
        return 12.0 * (1.0 - (15.0 / 16.0) ** (4.0 / 3.0)) * h0

    def reference_errors(self, dx: float = 0.25) -> dict[str, float]:  # noqa: D102
        half = 0.5 * self.size
        h0 = np.where(r_cells(half, dx) < self.radius, self.thickness, 0.0)
        r, h = thin_layer_1d("axisymmetric", half, dx, h0, self.duration)
        t = self.duration
        r_exact = float(an.constant_volume_front(t, self.volume, _VISCOSITY, _DENSITY, _GRAVITY))
        area = r * dx  # cell area / (2 pi)
        r2 = float(np.sum(r**2 * h * area) / np.sum(h * area))
        disc = r <= 0.25 * r_exact
        centre = float(np.sum(h[disc] * area[disc]) / np.sum(area[disc]))
        return {
            "cv_front_err": math.sqrt(r2 / an.CONSTANT_VOLUME_MOMENT) / r_exact - 1.0,
            "cv_centre_err": centre / self._centre_exact() - 1.0,
        }


@dataclass(frozen=True)
class ConstantFlux(Case):
    """A vent of constant rate on a horizontal plane (Huppert 1982, JFM).

    Scored at ``duration``: the front from the second moment of the thickness map, with the
    moment of the similarity shape integrated by :func:`lavahazard.analytical.constant_flux_profile`
    (``cf_front_err``).

    Parameters
    ----------
    rate : float
        Effusion rate (m3 s-1).
    vent_radius : float
        Radius of the vent disc (m).
    duration : float
        Time of the comparison (s).
    size, spacing : float
        Side of the square terrain and its node spacing (m).
    """

    rate: float = 10.0
    vent_radius: float = 5.0
    duration: float = 600.0
    size: float = 200.0
    spacing: float = 2.5
    name: str = "constant_flux"

    def scenario_dict(self) -> dict:  # noqa: D102
        c = 0.5 * self.size
        n = int(round(self.size / self.spacing)) + 1
        return {
            "run": {"name": self.name, "duration": self.duration, "output_times": [self.duration]},
            "terrain": {"kind": "flat", "shape": [n, n], "spacing": self.spacing},
            "lava": {"density": _DENSITY, "viscosity": _VISCOSITY},
            "vents": [{"x": c, "y": c, "radius": self.vent_radius, "effusion_rate": self.rate}],
            "output": {"record_interval": self.duration},
        }

    def measure(self, ds) -> dict[str, float]:  # noqa: D102
        c = 0.5 * self.size
        t = self.duration
        h = ds.lava_thickness_snapshots.sel(time=t).values
        r_exact = float(an.constant_flux_front(t, self.rate, _VISCOSITY, _DENSITY, _GRAVITY))
        r = an.moment_front(h, ds.x.values, ds.y.values, (c, c), an.constant_flux_profile()[1])
        return {"cf_front_err": r / r_exact - 1.0}

    def reference_errors(self, dx: float = 0.25) -> dict[str, float]:  # noqa: D102
        half = 0.5 * self.size
        rate = np.where(
            r_cells(half, dx) < self.vent_radius, self.rate / (math.pi * self.vent_radius**2), 0.0
        )
        r, h = thin_layer_1d(
            "axisymmetric", half, dx, np.zeros_like(rate), self.duration, source=rate
        )
        r2 = float(np.sum(r**3 * h) / np.sum(r * h))
        r_exact = float(
            an.constant_flux_front(self.duration, self.rate, _VISCOSITY, _DENSITY, _GRAVITY)
        )
        return {"cf_front_err": math.sqrt(r2 / an.constant_flux_profile()[1]) / r_exact - 1.0}


@dataclass(frozen=True)
class InclinedPlane(Case):
    """A wide box of lava released on a uniform slope (Huppert 1982, Nature).

    The box, ``length`` down the slope and ``width`` across it, is released at rest. Away
    from its lateral edges the flow is uniform across the slope, a 2-D current of area
    ``A = length * thickness`` per unit width whose kinematic similarity solution (valid once
    the front has run ``1.5 length`` from the box's upslope edge ``x_u``) is

    ``h = (nu (x - x_u) / (g tan(alpha) t))^(1/2)`` up to the front
    ``x_N - x_u = (9 A^2 g tan(alpha) / (4 nu))^(1/3) t^(1/3)``,

    with ``tan`` for Huppert's ``sin`` because the solver works in horizontal coordinates with
    the vertical thickness (``(tan/sin)^(1/3) - 1`` is 0.5 % at 10 degrees). The front is
    measured on the centre line: the thickness map averaged across ``|y - y_c| <= width/8``
    and, going downslope, the last point where it crosses half the front thickness of the
    similarity solution, ``h_N / 2 = 0.75 A / (x_N - x_u)`` (``slope_front_err``). A
    symmetric kernel smoothing a step of height ``h_N`` crosses ``h_N / 2`` at the step, so
    the measure does not move with the smoothing length. The centroid of the centre-line
    profile, against ``x_u + 0.6 (x_N - x_u)``, is reported as ``slope_centroid_err`` (it
    sees where the volume is, the upslope tail included).

    Parameters
    ----------
    slope_deg : float
        Slope (degrees); the plane descends towards +x.
    length, thickness, width : float
        The box (m): along the slope, vertical, across the slope.
    duration : float
        Time of the comparison (s).
    spacing : float
        Terrain node spacing (m).
    """

    slope_deg: float = 10.0
    length: float = 40.0
    thickness: float = 1.0
    width: float = 120.0
    duration: float = 3600.0
    spacing: float = 2.0
    name: str = "inclined_plane"

    upslope_x: float = 30.0  # m, the box's upslope edge x_u
    margin: float = 40.0  # m, terrain beyond the box's lateral edges

    @property
    def front_coefficient(self) -> float:
        """``(9 A^2 g tan(alpha) / (4 nu))^(1/3)`` (m s^(-1/3))."""
        nu = _VISCOSITY / _DENSITY
        area = self.length * self.thickness
        return (9.0 * area**2 * _GRAVITY * math.tan(math.radians(self.slope_deg)) / (4.0 * nu)) ** (
            1.0 / 3.0
        )

    def front(self, t: float) -> float:
        """Similarity front ``x_N - x_u`` (m) at time ``t`` (s)."""
        return self.front_coefficient * t ** (1.0 / 3.0)

    def scenario_dict(self) -> dict:  # noqa: D102
        x_len = self.upslope_x + 1.6 * self.front(self.duration) + 20.0
        y_len = self.width + 2.0 * self.margin
        shape = [int(math.ceil(y_len / self.spacing)) + 1, int(math.ceil(x_len / self.spacing)) + 1]
        return {
            "run": {"name": self.name, "duration": self.duration, "output_times": [self.duration]},
            "terrain": {
                "kind": "plane",
                "shape": shape,
                "spacing": self.spacing,
                "slope_deg": self.slope_deg,
                "aspect_deg": 90.0,
            },  # fmt: skip
            "lava": {"density": _DENSITY, "viscosity": _VISCOSITY},
            "initial": {
                "shape": "box",
                "x_min": self.upslope_x,
                "x_max": self.upslope_x + self.length,
                "y_min": self.margin,
                "y_max": self.margin + self.width,
                "thickness": self.thickness,
            },  # fmt: skip
            "output": {"record_interval": self.duration},
        }

    def centre_line_profile(self, ds) -> tuple[np.ndarray, np.ndarray]:
        """``(x - x_u, h)``: the final thickness averaged across the centre strip (m, m)."""
        h = ds.lava_thickness_snapshots.sel(time=self.duration).values
        y = ds.y.values
        strip = np.abs(y - (self.margin + 0.5 * self.width)) <= self.width / 8.0
        return ds.x.values - self.upslope_x, h[strip].mean(axis=0)

    def measure(self, ds) -> dict[str, float]:  # noqa: D102
        return self._score(*self.centre_line_profile(ds))

    def reference_errors(self, dx: float = 0.25) -> dict[str, float]:  # noqa: D102
        # cells from one box length upslope of x_u to past the farthest front a row reaches
        x_min, x_max = -self.length, 1.6 * self.front(self.duration) + 10.0
        x = x_min + r_cells(x_max - x_min, dx)
        h0 = np.where((x > 0.0) & (x < self.length), self.thickness, 0.0)
        x, h = thin_layer_1d(
            "plane",
            x_max - x_min,
            dx,
            h0,
            self.duration,
            slope=math.tan(math.radians(self.slope_deg)),
        )
        return self._score(x + x_min, h)

    def _score(self, x, p) -> dict[str, float]:
        x_n = self.front(self.duration)
        h_n = 1.5 * self.length * self.thickness / x_n
        front = level_crossing(x, p, 0.5 * h_n)
        centroid = float(np.sum(x * p) / np.sum(p)) if np.sum(p) > 0 else math.nan
        return {
            "slope_front_err": front / x_n - 1.0,
            "slope_centroid_err": centroid / (0.6 * x_n) - 1.0,
        }


def level_crossing(x: np.ndarray, profile: np.ndarray, level: float) -> float:
    """Find the last ``x`` (going towards +x) where ``profile`` comes down through ``level``.

    Parameters
    ----------
    x : ndarray of float, shape (n,)
        Increasing positions (m).
    profile : ndarray of float, shape (n,)
        Thickness at ``x`` (m).
    level : float
        Thickness of the crossing (m).

    Returns
    -------
    float
        Linear interpolation between the last node at or above ``level`` and the next one;
        ``nan`` if no node reaches ``level``, the last ``x`` if the profile ends above it.
    """
    above = np.nonzero(profile >= level)[0]
    if above.size == 0:
        return math.nan
    i = int(above[-1])
    if i == x.size - 1:
        return float(x[i])
    return float(x[i] + (profile[i] - level) / (profile[i] - profile[i + 1]) * (x[i + 1] - x[i]))


def default_cases(quick: bool = False) -> tuple[Case, ...]:
    """Return the three benchmark flows (the quick sweep uses the same, with coarser rows)."""
    return (ConstantVolume(), ConstantFlux(), InclinedPlane())


# --------------------------------------------------------------------------------------------
# The measurements' own bias: the thin-layer equation solved in 1-D from the same start
# --------------------------------------------------------------------------------------------


def r_cells(length: float, dx: float) -> np.ndarray:
    """Cell centres ``(k + 1/2) dx`` of :func:`thin_layer_1d` on ``[0, length]`` (m)."""
    return (np.arange(int(math.ceil(length / dx))) + 0.5) * dx


def thin_layer_1d(
    geometry: str,
    length: float,
    dx: float,
    h0: np.ndarray,
    duration: float,
    *,
    slope: float = 0.0,
    source: np.ndarray | None = None,
    rel_dt: float = 0.0025,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve the 1-D thin-layer equation by finite volumes, in the plane or axisymmetric.

    ``dh/dt + r^-m d/dr[ r^m q ] = S``, ``q = -(g h^3 / 3 nu) (dh/dr - slope)``, ``m = 0``
    (``"plane"``, across a slope descending towards +r) or ``m = 1`` (``"axisymmetric"``),
    with zero flux at both ends. The pressure flux is implicit with the diffusivity of the
    step's start (a tridiagonal solve: unconditionally stable, the volume kept to round-off),
    the slope flux explicit and upwind; the step is ``rel_dt`` times the time reached (and
    within the slope flux's Courant limit), so the fast start is resolved.

    Parameters
    ----------
    geometry : {"plane", "axisymmetric"}
    length, dx : float
        Domain ``[0, length]`` and cell size (m).
    h0 : ndarray of float, shape (n,)
        Thickness at the cell centres :func:`r_cells` at ``t = 0`` (m).
    duration : float
        End time (s).
    slope : float
        ``tan`` of the slope (plane only).
    source : ndarray of float, shape (n,), optional
        Volume rate per unit area in each cell (m s-1), e.g. a vent.
    rel_dt : float
        Step over time reached.

    Returns
    -------
    r : ndarray of float, shape (n,)
        Cell centres (m).
    h : ndarray of float, shape (n,)
        Thickness at ``duration`` (m).
    """
    from scipy.linalg import solve_banded

    k = _GRAVITY * _DENSITY / (3.0 * _VISCOSITY)
    r = r_cells(length, dx)
    n = r.size
    faces = np.arange(n + 1) * dx
    if geometry == "axisymmetric":
        face_area, cell_area = faces, 0.5 * (faces[1:] ** 2 - faces[:-1] ** 2)
    else:
        face_area, cell_area = np.ones(n + 1), np.full(n, dx)
    h = np.array(h0, dtype=float)
    band = np.zeros((3, n))
    t = 0.0
    while t < duration:
        dt = min(max(rel_dt * t, 1e-3), duration - t)
        if slope > 0.0:
            dt = min(dt, 0.4 * dx / (3.0 * k * slope * float(h.max()) ** 2))
        g = k * (0.5 * (h[1:] + h[:-1])) ** 3 * face_area[1:-1] / dx  # face conductances
        rhs = h * cell_area
        if slope > 0.0:
            flux = np.zeros(n + 1)
            flux[1:-1] = k * h[:-1] ** 3 * slope * face_area[1:-1]
            rhs -= dt * (flux[1:] - flux[:-1])
        if source is not None:
            rhs += dt * source * cell_area
        band[1] = cell_area
        band[1, :-1] += dt * g
        band[1, 1:] += dt * g
        band[0, 1:] = -dt * g
        band[2, :-1] = -dt * g
        h = solve_banded((1, 1), band, rhs)
        t += dt
    return r, h


def reference_biases(cases: Sequence[Case], dx: float = 0.25) -> dict[str, float]:
    """Every case's :meth:`Case.reference_errors`: the sweep's measurement bias, per metric."""
    out: dict[str, float] = {}
    for case in cases:
        out.update(case.reference_errors(dx))
    return out


# --------------------------------------------------------------------------------------------
# Rows and the sweep
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    """One setting of the sweep: ``[numerics]`` keys, the others from the ``accuracy`` preset.

    Parameters
    ----------
    name : str
        Short label (plot and CSV).
    group : str
        What the row varies: ``"spacing"``, ``"smoothing"``, ``"time step"``, ...
    numerics : dict
        ``[numerics]`` keys of the row (``particle_spacing`` included).
    pareto : bool
        Whether the row competes for the Pareto front (repeats of the baseline do not).
    """

    name: str
    group: str
    numerics: dict = field(default_factory=dict)
    pareto: bool = True


#: Particle spacings of the full sweep's resolution study (m): a factor 8, sqrt(2) apart.
SPACINGS = (1.0, 1.41, 2.0, 2.83, 4.0, 5.66, 8.0)
#: Spacing (m) at which the full sweep varies the other choices.
BASE_SPACING = 2.0
#: Spacing (m) at which the quick sweep varies the other choices.
QUICK_BASE_SPACING = 4.0


def _variations(s: float) -> list[Row]:
    """One choice at a time around the balanced preset, at spacing ``s``."""

    def row(name, group, **numerics):
        return Row(name, group, {"particle_spacing": s, **numerics})

    return [
        row("eta=1.5", "smoothing", smoothing_factor=1.5),
        row("eta=1.75", "smoothing", smoothing_factor=1.75),
        row("eta=2.5", "smoothing", smoothing_factor=2.5),
        row("eta=3", "smoothing", smoothing_factor=3.0),
        row("fixed l", "smoothing", variable_smoothing=False),
        row("l ratio 2", "smoothing", max_smoothing_ratio=2.0),
        row("l ratio 8", "smoothing", max_smoothing_ratio=8.0),
        row("cfl=0.1", "time step", cfl=0.1),
        row("cfl=1", "time step", cfl=1.0),
        row("c_diff=0.05", "time step", c_diff=0.05),
        row("c_diff=0.2", "time step", c_diff=0.2),
        row("c_diff=0.4", "time step", c_diff=0.4),
        row("c_diff=0.8", "time step", c_diff=0.8),
        row("heun", "integrator", integrator="heun"),
        row("heun c_diff=0.2", "integrator", integrator="heun", c_diff=0.2),
        row("heun c_diff=0.4", "integrator", integrator="heun", c_diff=0.4),
        row("heun c_diff=0.8", "integrator", integrator="heun", c_diff=0.8),
        row("forward dH", "terrain gradient", terrain_gradient="forward"),
        row("sobel dH", "terrain gradient", terrain_gradient="sobel"),
        row("visc 0.1", "viscosity smoothing", viscosity_smoothing=0.1),
        row("visc 0.3", "viscosity smoothing", viscosity_smoothing=0.3),
        row("visc 1", "viscosity smoothing", viscosity_smoothing=1.0),
        row("no separation", "separation push", min_separation=0.0),
        row("separation 0.25", "separation push", min_separation=0.25),
        row("no grad corr", "gradient", gradient_correction=False),
        row("not well-bal.", "gradient", well_balanced=False),
        row("spiky gradient", "gradient", gradient_form="spiky"),
        row("eta=2.5 c_diff=0.4", "combination", smoothing_factor=2.5, c_diff=0.4),
        row("eta=2.5 heun", "combination", smoothing_factor=2.5, integrator="heun"),
        row("eta=2.5 heun c_diff=0.2", "combination", smoothing_factor=2.5, integrator="heun",
            c_diff=0.2),
        row("eta=2.5 heun c_diff=0.4", "combination", smoothing_factor=2.5, integrator="heun",
            c_diff=0.4),
    ]  # fmt: skip


def _implicit_rows(s: float) -> list[Row]:
    implicit = {"particle_spacing": s, "integrator": "implicit"}
    return [
        Row("implicit", "integrator", implicit),
        Row("implicit tol=0.3", "integrator", {**implicit, "implicit_tolerance": 0.3}),
        Row("implicit particles", "integrator", {**implicit, "implicit_solve": "particles"}),
    ]


def default_rows(quick: bool = False, *, implicit: bool = False) -> list[Row]:
    """List the rows of the full (or quick) sweep.

    Parameters
    ----------
    quick : bool
        Fewer rows, coarser: the resolution study on 2 to 8 m and the variations at 4 m.
    implicit : bool
        Add the implicit integrator's rows.

    Returns
    -------
    list of Row
        The baseline first, then the resolution study, the variations, the combinations,
        the presets, and two repeats of the baseline (to see the machine's noise).
    """
    base = QUICK_BASE_SPACING if quick else BASE_SPACING
    spacings = (2.0, 2.83, 4.0, 5.66, 8.0) if quick else SPACINGS
    rows = [Row("balanced", "baseline", {"particle_spacing": base})]
    rows += [Row(f"s={s:g}", "spacing", {"particle_spacing": s}) for s in spacings if s != base]
    rows += _variations(base)
    if implicit:
        rows += _implicit_rows(base)
    if not quick:
        heun = [s for s in SPACINGS if s >= 2.0]
        rows += [
            Row(
                f"heun s={s:g}",
                "spacing x integrator",
                {"particle_spacing": s, "integrator": "heun"},
            )  # fmt: skip
            for s in heun
            if s != base
        ]
        rows += [
            Row(f"eta=2.5 s={s:g}", "spacing x smoothing",
                {"particle_spacing": s, "smoothing_factor": 2.5})
            for s in SPACINGS
            if s >= 1.41 and s != base
        ]  # fmt: skip
    rows += [
        Row(f"preset {p}", "preset", {"particle_spacing": base, "accuracy": p})
        for p in ("fast", "balanced", "accurate")
    ]
    if not quick:  # the presets across the resolution study ("balanced" is its rows)
        rows += [
            Row(f"{p} s={s:g}", "preset x spacing", {"particle_spacing": s, "accuracy": p})
            for s in (1.41, 2.83, 4.0, 8.0)
            for p in ("fast", "accurate")
        ]
    rows += [
        Row(f"balanced (repeat {k})", "baseline repeat", {"particle_spacing": base}, pareto=False)
        for k in (1, 2)
    ]
    return rows


class RunTimeout(Exception):
    """A benchmark run went past its wall-clock limit."""


@contextlib.contextmanager
def _time_limit(seconds: float | None):
    """Raise :class:`RunTimeout` in the enclosed code after ``seconds`` (main thread only)."""
    if not seconds or threading.current_thread() is not threading.main_thread():
        yield
        return

    def alarm(signum, frame):
        raise RunTimeout(f"past the {seconds:g} s wall-clock limit of a benchmark run")

    previous = signal.signal(signal.SIGALRM, alarm)
    # and again every second after: an exception raised while Numba's own Python code runs
    # (loading its cache, say) can be swallowed there
    signal.setitimer(signal.ITIMER_REAL, seconds, 1.0)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _timed_out(exc: BaseException) -> bool:
    """Tell whether ``exc`` is, or was raised by, a :class:`RunTimeout` (Numba may wrap it)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, RunTimeout):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


@functools.lru_cache(maxsize=16)
def _terrain(case: Case):
    """Build the case's Landlab grid once.

    Its construction (0.03 to 0.2 s, depending on Landlab's caches) is the same for every row
    and is not what a numerical choice costs. The Newtonian runs of the sweep read the grid
    and never write to it.
    """
    from .terrain import load_terrain

    t = case.scenario({}).terrain
    grid, _ = load_terrain(
        t.kind, shape=t.shape, spacing=t.spacing, path=t.path, crs=t.crs,
        nodata_value=t.nodata_value, **t.params,
    )  # fmt: skip
    return grid


def _run_case(case: Case, numerics: dict, time_limit: float | None = None) -> tuple[dict, object]:
    """Run one case; return its numbers (errors, cost) and the scenario's numerics."""
    import lavahazard

    scenario = case.scenario(numerics)
    grid = _terrain(case)
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    with _time_limit(time_limit):
        ds = lavahazard.simulate(scenario, grid=grid)
    wall, cpu = time.perf_counter() - t_wall, time.process_time() - t_cpu
    a = ds.attrs
    out = {
        f"{case.name}_wall_time_s": wall,
        f"{case.name}_cpu_time_s": cpu,
        f"{case.name}_n_steps": int(a["n_steps"]),
        f"{case.name}_particle_steps": int(a["particle_steps"]),
        f"{case.name}_n_particles": int(a["n_particles_final"]),
        f"{case.name}_outflow_fraction": float(a["outflow_volume_m3"])
        / float(a["emitted_volume_m3"]),
    }
    out.update(case.measure(ds))
    nm = scenario.numerics
    if nm.min_separation is None:  # the integrator's default, as the solver got it
        from .solver import default_min_separation

        push = default_min_separation(nm.integrator, nm.implicit_solve)
        nm = dataclasses.replace(nm, min_separation=push)
    return out, nm


def run_row(row: Row, cases: Sequence[Case], *, time_limit: float | None = RUN_TIME_LIMIT) -> dict:
    """Run a row's cases and score them.

    Parameters
    ----------
    row : Row
    cases : sequence of Case
    time_limit : float or None
        Wall-clock limit of each run (s); a run past it stops the row (status ``timeout``).

    Returns
    -------
    dict
        The row's label, the numerics the runs used, the signed errors of :data:`METRICS`,
        ``error`` (their root mean square), the summed ``wall_time_s``, ``cpu_time_s``,
        ``n_steps`` and ``particle_steps``, the same per case, and ``status`` (``"ok"``, or
        the error that stopped a run, whose time is kept; the row's errors are then NaN).
    """
    result: dict = {"name": row.name, "group": row.group, "status": "ok"}
    for case in cases:
        t0 = time.perf_counter()
        try:
            numbers, numerics = _run_case(case, row.numerics, time_limit)
        except (LavaHazardError, RunTimeout, SystemError) as exc:
            if isinstance(exc, SystemError) and not _timed_out(exc):
                raise
            what = "timeout" if _timed_out(exc) else type(exc).__name__
            result["status"] = f"{case.name}: {what}: {exc}".replace("\n", " ")
            result[f"{case.name}_wall_time_s"] = time.perf_counter() - t0
            break
        result.update(numbers)
        for key in _NUMERICS_COLUMNS:
            result.setdefault(key, getattr(numerics, key, row.numerics.get(key)))
    for key in _NUMERICS_COLUMNS:
        result.setdefault(key, row.numerics.get(key))
    errors = [result.get(m, math.nan) for m in METRICS if any(m in _case_metrics(c) for c in cases)]
    ok = result["status"] == "ok" and errors and all(math.isfinite(e) for e in errors)
    result["error"] = float(np.sqrt(np.mean(np.square(errors)))) if ok else math.nan
    for what in ("wall_time_s", "cpu_time_s", "n_steps", "particle_steps"):
        result[what] = sum(result.get(f"{c.name}_{what}", 0) for c in cases)
    result["pareto_candidate"] = row.pareto
    return result


def _case_metrics(case: Case) -> tuple[str, ...]:
    return {
        "constant_volume": ("cv_front_err", "cv_centre_err"),
        "constant_flux": ("cf_front_err",),
        "inclined_plane": ("slope_front_err",),
    }.get(case.name, ())


def implicit_available(case: Case | None = None) -> bool:
    """Tell whether ``integrator = "implicit"`` runs and differs from Euler.

    A tiny constant-volume run with each; the implicit integrator counts as available
    when it neither raises nor gives Euler's result to the last bit.
    """
    case = case or ConstantVolume(radius=20.0, thickness=2.0, duration=30.0, size=100.0)
    base = {"particle_spacing": 5.0}
    try:
        euler = _run_case(case, {**base, "integrator": "euler"})[0]
        implicit = _run_case(case, {**base, "integrator": "implicit"})[0]
    except (LavaHazardError, NotImplementedError, ValueError):
        return False
    keys = ("cv_front_err", "cv_centre_err", f"{case.name}_n_steps")
    return any(euler[k] != implicit[k] for k in keys)


def _warm_up(cases: Sequence[Case]) -> float:
    """Compile (or load from the cache) every kernel the rows use; return the seconds taken."""
    t0 = time.perf_counter()
    tiny = {"particle_spacing": 8.0}
    for numerics in (
        tiny,
        {**tiny, "integrator": "heun"},
        {**tiny, "viscosity_smoothing": 0.3},
        {**tiny, "terrain_gradient": "forward"},
        {**tiny, "terrain_gradient": "sobel"},
    ):
        for case in cases:
            _run_case(case, numerics)
    return time.perf_counter() - t0


def sweep(
    rows: Iterable[Row],
    cases: Sequence[Case],
    *,
    report: Callable[[dict], None] | None = None,
    time_limit: float | None = RUN_TIME_LIMIT,
) -> list[dict]:
    """Run every row on every case; mark the Pareto front and the cost relative to the baseline.

    Parameters
    ----------
    rows : iterable of Row
    cases : sequence of Case
    report : callable, optional
        Called with each row's result as soon as it is done (progress).
    time_limit : float or None
        Wall-clock limit of each run (s).

    Returns
    -------
    list of dict
        One result per row (see :func:`run_row`), with ``relative_wall_time`` (over the mean
        of the baseline and its repeats), ``relative_error`` (over the baseline's) and
        ``pareto`` (on the non-dominated front of ``error`` against ``wall_time_s``).
    """
    results = []
    for row in rows:
        r = run_row(row, cases, time_limit=time_limit)
        results.append(r)
        if report is not None:
            report(r)
    _finish(results)
    return results


def _finish(results: list[dict]) -> None:
    base = [r for r in results if r["group"] in ("baseline", "baseline repeat")]
    wall0 = float(np.mean([r["wall_time_s"] for r in base])) if base else math.nan
    err0 = base[0]["error"] if base else math.nan
    for r in results:
        r["relative_wall_time"] = r["wall_time_s"] / wall0
        r["relative_error"] = r["error"] / err0
    cand = [r for r in results if r["pareto_candidate"] and math.isfinite(r["error"])]
    front = pareto_front([r["wall_time_s"] for r in cand], [r["error"] for r in cand])
    for r in results:
        r["pareto"] = False
    for r, on in zip(cand, front, strict=True):
        r["pareto"] = bool(on)


def pareto_front(cost: Sequence[float], error: Sequence[float]) -> np.ndarray:
    """Which points no other point beats on both cost and error.

    A point is dominated when another is no worse on both and strictly better on one.

    Parameters
    ----------
    cost, error : sequence of float, length n
        To be minimised, both.

    Returns
    -------
    ndarray of bool, shape (n,)
        True on the non-dominated front.

    Examples
    --------
    >>> pareto_front([1, 2, 3, 2], [3, 1, 0.5, 2]).tolist()
    [True, True, True, False]
    """
    c = np.asarray(cost, dtype=float)
    e = np.asarray(error, dtype=float)
    better_eq = (c[None, :] <= c[:, None]) & (e[None, :] <= e[:, None])
    strictly = (c[None, :] < c[:, None]) | (e[None, :] < e[:, None])
    return ~np.any(better_eq & strictly, axis=1)


def convergence_order(spacing: Sequence[float], error: Sequence[float]) -> float:
    """Fit ``log |error|`` against ``log spacing``: the order ``p`` of ``error ~ spacing^p``.

    Examples
    --------
    >>> round(convergence_order([1, 2, 4], [0.01, 0.04, 0.16]), 6)
    2.0
    """
    s = np.log(np.asarray(spacing, dtype=float))
    e = np.log(np.abs(np.asarray(error, dtype=float)))
    return float(np.polyfit(s, e, 1)[0])


# --------------------------------------------------------------------------------------------
# Outputs
# --------------------------------------------------------------------------------------------

#: Columns of the CSV, in order (per-case columns follow for each case).
CSV_COLUMNS: tuple[str, ...] = (
    "name", "group", *_NUMERICS_COLUMNS, *METRICS, "slope_centroid_err", "error",
    "relative_error", "wall_time_s", "relative_wall_time", "cpu_time_s", "n_steps",
    "particle_steps", "pareto", "status",
)  # fmt: skip

_CASE_COLUMNS = (
    "wall_time_s", "cpu_time_s", "n_steps", "particle_steps", "n_particles", "outflow_fraction"
)  # fmt: skip


def write_csv(results: Sequence[dict], path, cases: Sequence[Case]) -> Path:
    """Write the sweep's rows to ``path`` (CSV, one row per setting); return the path."""
    path = Path(path)
    columns = list(CSV_COLUMNS) + [f"{c.name}_{k}" for c in cases for k in _CASE_COLUMNS]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in results:
            w.writerow({k: _csv_value(r.get(k, "")) for k in columns})
    return path


def _csv_value(v):
    if isinstance(v, float):
        return "nan" if not math.isfinite(v) else f"{v:.6g}"
    return v


def plot_pareto(results: Sequence[dict], path, title: str = "") -> Path:
    """Plot error against wall time (log axes), the front highlighted, every point labelled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in results if math.isfinite(r["error"]) and r["pareto_candidate"]]
    groups = sorted({r["group"] for r in ok}, key=lambda g: [r["group"] for r in ok].index(g))
    fig, ax = plt.subplots(figsize=(13, 9), dpi=110)
    cmap = plt.get_cmap("tab20")
    for k, g in enumerate(groups):
        pts = [r for r in ok if r["group"] == g]
        ax.scatter(
            [r["wall_time_s"] for r in pts], [r["error"] for r in pts], s=30,
            color=cmap((2 * k) % 20 + (k // 10) % 2), label=g, zorder=3,
            marker="D" if g.startswith("preset") else "o",
        )  # fmt: skip
    front = sorted((r for r in ok if r["pareto"]), key=lambda r: r["wall_time_s"])
    ax.step(
        [r["wall_time_s"] for r in front], [r["error"] for r in front], where="post",
        color="k", lw=1.2, zorder=2, label="Pareto front",
    )  # fmt: skip
    ax.scatter(
        [r["wall_time_s"] for r in front], [r["error"] for r in front], s=110,
        facecolors="none", edgecolors="k", lw=1.4, zorder=4,
    )  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    # rows with the very same errors (e.g. the terrain-gradient stencils, all exact on the
    # benchmarks' planes) share one label, "a = b = c", at the first one's point
    labels: list[dict] = []
    for r in ok:
        same = next((q for q in labels if _same_result(q, r)), None)
        if same is None:
            labels.append(dict(r))
        else:
            same["name"] += f" = {r['name']}"
            same["pareto"] = same["pareto"] or r["pareto"]
    _label_points(fig, ax, labels)
    ax.set_xlabel("wall time of the three benchmark runs (s)")
    ax.set_ylabel("RMS relative error (CV front, CV centre, CF front, slope front)")
    ax.set_title(title or "lavahazard: accuracy vs cost")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def _same_result(a: dict, b: dict) -> bool:
    """Tell whether two rows gave the same errors (to 1e-9) at nearly the same cost (25 %)."""
    same = all(abs(a.get(m, 0.0) - b.get(m, 0.0)) <= 1e-9 for m in METRICS)
    return same and abs(math.log(a["wall_time_s"] / b["wall_time_s"])) < 0.25


def _label_points(fig, ax, rows) -> None:
    """Label every point with its row name, each where it overlaps no label placed before.

    Greedy: the points on the front first, then by error; for each, the first of a ring of
    offsets (growing outwards) whose text box is free; a label pushed away gets a thin leader.
    """
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    taken = []
    marks = [ax.transData.transform((r["wall_time_s"], r["error"])) for r in rows]
    offsets = [(5, 3), (5, -9), (-5, 3), (-5, -9), (0, 8), (0, -13)]
    offsets += [(dx * k, dy * k) for k in (2, 3, 4, 6) for dx, dy in ((6, 4), (6, -6), (-6, 4),
                (-6, -6), (0, 6), (0, -6), (9, 0), (-9, 0))]  # fmt: skip
    order = sorted(range(len(rows)), key=lambda i: (not rows[i]["pareto"], rows[i]["error"]))

    def label(r, dx, dy):
        far = abs(dx) > 10 or abs(dy) > 14
        return ax.annotate(
            r["name"], (r["wall_time_s"], r["error"]), xytext=(dx, dy),
            textcoords="offset points", fontsize=7.5 if r["pareto"] else 6.5,
            fontweight="bold" if r["pareto"] else None, zorder=5,
            ha="left" if dx >= 0 else "right", va="bottom" if dy >= 0 else "top",
            arrowprops=dict(arrowstyle="-", lw=0.4, color="0.5") if far else None,
        )  # fmt: skip

    for i in order:
        r = rows[i]
        for dx, dy in offsets:
            text = label(r, dx, dy)
            box = text.get_window_extent(renderer).expanded(1.05, 1.15)
            free = not any(box.overlaps(b) for b in taken) and not any(
                box.contains(*m) for j, m in enumerate(marks) if j != i
            )
            if free or (dx, dy) == offsets[-1]:
                taken.append(box)
                break
            text.remove()


def _source_version() -> str:
    """Return the package version and, in a git checkout, its commit (``+dirty`` if edited)."""
    import subprocess

    from ._version import __version__

    root = Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
             "lavahazard"], capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return __version__
    return f"{__version__} (git {commit}{'+dirty' if dirty else ''})"


def machine() -> dict[str, str]:
    """Where the sweep ran: platform, processor, CPU count, Python and Numba versions."""
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "source": _source_version(),
        "platform": platform.platform(),
        "cpu": cpu,
        "cpu_count": str(os.cpu_count()),
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numba_threads": str(numba.get_num_threads()),
    }


@dataclass
class SweepResult:
    """The rows of a sweep and what came out of them."""

    results: list[dict]
    cases: tuple[Case, ...]
    machine: dict[str, str]
    started: str
    seconds: float
    warm_up_seconds: float
    bias: dict[str, float]
    implicit: bool | None
    orders: dict[str, dict[str, float]]
    files: list[Path]


def against_reference(r: dict, bias: dict[str, float]) -> dict[str, float]:
    """A row's errors against the converged thin-layer solution instead of the analytical one.

    ``(1 + e) / (1 + b) - 1`` for each metric of error ``e`` and bias ``b``, and ``error``,
    their root mean square.
    """
    out = {m: (1.0 + r[m]) / (1.0 + bias.get(m, 0.0)) - 1.0 for m in METRICS if m in r}
    out["error"] = float(np.sqrt(np.mean(np.square(list(out.values())))))
    return out


def _resolution_study(results: Sequence[dict], integrator: str) -> list[dict]:
    groups = ("baseline", "spacing") if integrator == "euler" else ("spacing x integrator",)
    pts = [r for r in results if r["group"] in groups and r["status"] == "ok"]
    if integrator == "heun":
        pts += [r for r in results if r["name"] == "heun" and r["status"] == "ok"]
    return sorted(pts, key=lambda r: r["particle_spacing"])


def _orders(results: Sequence[dict], bias: dict[str, float]) -> dict[str, dict[str, float]]:
    """Convergence order of every metric, for each integrator's resolution study.

    Keys ``"euler"`` and ``"heun"`` (against the analytical solutions) and the same with
    ``" vs reference"`` (against the converged thin-layer solutions, :func:`against_reference`).
    """
    out: dict[str, dict[str, float]] = {}
    for integrator in ("euler", "heun"):
        pts = _resolution_study(results, integrator)
        if len({r["particle_spacing"] for r in pts}) < 3:
            continue
        s = [r["particle_spacing"] for r in pts]
        keys = (*METRICS, "error")
        out[integrator] = {m: convergence_order(s, [r[m] for r in pts]) for m in keys}
        ref = [against_reference(r, bias) for r in pts]
        out[f"{integrator} vs reference"] = {
            m: convergence_order(s, [e[m] for e in ref]) for m in keys
        }
    return out


def run_accuracy_sweep(
    out_dir,
    *,
    quick: bool = False,
    rows: Sequence[Row] | None = None,
    cases: Sequence[Case] | None = None,
    report: Callable[[dict], None] | None = None,
    warm_up: bool = True,
    reference_dx: float | None = None,
) -> SweepResult:
    """Run the sweep and write ``accuracy_cost.csv`` and ``accuracy_pareto.png`` to ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Folder of the outputs (created if missing).
    quick : bool
        The quick sweep (:func:`default_rows` with ``quick=True``).
    rows, cases : optional
        Replace the default rows and cases (tests use tiny ones).
    report : callable, optional
        Called with each row's result as soon as it is done.
    warm_up : bool
        Compile the kernels before timing anything.
    reference_dx : float, optional
        Cell size of the 1-D thin-layer references (default 0.125 m, 0.25 m when quick).

    Returns
    -------
    SweepResult

    Raises
    ------
    OutputError
        If the CSV or the plot cannot be written in ``out_dir`` (checked before the sweep).
    """
    from .io import check_output_path

    # checked before anything runs: a sweep is minutes long
    csv_path = check_output_path(Path(out_dir) / "accuracy_cost.csv")
    png_path = check_output_path(Path(out_dir) / "accuracy_pareto.png")
    t0 = time.perf_counter()
    started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    cases = tuple(cases or default_cases(quick))
    warm = _warm_up(cases) if warm_up else 0.0
    implicit = None  # not looked at when the rows are given
    if rows is None:
        implicit = implicit_available()
        rows = default_rows(quick, implicit=implicit)
    results = sweep(rows, cases, report=report)
    bias = reference_biases(cases, reference_dx or (0.25 if quick else 0.125))
    seconds = time.perf_counter() - t0
    m = machine()
    files = [
        write_csv(results, csv_path, cases),
        plot_pareto(
            results,
            png_path,
            title=f"lavahazard accuracy vs cost{' (quick)' if quick else ''}: {m['cpu']}, "
            f"{m['cpu_count']} CPUs, {started[:10]}",
        ),
    ]
    orders = _orders(results, bias)
    return SweepResult(results, cases, m, started, seconds, warm, bias, implicit, orders, files)


def summary_markdown(res: SweepResult) -> str:
    """Write the sweep's findings as Markdown: machine, duration, orders, presets, front."""
    by_name = {r["name"]: r for r in res.results}
    lines = [
        f"- source: lavahazard {res.machine['source']}",
        f"- machine: {res.machine['platform']}, {res.machine['cpu']}, "
        f"{res.machine['cpu_count']} CPUs (Numba {res.machine['numba']}, Python "
        f"{res.machine['python']}); started {res.started}",
        f"- sweep: {len(res.results)} rows in {res.seconds:.0f} s "
        f"(kernel warm-up {res.warm_up_seconds:.1f} s); implicit rows: "
        + {True: "yes", False: 'no (integrator = "implicit" not available)', None: "not asked"}[
            res.implicit
        ],
    ]
    base = [r for r in res.results if r["group"] in ("baseline", "baseline repeat")]
    if base:
        walls = [r["wall_time_s"] for r in base]
        lines.append(
            f"- baseline wall time over {len(walls)} runs: "
            + ", ".join(f"{w:.2f}" for w in walls)
            + f" s (spread {100 * (max(walls) - min(walls)) / np.mean(walls):.0f} %)"
        )
    if res.bias:
        lines.append(
            "- measurement bias (the 1-D thin-layer solution from the same start, scored like a "
            "row): " + ", ".join(f"{k} {100 * v:+.2f} %" for k, v in res.bias.items())
        )
    for label, orders in res.orders.items():
        lines.append(
            f"- convergence order ({label}): "
            + ", ".join(f"{k} {v:.2f}" for k, v in orders.items())
        )
    head = " | ".join(m.removesuffix("_err") for m in METRICS)
    lines += [
        "",
        f"| row | spacing (m) | {head} | error | rel. error | wall time (s) | rel. wall time "
        "| particle-steps |",
        "|---" * (len(METRICS) + 7) + "|",
    ]
    table = [by_name.get(f"preset {p}") for p in ("fast", "balanced", "accurate")]
    table += _resolution_study(res.results, "euler")
    for r in (r for r in table if r is not None):
        errs = " | ".join(f"{100 * r[m]:+.2f} %" for m in METRICS)
        lines.append(
            f"| {r['name']} | {r['particle_spacing']:g} | {errs} | {100 * r['error']:.2f} % "
            f"| {r['relative_error']:.2f} | {r['wall_time_s']:.2f} | {r['relative_wall_time']:.2f} "
            f"| {r['particle_steps']:.3g} |"
        )
    lines += ["", "Pareto front: " + ", ".join(r["name"] for r in sorted(
        (r for r in res.results if r["pareto"]), key=lambda r: r["wall_time_s"]))]  # fmt: skip
    return "\n".join(lines) + "\n"
