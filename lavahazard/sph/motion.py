"""Velocities from the free-surface gradient (seed eq. 2 with the lubrication mobility).

For particle ``i`` the free-surface gradient is

``grad S_i = grad H_i + L_i sum_j w_ij [(S_j - S_i) - grad H_i . (x_j - x_i)] grad_i W_ij``

with ``L_i = (sum_j w_ij grad_i W_ij (x) (x_j - x_i))^-1`` the Bonet-Lok gradient
correction, which makes the sum exact for linear fields, at a front too. The bracket is
the SPH gradient of the thickness in difference form plus the terrain's departure from its
tangent plane at ``x_i``: with the correction, a lake at rest (``S`` constant) has exactly
zero gradient, whatever the terrain (well-balanced), and an isolated particle (no
neighbours) still slides down the terrain gradient ``grad H_i``. ``well_balanced = False``
gives the plain split ``grad H_i + grad h_i``.

Two pair weightings (``[numerics] gradient_form``):

- ``"adjoint"`` (the default): ``w_ij = V_j / h_i`` and ``W_ij = W_poly6(r, l_j)``, the
  kernel particle ``j`` sums its own height with (:mod:`lavahazard.sph.density`). Moving
  particle ``i`` by ``dx`` changes ``h_j`` by ``V_i grad_i W_ij . dx``, so the gradient is
  the transpose of the heights' sensitivity to the positions, weighted by the neighbours'
  volumes: near a lake at rest the linearised dynamics is then ``-E M L E^T V`` (``E`` that
  sensitivity), a diffusion whatever the smoothing lengths, and a disturbed lake comes
  back to rest. With the seed's weighting it does not once ``l`` varies in space (a lake's
  shore has twice its middle's ``l``; ``docs/validation.md``).
- ``"spiky"`` (the seed's): ``w_ij = A_j = V_j / h_j``, the particle's area, and ``W`` the
  spiky kernel with the pair's mean support radius.

References
----------
Bonet, J., & Lok, T.-S. L. (1999). Variational and momentum preservation aspects of
smooth particle hydrodynamic formulations. Comput. Methods Appl. Mech. Eng. 180,
97-115. https://doi.org/10.1016/S0045-7825(99)00051-1
"""

import math

import numba as nb
import numpy as np

from .._jit import JIT, JIT_PARALLEL
from ..physics.rheology import mobility
from .kernels import poly6_dw, spiky_dw, viscosity_laplacian
from .neighbours import cell_is_far, cell_max_radius, cells_within

# A correction matrix whose smaller eigenvalue falls below this (a particle with too few
# or collinear neighbours) is not inverted: the plain sum is used instead.
MIN_CORRECTION_EIGENVALUE = 0.05


@nb.njit(inline="always", **JIT)
def correction_inverse(mxx, mxy, myx, myy):
    """The Bonet-Lok correction ``L = M^-1``, or the identity where ``M`` is ill-conditioned.

    ``M = sum_j A_j grad W_ij (x) (x_j - x_i)``; it is not inverted when the smaller eigenvalue
    of its symmetric part is below :data:`MIN_CORRECTION_EIGENVALUE` (too few or collinear
    neighbours), and the plain sum is used instead.

    Returns
    -------
    lxx, lxy, lyx, lyy : float
    """
    tr = 0.5 * (mxx + myy)
    off = 0.5 * (mxy + myx)
    dif = 0.5 * (mxx - myy)
    lam_min = tr - math.sqrt(dif * dif + off * off)
    det = mxx * myy - mxy * myx
    if lam_min > MIN_CORRECTION_EIGENVALUE and det > 0.0:
        return myy / det, -mxy / det, -myx / det, mxx / det
    return 1.0, 0.0, 0.0, 1.0


@nb.njit(inline="always", **JIT)
def pair_weight(r, lij, volume_j, thickness_i, thickness_j, adjoint):
    """``-W'(r)/r`` (m-4) and the pair's weight ``w_ij`` (m2) of the surface gradient.

    ``adjoint``: Poly6 at ``lij = l_j`` and ``V_j / h_i``; else spiky at the pair's mean
    radius and the area ``V_j / h_j`` (the module docstring).
    """
    if adjoint:
        return -poly6_dw(r, lij) / r, volume_j / thickness_i
    return -spiky_dw(r, lij) / r, volume_j / thickness_j


@nb.njit(inline="always", **JIT)
def capped_push(px, py, area, reference_area):
    """A particle's summed push ``(px, py)`` (m), at most a quarter of its local spacing.

    Many contacts add up; a quarter of ``sqrt(min(A, A_ref))`` a step keeps a crowd from
    being thrown apart in one step.
    """
    p = math.sqrt(px * px + py * py)
    cap = 0.25 * math.sqrt(min(area, reference_area))
    if p > cap:
        s = cap / p
        return px * s, py * s
    return px, py


@nb.njit(inline="always", **JIT)
def separation_push(i, j, rx, ry, r2, area_i, area_j, alpha, area_ref):
    """Push (m) on particle ``i`` from ``j`` when they are closer than ``alpha`` local spacings.

    The local spacing of a pair is ``s_ij = sqrt(min(A_i, A_j, A_ref))``, ``A = V/h`` a
    column's area and ``A_ref = V/h_ref`` the nominal one: the smallest, because at a front
    the SPH thickness falls towards zero and a thin column's area grows without bound, while
    the particles there stay about as close as in the body. (With the mean of the areas, at
    ``alpha = 0.5`` and 4 m particles, the constant-volume front was +3.0/+2.8/+2.7 % at
    600/1800/3600 s against +2.0/+1.9/+1.8 % with the smallest.) Thick lava keeps its own,
    closer spacing. A pair
    closer than ``alpha s_ij`` is pushed apart along the line joining them, each particle by
    a quarter of the overlap ``alpha s_ij - r``: a pair meets the minimum separation after a
    few steps. Coincident particles (``r = 0``) part along a direction fixed by their indices
    (opposite for the two).

    Parameters
    ----------
    i, j : int
        The particles.
    rx, ry, r2 : float
        ``x_j - x_i``, ``y_j - y_i`` (m) and the squared distance (m2).
    area_i, area_j, area_ref : float
        Column areas ``V/h`` and the nominal ``V/h_ref`` (m2).
    alpha : float
        Minimum separation in local spacings.

    Returns
    -------
    px, py : float
    """
    d2 = alpha * alpha * min(area_i, area_j, area_ref)
    if r2 >= d2:  # the common case, decided without a square root
        return 0.0, 0.0
    d_min = math.sqrt(d2)
    if r2 == 0.0:
        k = min(i, j)
        angle = 2.399963229728653 * k  # the golden angle: pairs part in varied directions
        sign = 1.0 if i < j else -1.0
        return sign * 0.25 * d_min * math.cos(angle), sign * 0.25 * d_min * math.sin(angle)
    r = math.sqrt(r2)
    f = -0.25 * (d_min - r) / r
    return f * rx, f * ry


@nb.njit(**JIT_PARALLEL)
def surface_gradient(
    x, y, volume, thickness, smoothing, terrain_z, terrain_gx, terrain_gy,
    cell_start, x_min, y_min, cell_size, n_cx, n_cy,
    well_balanced, correct, adjoint, out_gx, out_gy,
    rheology, density, gravity, viscosity, yield_strength, out_mobility,
    separation, reference_area, out_px, out_py,
):  # fmt: skip
    """Free-surface gradient ``grad S`` (1), the rheology's mobility and the separation push.

    The gradient is the corrected SPH sum of the module docstring; the mobility ``M``
    (m s-1, ``u = -M grad S`` in the lubrication limit) comes from
    :func:`lavahazard.physics.rheology.mobility`, evaluated in the same loop to save a pass.

    Parameters
    ----------
    x, y, volume, thickness, smoothing : ndarray of float, shape (n,)
        Positions (m), volumes (m3), thickness (m), support radius (m), in cell order.
    terrain_z, terrain_gx, terrain_gy : ndarray of float, shape (n,)
        Terrain elevation (m) and gradient (1) at the particles.
    cell_start, x_min, y_min, cell_size, n_cx, n_cy
        The cell list.
    well_balanced : bool
        Include the terrain departure term (lake at rest exact).
    correct : bool
        Apply the Bonet-Lok correction matrix.
    adjoint : bool
        The ``"adjoint"`` pair weighting of the module docstring (else ``"spiky"``).
    out_gx, out_gy : ndarray of float, shape (n,)
        Written and returned.
    rheology : int
        Rheology mode (see :mod:`lavahazard.physics.rheology`).
    density, gravity : float
        Lava density (kg m-3) and gravity (m s-2).
    viscosity, yield_strength : ndarray of float, shape (n,) or (1,)
        Per particle, or one value for all (Pa s, Pa).
    out_mobility : ndarray of float, shape (n,)
        Written and returned.
    separation, reference_area : float
        ``alpha`` and ``A_ref`` (m2) of :func:`separation_push` (``alpha = 0``: no push,
        ``out_px``/``out_py`` zero).
    out_px, out_py : ndarray of float, shape (n,)
        The separation push (m), written.
    """
    per_mu = 1 if viscosity.shape[0] > 1 else 0
    per_tau = 1 if yield_strength.shape[0] > 1 else 0
    l_max = smoothing.max() if smoothing.shape[0] else 0.0
    cell_l = cell_max_radius(smoothing, cell_start)
    for i in nb.prange(x.shape[0]):
        xi = x[i]
        yi = y[i]
        li = smoothing[i]
        si = thickness[i] + terrain_z[i]
        hgx = terrain_gx[i]
        hgy = terrain_gy[i]
        # adjoint: a pair is within the neighbour's l_j; spiky: within the mean radius
        reach = l_max if adjoint else 0.5 * (li + l_max)
        gx_lo, gx_hi, gy_lo, gy_hi = cells_within(
            xi, yi, reach, x_min, y_min, cell_size, n_cx, n_cy
        )
        gx = 0.0
        gy = 0.0
        px = 0.0
        py = 0.0
        ai = volume[i] / thickness[i]
        mxx = 0.0
        mxy = 0.0
        myx = 0.0
        myy = 0.0
        for cgy in range(gy_lo, gy_hi):
            row = cgy * n_cx
            for cgx in range(gx_lo, gx_hi):
                # a cell none of whose particles reaches i is skipped: same pairs, same order
                lc = cell_l[row + cgx] if adjoint else 0.5 * (li + cell_l[row + cgx])
                if cell_is_far(xi, yi, cgx, cgy, x_min, y_min, cell_size, lc):
                    continue
                for j in range(cell_start[row + cgx], cell_start[row + cgx + 1]):
                    if j == i:
                        continue
                    rx = x[j] - xi
                    ry = y[j] - yi
                    r2 = rx * rx + ry * ry
                    lij = smoothing[j] if adjoint else 0.5 * (li + smoothing[j])
                    if r2 >= lij * lij:
                        continue
                    aj = volume[j] / thickness[j]
                    if separation > 0.0:
                        dpx, dpy = separation_push(
                            i, j, rx, ry, r2, ai, aj, separation, reference_area
                        )
                        px += dpx
                        py += dpy
                    if r2 == 0.0:
                        continue
                    r = math.sqrt(r2)
                    # grad_i W(x_i - x_j) = W'(r) (x_i - x_j) / r = -W'(r) (x_j - x_i) / r
                    f, a = pair_weight(r, lij, volume[j], thickness[i], thickness[j], adjoint)
                    wx = f * rx
                    wy = f * ry
                    if well_balanced:
                        d = thickness[j] + terrain_z[j] - si - (hgx * rx + hgy * ry)
                    else:
                        d = thickness[j] - thickness[i]
                    gx += a * d * wx
                    gy += a * d * wy
                    mxx += a * wx * rx
                    mxy += a * wx * ry
                    myx += a * wy * rx
                    myy += a * wy * ry
        if correct:
            lxx, lxy, lyx, lyy = correction_inverse(mxx, mxy, myx, myy)
            gx, gy = lxx * gx + lxy * gy, lyx * gx + lyy * gy
        gx += hgx
        gy += hgy
        out_gx[i] = gx
        out_gy[i] = gy
        if separation > 0.0:
            px, py = capped_push(px, py, ai, reference_area)
        out_px[i] = px
        out_py[i] = py
        out_mobility[i] = mobility(
            thickness[i], math.sqrt(gx * gx + gy * gy), rheology, density, gravity,
            viscosity[i * per_mu], yield_strength[i * per_tau], hgx * hgx + hgy * hgy,
        )  # fmt: skip
    return out_gx, out_gy


@nb.njit(**JIT_PARALLEL)
def column_mobility(
    thickness, terrain_gx, terrain_gy, rheology, density, gravity, viscosity, yield_strength,
    out_mobility,
):  # fmt: skip
    """The rheology's mobility ``M`` (m s-1) of each column, for a law that ignores the slope.

    The value :func:`surface_gradient` writes for a law whose mobility does not depend on
    ``|grad S|`` (Newtonian, with or without temperature-dependent viscosity), without the
    neighbour sums: the grid implicit step needs the mobility only. ``viscosity`` and
    ``yield_strength`` are per particle or one value for all (Pa s, Pa), as there.
    """
    per_mu = 1 if viscosity.shape[0] > 1 else 0
    per_tau = 1 if yield_strength.shape[0] > 1 else 0
    for i in nb.prange(thickness.shape[0]):
        hgx = terrain_gx[i]
        hgy = terrain_gy[i]
        out_mobility[i] = mobility(
            thickness[i], 0.0, rheology, density, gravity, viscosity[i * per_mu],
            yield_strength[i * per_tau], hgx * hgx + hgy * hgy,
        )  # fmt: skip
    return out_mobility


@nb.njit(**JIT_PARALLEL)
def separation_pushes(
    x, y, area, cell_start, x_min, y_min, cell_size, n_cx, n_cy, separation, reference_area,
    out_px, out_py,
):  # fmt: skip
    """The separation push (m) of every particle, from column areas given per particle.

    The push of :func:`surface_gradient` (pairs closer than ``alpha`` local spacings,
    :func:`separation_push`, capped at a quarter of the local spacing) with the areas ``A``
    given rather than taken from the SPH thickness: the grid implicit step passes the area
    ``V / h`` of the thickness the grid solve left under each particle.

    Parameters
    ----------
    x, y : ndarray of float, shape (n,)
        Positions (m), in cell order.
    area : ndarray of float, shape (n,)
        Column areas ``A`` (m2).
    cell_start, x_min, y_min, cell_size, n_cx, n_cy
        The cell list; its cells must be at least ``alpha sqrt(reference_area)`` wide.
    separation, reference_area : float
        ``alpha`` and ``A_ref`` (m2) of :func:`separation_push`.
    out_px, out_py : ndarray of float, shape (n,)
        The push (m), written and returned.
    """
    reach = separation * math.sqrt(reference_area)
    for i in nb.prange(x.shape[0]):
        xi = x[i]
        yi = y[i]
        ai = area[i]
        px = 0.0
        py = 0.0
        gx_lo, gx_hi, gy_lo, gy_hi = cells_within(
            xi, yi, reach, x_min, y_min, cell_size, n_cx, n_cy
        )
        for cgy in range(gy_lo, gy_hi):
            row = cgy * n_cx
            for j in range(cell_start[row + gx_lo], cell_start[row + gx_hi]):
                if j == i:
                    continue
                rx = x[j] - xi
                ry = y[j] - yi
                dpx, dpy = separation_push(
                    i, j, rx, ry, rx * rx + ry * ry, ai, area[j], separation, reference_area
                )
                px += dpx
                py += dpy
        out_px[i], out_py[i] = capped_push(px, py, ai, reference_area)
    return out_px, out_py


@nb.njit(**JIT)
def lubrication_velocity(grad_x, grad_y, mobility_at_particle, out_ux, out_uy):
    """Velocity in the lubrication (Stokes) limit, ``u = -M grad S`` (m s-1)."""
    for i in range(grad_x.shape[0]):
        out_ux[i] = -mobility_at_particle[i] * grad_x[i]
        out_uy[i] = -mobility_at_particle[i] * grad_y[i]
    return out_ux, out_uy


@nb.njit(**JIT)
def inertial_velocity(grad_x, grad_y, mobility_at_particle, ux, uy, dt, gravity, out_ux, out_uy):
    """Velocity after ``dt`` of the shallow-water momentum equation (effect ``inertia``).

    With basal drag, ``Du/Dt = -g grad S - (g / M) u``: the drag rate ``g/M`` (s-1;
    ``3 mu/(rho h^2)`` for a Newtonian lava) makes the steady state the lubrication velocity
    ``u = -M grad S``. The drag is implicit, ``u' = (u - dt g grad S) / (1 + dt g / M)``, so
    it is stable for any drag; ``M = 0`` (an arrested Bingham column) gives ``u' = 0``.
    """
    for i in range(grad_x.shape[0]):
        m = mobility_at_particle[i]
        if m <= 0.0:
            out_ux[i] = 0.0
            out_uy[i] = 0.0
            continue
        den = 1.0 + dt * gravity / m
        out_ux[i] = (ux[i] - dt * gravity * grad_x[i]) / den
        out_uy[i] = (uy[i] - dt * gravity * grad_y[i]) / den
    return out_ux, out_uy


@nb.njit(**JIT_PARALLEL)
def smooth_velocity(
    x, y, volume, thickness, smoothing, ux, uy,
    cell_start, x_min, y_min, cell_size, n_cx, n_cy, strength, out_ux, out_uy,
):  # fmt: skip
    """The seed's viscosity term as a velocity smoothing: ``u_i <- (1 - eps) u_i + eps <u>_i``.

    ``<u>_i = sum_j A_j u_j lapW_visc(r_ij) / sum_j A_j lapW_visc(r_ij)`` is the
    neighbourhood average weighted by the (positive) viscosity-kernel Laplacian of
    seed eq. 11, self included; ``strength`` (``eps``, dimensionless, 0..1) is a numerics
    parameter.
    """
    l_max = smoothing.max() if smoothing.shape[0] else 0.0
    for i in nb.prange(x.shape[0]):
        xi = x[i]
        yi = y[i]
        li = smoothing[i]
        gx_lo, gx_hi, gy_lo, gy_hi = cells_within(
            xi, yi, 0.5 * (li + l_max), x_min, y_min, cell_size, n_cx, n_cy
        )
        sw = 0.0
        sx = 0.0
        sy = 0.0
        for cgy in range(gy_lo, gy_hi):
            row = cgy * n_cx  # a row's cells are contiguous: one range
            for j in range(cell_start[row + gx_lo], cell_start[row + gx_hi]):
                rx = x[j] - xi
                ry = y[j] - yi
                lij = 0.5 * (li + smoothing[j])
                r = math.sqrt(rx * rx + ry * ry)
                w = volume[j] / thickness[j] * viscosity_laplacian(r, lij)
                sw += w
                sx += w * ux[j]
                sy += w * uy[j]
        out_ux[i] = (1.0 - strength) * ux[i] + strength * sx / sw
        out_uy[i] = (1.0 - strength) * uy[i] + strength * sy / sw
    return out_ux, out_uy


#: Speed of the lubrication flow's kinematic wave over the particle speed: the flux
#: ``q = u h`` of a Newtonian film goes as ``h^3`` (``u ~ h^2``), so a thickness change travels
#: at ``dq/dh = 3 u``. Thin sheets on slopes (Peclet number ``tan(theta) l / h`` of tens) are
#: kinematic-wave dominated: with the particle speed alone in the advective limit, a 2 cm
#: sheet on 10 degrees grew to 1.67 h0 (``tests/stability/test_viscosity_and_thin_flows.py``);
#: with the wave speed it stays at the 1.15 h0 of its stretching front.
KINEMATIC_WAVE_FACTOR = 3.0


@nb.njit(**JIT)
def step_limits(
    smoothing, thickness, speed_x, speed_y, mobility_at_particle, wave_gravity, wave_factor=1.0
):
    """Smallest ``l/(k |u| + c)`` and ``l^2/D`` over the particles (s), and where they occur.

    ``D = M h`` is the lubrication diffusivity; ``c = sqrt(wave_gravity h)`` the gravity-wave
    speed, with ``wave_gravity = 0`` when inertia is off (no waves in the Stokes limit);
    ``k = wave_factor`` the kinematic-wave speed over the particle speed
    (:data:`KINEMATIC_WAVE_FACTOR` in the solver).

    Returns
    -------
    adv, diff : float
        ``min_i l_i/(k |u_i| + c_i)`` and ``min_i l_i^2/D_i`` (``inf`` when nothing moves).
    i_adv, i_diff : int
        The particles that set them.
    """
    adv = np.inf
    dif = np.inf
    i_adv = -1
    i_dif = -1
    for i in range(smoothing.shape[0]):
        h = thickness[i]
        v = wave_factor * math.sqrt(speed_x[i] * speed_x[i] + speed_y[i] * speed_y[i]) + math.sqrt(
            wave_gravity * h
        )
        li = smoothing[i]
        if v > 0.0:
            t = li / v
            if t < adv:
                adv = t
                i_adv = i
        d = mobility_at_particle[i] * h
        if d > 0.0:
            t = li * li / d
            if t < dif:
                dif = t
                i_dif = i
    return adv, dif, i_adv, i_dif


@nb.njit(**JIT)
def reduced_reynolds(speed_x, speed_y, mobility_at_particle, smoothing, volume, gravity, threshold):
    """The lubrication law's reduced Reynolds number ``Re* = 3 |u| M / (g l)`` over the particles.

    ``Re* = (h / l) Re``: the distance ``|u| M / g`` a column travels while basal drag brings
    it to its lubrication speed, over the smoothing length, times 3 (one pass, no temporaries).

    Returns
    -------
    re_max : float
        Largest ``Re*`` (0 when nothing moves).
    i_max : int
        The particle that has it (-1 when there are none).
    share : float
        Share of the volume whose ``Re*`` exceeds ``threshold`` (0 when there is no volume).
    """
    re_max = 0.0
    i_max = -1
    above = 0.0
    total = 0.0
    for i in range(smoothing.shape[0]):
        u = math.sqrt(speed_x[i] * speed_x[i] + speed_y[i] * speed_y[i])
        re = 3.0 * u * mobility_at_particle[i] / (gravity * smoothing[i])
        if re > re_max or i_max < 0:
            re_max = re
            i_max = i
        total += volume[i]
        if re > threshold:
            above += volume[i]
    return re_max, i_max, (above / total if total > 0.0 else 0.0)
