r"""The volume budget a user can check from the output maps: raster lava against erupted lava.

``volume_error`` compares the particles' own volumes with what the vents emitted: it holds by
construction. This module checks what the *maps* hold. At each snapshot time ``t_k``

.. math::

    V_\mathrm{raster}(t_k) = \Delta x^2 \sum_\mathrm{nodes} h_k
        + \Delta x^2 \sum_\mathrm{nodes} d_k + V_\mathrm{out}(t_k),
    \qquad
    e_k = \frac{V_\mathrm{raster}(t_k) - V_\mathrm{emitted}(t_k)}{V_\mathrm{emitted}(t_k)},

with ``h_k`` the lava thickness snapshot, ``d_k`` the solidified deposit then (an output of its
own with ``solidification``), ``V_out`` the lava that left the domain and ``V_emitted`` the
initial body plus what the vents emitted. :func:`raster_volume_error` computes ``e_k`` from a
result dataset alone; :func:`lavahazard.simulate` stores it as ``raster_volume_error(time)``,
with its tolerance ``raster_volume_tolerance(time)`` and the same two at the end of the run as
attributes.

The tolerance of the columns reconstruction: rounding
-----------------------------------------------------

With ``[output] reconstruction = "columns"`` (the default) each particle's kernel weights are
normalised on the raster's lattice (:func:`lavahazard.recording.raster_kernels`), so the raster
holds ``sum_j V_j`` to floating-point rounding wherever the supports lie on the raster: ``Q`` and
``sigma`` below are zero, and the tolerance is :data:`STORAGE_ROUNDING` (the maps are written as
float32, whose rounding of each node's thickness is at most ``2^-24`` of it: a file's sum is
within that share of the map's) plus :data:`ROUNDING`.

The tolerance of the kernel reconstruction: its quadrature error at the raster's spacing
----------------------------------------------------------------------------------------

With ``reconstruction = "kernel"`` the map is ``h(x) = sum_j V_j W(|x - x_j|, l_j)`` with the
Poly6 kernel ``W(r, l) = 4 / (pi l^8) (l^2 - r^2)^3``, which integrates to one, so ``integral h dA =
sum_j V_j`` exactly; the raster sum ``dx^2 sum_nodes h`` is that integral by the rectangle
rule. By the Poisson summation formula, for one particle

.. math::

    \Delta x^2 \sum_{m,n} W(|x_{mn} - x_j|, l) = \sum_{\mathbf{k}} \hat W(|\mathbf{k}| l)\,
        e^{i \mathbf{k}\cdot \mathbf{x}_j}, \qquad \mathbf{k} = \frac{2\pi}{\Delta x}(p, q),

where ``\hat W(z) = 384 J_4(z) / z^4`` is the kernel's normalised 2-D Fourier transform
(``\int (1-r^2)^3_+ e^{-i k\cdot x} d^2x = 96 \pi J_4(k) / k^4`` over ``\int (1-r^2)^3_+ d^2x =
\pi/4``; ``\hat W(0) = 1``). The ``k = 0`` term is ``V_j``; the others are the error, a
periodic function of the particle's offset within a raster cell with zero mean. Particles lie
at offsets unrelated to the raster, so the errors of different particles are independent with
zero mean and variance ``V_j^2 S(l_j / dx)`` (Parseval over the offset), with

.. math::

    S(\rho) = \sum_{(p, q) \neq 0} \hat W\!\left(2\pi \rho \sqrt{p^2 + q^2}\right)^2 .

The raster's error on ``n`` particles is then a sum of independent terms, of standard
deviation ``sigma = sqrt(sum_j V_j^2 S(l_j / dx))``. Particles are not always independent of
the raster: an initial body is a lattice, and a lattice of the raster's own spacing puts every
particle at the same offset, so their errors add up (-36 % at ``l = dx``, -1.3 % at
``l = 2 dx`` for a lattice of spacing ``dx`` at half-cell offsets). That coherent part is
computed: the sum above on the 24 shortest lattice vectors (``|p|, |q| <= 2``),

.. math::

    Q = \sum_{0 < |p|, |q| \le 2} \sum_j V_j \hat W(|\mathbf{k}| l_j)
        \cos(\mathbf{k} \cdot (\mathbf{x}_j - \mathbf{x}_0)),

which predicts the raster's quadrature error to a few percent of itself for random particles
and for lattices (-0.3634 measured, -0.3651 predicted on the lattice above; ``Q`` is
:func:`raster_quadrature_error`). ``sqrt(S)`` is the root-mean-square
error of one particle: 0.59 at ``l = 0.75 dx``, 0.16 at ``l = dx``, 0.027 at ``1.5 dx``,
0.0070 at ``2 dx``, 0.0011 at ``3 dx``; 200 draws of 50 random particles measured 0.092,
0.022, 0.0037, 0.0011 and 0.00016 for ``sigma / sum V`` against 0.083, 0.022, 0.0038, 0.0010
and 0.00015 predicted (``tests/test_budget.py`` checks this on fresh draws). The tolerance
is ``|Q|`` plus :data:`N_SIGMA` such deviations of the particles at the snapshot (a bound on
the terms beyond those ``Q`` sums, counted in full), over the emitted volume, plus
:data:`STORAGE_ROUNDING` and :data:`ROUNDING` for the floating-point sums. The solidified
deposit adds no quadrature error: each frozen particle's weights are normalised on the raster
(:mod:`lavahazard.sph.deposition`).

What it catches
---------------

Lava the maps do not hold: a kernel reaching past the raster's edge (its nodes are not there),
and with ``reconstruction = "kernel"`` the tails over closed (nodata, sea) nodes, where the maps
hold nothing (the columns and the deposit give those nodes' share to the land's). These are
one-sided (``e_k < 0``) and grow with the lava there, while the quadrature error is a random few
``sigma``; the result's ``max_raster_volume_error_ratio`` (the largest ``|e_k|`` over its
tolerance) above 1 says so, and ``lavahazard run`` prints it.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .recording import snapshot_indices

__all__ = [
    "N_SIGMA",
    "ROUNDING",
    "STORAGE_ROUNDING",
    "VolumeBudget",
    "quadrature_variance",
    "raster_quadrature_error",
    "raster_volume_error",
    "raster_volume_sigma",
    "tolerance",
]

#: Standard deviations of the quadrature error the tolerance allows: a Gaussian exceeds five
#: in 6e-7 of the draws, so a run's dozens of snapshots do not raise a false alarm.
N_SIGMA = 5.0
#: Relative error of the floating-point sums (``~1e-16`` per term over up to 1e8 nodes).
ROUNDING = 1e-8
#: Relative rounding of a thickness map stored as float32 (:func:`lavahazard.io.write_netcdf`),
#: at most ``2^-24`` of each node's value, so of their sum.
STORAGE_ROUNDING = 2.0**-24

# S has deep, narrow minima (the zeros of J_4 on the nearest shells): a fine table, read by
# linear interpolation, which overestimates S at a minimum rather than missing it
_RATIO_TABLE = np.geomspace(0.05, 50.0, 2000)
_TERMS = 20  # shells |k| dx / 2 pi <= 20: the ones beyond add below 1e-3 of S where S > 1e-8


def _kernel_transform(z):
    """The Poly6 kernel's normalised 2-D Fourier transform ``384 J_4(z) / z^4``."""
    from scipy.special import jv

    z = np.asarray(z, dtype=float)
    safe = np.maximum(z, 1e-3)
    return np.where(z > 1e-3, 384.0 * jv(4, safe) / safe**4, 1.0 - z**2 / 10.0)


@functools.lru_cache(maxsize=1)
def _variance_table():
    p = np.arange(-_TERMS, _TERMS + 1)
    pp, qq = np.meshgrid(p, p)
    m = (pp**2 + qq**2).ravel()
    # the lattice's shells |k|^2 = p^2 + q^2 (within the disc |k| <= _TERMS), with their counts
    shells, count = np.unique(m[(m > 0) & (m <= _TERMS**2)], return_counts=True)
    k = np.sqrt(shells.astype(float))
    out = np.empty(_RATIO_TABLE.size)
    for i in range(0, _RATIO_TABLE.size, 500):  # blocks of a few MB
        z = 2.0 * math.pi * np.outer(_RATIO_TABLE[i : i + 500], k)
        out[i : i + 500] = (_kernel_transform(z) ** 2) @ count
    return out


def quadrature_variance(ratio):
    """``S(l / dx)``: the variance of one unit particle's raster volume over its cell offset.

    Parameters
    ----------
    ratio : array_like of float
        Support radius over raster spacing, ``l / dx``.

    Returns
    -------
    ndarray of float
        ``S``, interpolated linearly in a table over ``log(l / dx)`` from 0.05 to 50 (the
        lattice sum on the shells ``p^2 + q^2 <= 400``); beyond its ends the end values
        (``S`` only grows below 0.05, where the kernel is far narrower than a cell, and is
        below 1e-14 beyond 50).
    """
    r = np.clip(np.asarray(ratio, dtype=float), _RATIO_TABLE[0], _RATIO_TABLE[-1])
    return np.interp(np.log(r), np.log(_RATIO_TABLE), _variance_table())


#: The lattice vectors ``(p, q)`` of :func:`raster_quadrature_error`, one of each pair ``+-k``.
LOW_VECTORS = tuple((p, q) for p in range(3) for q in range(-2, 3) if p > 0 or q > 0)


def raster_quadrature_error(x, y, volume, smoothing, x0, y0, dx) -> float:
    """``Q`` (m3): the raster's quadrature error these particles predict (module docstring).

    Parameters
    ----------
    x, y, volume, smoothing : ndarray of float, shape (n_particles,)
        Particle positions (m), volumes (m3) and support radii (m).
    x0, y0, dx : float
        The raster's origin and spacing (m).
    """
    q_sum = 0.0
    for p, q in LOW_VECTORS:
        kx, ky = 2.0 * math.pi * p / dx, 2.0 * math.pi * q / dx
        w = _kernel_transform(math.hypot(kx, ky) * smoothing)
        q_sum += 2.0 * float(np.sum(volume * w * np.cos(kx * (x - x0) + ky * (y - y0))))
    return q_sum


def raster_volume_sigma(volume, smoothing, dx) -> float:
    """Standard deviation (m3) of the raster's volume error for these particles.

    Parameters
    ----------
    volume, smoothing : ndarray of float, shape (n_particles,)
        Particle volumes (m3) and support radii (m).
    dx : float
        Raster spacing (m).
    """
    if volume.size == 0:
        return 0.0
    return float(np.sqrt(np.sum(volume**2 * quadrature_variance(smoothing / dx))))


class VolumeBudget:
    """What the maps' budget needs at each snapshot besides the thickness maps.

    The emitted, outflow and solidified volumes (m3), the quadrature ``sigma`` and ``Q`` (m3)
    of the particles then (:func:`raster_volume_sigma`, :func:`raster_quadrature_error`)
    and, with ``solidification``, the deposit map (m). :func:`lavahazard.simulate` records
    it wherever the :class:`~lavahazard.recording.GridRecorder` records.

    Parameters
    ----------
    snapshot_times : sequence of float
        The recorder's snapshot times (s).
    shape : tuple of int
        The raster's ``(n_rows, n_cols)``.
    deposit : bool
        Keep the deposit map at each snapshot.
    reconstruction : {"columns", "kernel"}
        The recorder's reconstruction (:func:`solver_quadrature`).
    """

    def __init__(self, snapshot_times, shape, deposit=False, reconstruction="columns"):
        self.reconstruction = reconstruction
        self.snapshot_times = np.asarray(sorted(snapshot_times), dtype=float)
        k = len(self.snapshot_times)
        self.emitted = np.zeros(k)
        self.outflow = np.zeros(k)
        self.solidified = np.zeros(k)
        self.sigma = np.zeros(k)
        self.coherent = np.zeros(k)
        self.deposit = np.zeros((k, *shape)) if deposit else None

    def record(self, t, solver):
        """Keep the budget's terms if ``t`` (s) is a snapshot time (as the recorder decides)."""
        k = snapshot_indices(self.snapshot_times, t)
        if k.size:
            self._keep(k, solver)

    def fill_after(self, t, solver):
        """Snapshots after an early stop at ``t`` (s) hold the state at ``t``."""
        k = np.flatnonzero(self.snapshot_times > t)
        if k.size:
            self._keep(k, solver)

    def _keep(self, k, solver):
        self.emitted[k] = solver.emitted_volume
        self.outflow[k] = solver.outflow_volume
        self.solidified[k] = solver.solidified_volume
        self.sigma[k], self.coherent[k] = solver_quadrature(solver, self.reconstruction)
        if self.deposit is not None:
            self.deposit[k] = solver.deposit

    def variables(self) -> dict:
        """The budget's per-snapshot output variables (``time``), by name."""
        out = {
            "emitted_volume": (("time",), self.emitted),
            "outflow_volume": (("time",), self.outflow),
            "solidified_volume": (("time",), self.solidified),
            "raster_volume_tolerance": (
                ("time",),
                tolerance(self.sigma, self.coherent, self.emitted),
            ),
        }
        if self.deposit is not None:
            out["deposit_thickness_snapshots"] = self.deposit
        return out


def solver_quadrature(solver, reconstruction="columns") -> tuple[float, float]:
    """``(sigma, Q)`` (m3) of a solver's particles on its raster, drawn by ``reconstruction``.

    Both zero for ``"columns"``, whose weights are normalised on the raster; the Poly6 kernel's
    quadrature error (module docstring) for ``"kernel"``.
    """
    if reconstruction == "columns":
        return 0.0, 0.0
    ta = solver.terrain
    sigma = raster_volume_sigma(solver.volume, solver.smoothing, ta.dx)
    q = raster_quadrature_error(
        solver.x, solver.y, solver.volume, solver.smoothing, ta.x0, ta.y0, ta.dx
    )
    return sigma, q


def tolerance(sigma, coherent, emitted):
    """Relative tolerance of the raster budget.

    ``(|Q| + N_SIGMA sigma) / emitted + STORAGE_ROUNDING + ROUNDING``.
    """
    sigma, emitted = np.asarray(sigma, dtype=float), np.asarray(emitted, dtype=float)
    bound = np.abs(np.asarray(coherent, dtype=float)) + N_SIGMA * sigma
    rel = np.divide(bound, emitted, out=np.zeros_like(bound), where=emitted > 0.0)
    return rel + STORAGE_ROUNDING + ROUNDING


def _raster_sum(a, dx):
    return np.nansum(np.asarray(a, dtype=float), axis=(-2, -1)) * dx * dx


def raster_volume_error(ds):
    """The maps' budget of a result: per snapshot, and at the end of the run.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`lavahazard.simulate` (or the file it was written to).

    Returns
    -------
    per_snapshot : ndarray of float, shape (n_time,)
        ``(dx^2 sum h_k + dx^2 sum d_k + outflow_k - emitted_k) / emitted_k``, from
        ``lava_thickness_snapshots``, ``deposit_thickness_snapshots`` (with solidification),
        ``outflow_volume`` and ``emitted_volume`` (0 where nothing was emitted yet).
    final : float
        The same from ``lava_thickness``, ``deposit_thickness`` and the attributes
        ``outflow_volume_m3`` and ``emitted_volume_m3``.
    """
    x = ds["x"].values
    dx = float(x[1] - x[0])
    per = np.zeros(0)
    if "lava_thickness_snapshots" in ds:
        total = _raster_sum(ds["lava_thickness_snapshots"].values, dx)
        if "deposit_thickness_snapshots" in ds:
            total = total + _raster_sum(ds["deposit_thickness_snapshots"].values, dx)
        total = total + ds["outflow_volume"].values
        emitted = ds["emitted_volume"].values
        per = np.divide(total - emitted, emitted, out=np.zeros_like(total), where=emitted > 0.0)
    total = _raster_sum(ds["lava_thickness"].values, dx)
    if "deposit_thickness" in ds:
        total += _raster_sum(ds["deposit_thickness"].values, dx)
    total += float(ds.attrs["outflow_volume_m3"])
    emitted = float(ds.attrs["emitted_volume_m3"])
    final = (total - emitted) / emitted if emitted > 0.0 else 0.0
    return per, final
