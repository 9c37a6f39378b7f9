"""Analytical solutions the solver is validated against (Huppert 1982), and how fronts are measured.

Axisymmetric viscous gravity currents on a horizontal plane,
``dh/dt = (beta / r) d/dr(r h^3 dh/dr)`` with ``beta = g / (3 nu)``, ``nu = mu / rho``
(Huppert 1982):

- constant volume ``V``: ``r_N(t) = 0.8941 (beta V^3 t)^(1/8)`` and
  ``h(r, t) = [4 V / (3 pi r_N^2)] (1 - r^2 / r_N^2)^(1/3)``;
- constant flux ``Q``: ``r_N(t) = zeta_N (beta Q^3)^(1/8) t^(1/2)``, ``zeta_N = 0.7150``, with a
  shape obtained by integrating the similarity ODE (:func:`constant_flux_profile`).

The front is measured by the volume-weighted second moment of the thickness,
``r_N = sqrt(<r^2> / c)`` with ``<r^2> = sum r^2 h / sum h`` and ``c`` the moment of the
similarity shape: ``c = 3/7`` for the constant-volume profile (exact), and the
numerically integrated value (0.40393) for constant flux. A moment is insensitive to the
kernel's smoothing of the front (it adds ``l^2/5`` per particle to ``<r^2>``), unlike a
thickness threshold (:func:`threshold_front`), which moves outward by up to one support radius
when the maps are drawn with the whole kernels; it is compared with the radius within which the
solution is that thick (:func:`constant_volume_threshold_radius`,
:func:`constant_flux_threshold_radius`). Down a slope the front is where the thickness comes
down through a level (:func:`level_crossing`).

A steady source on an inclined plane (Smith 1973): far enough downslope that the slope's
along-flow pull dominates, ``A d(h^3)/dx = B d/dy(h^3 dh/dy)`` with ``A = rho g sin(a) / (3 mu)``,
``B = rho g cos(a) / (3 mu)``, whose similarity solution is the parabola
``h = H(x) (1 - y^2 / b(x)^2)``, ``H^3 b = 35 Q / (32 A)`` (the flux) and
``b^(7/3) = (14/3) (B / A) (35 Q / (32 A))^(1/3) x``: the stream widens as ``x^(3/7)`` and thins as
``x^(-1/7)`` (:func:`smith_source_half_width`, :func:`smith_source_profile`). Its half-width is
measured by the thickness-weighted second moment across the stream, ``b = sqrt(5 <y^2>)``.

A similarity solution is what the thin-layer equation tends to, not what it gives from a
given start (a cylinder, a vent of finite radius, a box). :func:`thin_layer_1d` solves the same
equation in 1-D (axisymmetric, or across a slope) by finite volumes on a fine grid, from that
start: the reference a perfect solver of the equation would reach.

References
----------
Huppert, H. E. (1982). The propagation of two-dimensional and axisymmetric viscous
gravity currents over a rigid horizontal surface. J. Fluid Mech. 121, 43-58.
https://doi.org/10.1017/S0022112082001797
Smith, P. C. (1973). A similarity solution for slow viscous flow down an inclined plane.
J. Fluid Mech. 58, 275-288. https://doi.org/10.1017/S0022112073002594
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = [
    "constant_volume_front",
    "constant_volume_profile",
    "constant_flux_front",
    "constant_flux_profile",
    "constant_flux_threshold_radius",
    "constant_volume_threshold_radius",
    "moment_front",
    "threshold_front",
    "level_crossing",
    "smith_source_half_width",
    "smith_source_profile",
    "thin_layer_1d",
    "r_cells",
    "CONSTANT_VOLUME_MOMENT",
]

#: ``<r^2> / r_N^2`` of the constant-volume similarity profile (exact: 3/7).
CONSTANT_VOLUME_MOMENT = 3.0 / 7.0


def constant_volume_front(t, volume, viscosity, density=2500.0, gravity=9.81):
    """Front radius (m) of an axisymmetric constant-volume current.

    ``r_N = 0.8941 (beta V^3 t)^(1/8)``.
    """
    beta = gravity * density / (3.0 * viscosity)
    return 0.8941 * (beta * volume**3 * np.asarray(t, dtype=float)) ** 0.125


def constant_volume_profile(r, t, volume, viscosity, density=2500.0, gravity=9.81):
    """Thickness (m) of the constant-volume similarity solution at ``r`` (m), ``t`` (s)."""
    rn = constant_volume_front(t, volume, viscosity, density, gravity)
    s = np.clip(1.0 - (np.asarray(r, dtype=float) / rn) ** 2, 0.0, None)
    return 4.0 * volume / (3.0 * math.pi * rn**2) * s ** (1.0 / 3.0)


@lru_cache(maxsize=1)
def constant_flux_profile(n=200_001):
    """Similarity shape of the constant-flux current, by integrating its ODE.

    With ``h = (Q/beta)^(1/4) f(zeta)`` and ``zeta = r / ((beta Q^3)^(1/8) t^(1/2))`` the
    thin-layer equation becomes ``(zeta f^3 f')' / zeta + zeta f' / 2 = 0``, ``f(zeta_N) = 0``,
    ``2 pi integral zeta f dzeta = 1``. It is integrated inward from the front, where
    ``f ~ (3 (1 - zeta) / 2)^(1/3)`` for ``zeta_N = 1``, and rescaled by the symmetry
    ``f_b(zeta) = b^(2/3) f_1(zeta / b)`` to unit volume.

    Returns
    -------
    zeta_n : float
        Front position of the unit-volume shape (Huppert's 0.7150).
    moment : float
        ``<zeta^2> / zeta_N^2``, the volume-weighted second moment of the shape.
    zeta, f : ndarray of float
        The shape on ``(0, zeta_N)``.
    """
    from scipy.integrate import solve_ivp

    def rhs(z, y):
        f, flux = y
        fp = flux / (z * f**3)
        return [fp, -z * z * fp / 2.0]

    z0 = 1.0 - 1e-6
    f0 = (1.5 * (1.0 - z0)) ** (1.0 / 3.0)
    fp0 = -0.5 / f0**2
    sol = solve_ivp(
        rhs, [z0, 1e-6], [f0, z0 * f0**3 * fp0], rtol=1e-10, atol=1e-12, dense_output=True
    )
    zz = np.linspace(1e-6, z0, n)
    ff = sol.sol(zz)[0]
    m0 = np.trapezoid(zz * ff, zz)
    b = (2.0 * math.pi * m0) ** (-3.0 / 8.0)
    moment = float(np.trapezoid(zz**3 * ff, zz) / m0)
    return float(b), moment, zz * b, ff * b ** (2.0 / 3.0)


def constant_flux_front(t, rate, viscosity, density=2500.0, gravity=9.81, zeta_n=0.7150):
    """Front radius (m) of an axisymmetric constant-flux current.

    ``r_N = zeta_N (beta Q^3)^(1/8) t^(1/2)``.
    """
    beta = gravity * density / (3.0 * viscosity)
    return zeta_n * (beta * rate**3) ** 0.125 * np.sqrt(np.asarray(t, dtype=float))


def smith_source_half_width(x, rate, viscosity, slope_deg, density=2500.0, gravity=9.81):
    """Half-width (m) of a steady viscous stream ``x`` metres down an inclined plane from its vent.

    Smith (1973): ``b = [(14/3) cot(a) (35 Q / (32 A))^(1/3) x]^(3/7)``,
    ``A = rho g sin(a) / (3 mu)``.

    Parameters
    ----------
    x : float or array_like
        Distance down the slope from the source (m), ``>= 0``.
    rate : float
        The source's volume flux ``Q`` (m3 s-1).
    viscosity : float
        Dynamic viscosity ``mu`` (Pa s).
    slope_deg : float
        The plane's slope ``a`` (degrees), in (0, 90).
    density, gravity : float
        ``rho`` (kg m-3) and ``g`` (m s-2).

    Returns
    -------
    ndarray of float
        ``b`` (m), the shape of ``x``.
    """
    along = _smith_along(viscosity, slope_deg, density, gravity)
    cot = 1.0 / math.tan(math.radians(slope_deg))
    coef = (14.0 / 3.0) * cot * (35.0 * rate / (32.0 * along)) ** (1.0 / 3.0)
    return (coef * np.asarray(x, dtype=float)) ** (3.0 / 7.0)


def smith_source_profile(x, y, rate, viscosity, slope_deg, density=2500.0, gravity=9.81):
    """Thickness (m) of Smith's (1973) steady stream at ``x`` down the slope, ``y`` across it (m).

    ``h = H (1 - y^2 / b^2)`` within the half-width ``b`` (:func:`smith_source_half_width`),
    0 beyond, with ``H = (35 Q / (32 A b))^(1/3)``; parameters as there, ``y`` (m) an array or
    a float broadcast against ``x``. Returns the thickness (m), the broadcast shape.
    """
    b = smith_source_half_width(x, rate, viscosity, slope_deg, density, gravity)
    along = _smith_along(viscosity, slope_deg, density, gravity)
    crest = (35.0 * rate / (32.0 * along * b)) ** (1.0 / 3.0)
    return np.where(np.abs(y) < b, crest * (1.0 - (np.asarray(y) / b) ** 2), 0.0)


def _smith_along(viscosity, slope_deg, density, gravity):
    """``A = rho g sin(a) / (3 mu)`` (m-1 s-1): the flux per ``h^3`` down the slope."""
    return density * gravity * math.sin(math.radians(slope_deg)) / (3.0 * viscosity)


def constant_volume_threshold_radius(threshold, t, volume, viscosity, density=2500.0,
                                     gravity=9.81):  # fmt: skip
    """Radius (m) within which the constant-volume solution is at least ``threshold`` (m) thick.

    ``r_N sqrt(1 - (threshold / h_0)^3)`` with ``h_0 = 4 V / (3 pi r_N^2)`` the centre thickness;
    0 where the centre is thinner than ``threshold``.
    """
    rn = constant_volume_front(t, volume, viscosity, density, gravity)
    h0 = 4.0 * volume / (3.0 * math.pi * rn**2)
    return rn * np.sqrt(np.clip(1.0 - (threshold / h0) ** 3, 0.0, None))


def constant_flux_threshold_radius(threshold, t, rate, viscosity, density=2500.0, gravity=9.81):
    """Radius (m) within which the constant-flux solution is at least ``threshold`` (m) thick.

    From the integrated similarity shape (:func:`constant_flux_profile`, front at ``zeta_N =
    0.71502``), ``h = (Q / beta)^(1/4) f(zeta)``, ``r = zeta (beta Q^3)^(1/8) t^(1/2)``.
    """
    beta = gravity * density / (3.0 * viscosity)
    _, _, zeta, f = constant_flux_profile()
    # the shape decreases outward: the outermost zeta with f >= the scaled threshold
    above = f >= threshold / (rate / beta) ** 0.25
    z = float(zeta[above].max()) if above.any() else 0.0
    return z * (beta * rate**3) ** 0.125 * np.sqrt(np.asarray(t, dtype=float))


def moment_front(thickness, x, y, centre, moment):
    """Front radius (m) from the second moment of a thickness raster, ``sqrt(<r^2> / moment)``.

    Parameters
    ----------
    thickness : ndarray of float, shape (n_rows, n_cols)
        Thickness at nodes (m).
    x, y : ndarray of float
        Node coordinates (m), shapes (n_cols,) and (n_rows,).
    centre : tuple of float
        Centre of the current (m).
    moment : float
        ``<r^2> / r_N^2`` of the similarity shape.
    """
    xx, yy = np.meshgrid(x - centre[0], y - centre[1])
    h = np.asarray(thickness, dtype=float)
    return float(np.sqrt(np.sum((xx**2 + yy**2) * h) / np.sum(h) / moment))


def threshold_front(thickness, x, y, centre, threshold=0.01):
    """Front radius (m) where the thickness reaches ``threshold``.

    The azimuthal mean over 64 rays of the farthest node at or above ``threshold``.
    """
    xx, yy = np.meshgrid(x - centre[0], y - centre[1])
    r = np.hypot(xx, yy)
    ang = np.arctan2(yy, xx)
    inside = np.asarray(thickness) >= threshold
    bins = np.floor((ang + math.pi) / (2 * math.pi) * 64).astype(int) % 64
    fronts = [r[inside & (bins == k)].max() for k in range(64) if np.any(inside & (bins == k))]
    return float(np.mean(fronts)) if fronts else 0.0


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
    viscosity: float,
    density: float = 2500.0,
    gravity: float = 9.81,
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
    viscosity : float
        Dynamic viscosity (Pa s).
    density, gravity : float
        Lava density (kg m-3) and gravity (m s-2).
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

    k = gravity * density / (3.0 * viscosity)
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
