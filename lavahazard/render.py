"""Pictures of results: hazard maps draped on the 3-D terrain, rendered off-screen with pyvista.

:func:`hazard_map` turns a result :class:`xarray.Dataset` (see ``docs/architecture.md``) into an
RGB image and, optionally, a PNG file. :func:`thickness_texture` rasterises SPH particles into a
lava-thickness texture finer than the DEM (the seed paper's "render to texture"), and
:func:`lava_colors` colours such a texture, by thickness or by temperature.

Rendering needs no display. The plotter is always created with ``off_screen=True``; on Linux with
neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` set, VTK is told to open an EGL render window
directly (``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, only when the user has not chosen
one), which the VTK pip wheels support through Mesa's EGL; this skips VTK's noisy failed
attempt to reach an X server.

Choices this module makes for the picture
-----------------------------------------
Colour maps (all perceptually uniform, from matplotlib):
    ``"inferno"`` for thickness, temperature and every other amount; ``"viridis"`` for
    dimensionless fractions (``units = "1"``: probabilities) and densities (``units = "m-2"``);
    ``"plasma_r"`` for times (``units = "s"``), so the earliest arrival, the most urgent, is the
    brightest (yellow) and late arrival fades to dark purple.
Transparency:
    The variable is draped only where it is finite and, for amounts, above zero. For times
    (``units = "s"``) zero is a real value (lava at the vent at onset) and only NaN is left bare.
Terrain:
    A smooth-shaded surface coloured by a muted grey-brown elevation ramp (dark taupe low, pale
    stone high), lit by one directional light from the north-west (azimuth 315°) at 35° above
    the horizon plus a weak camera fill light, so that relief reads as in a cartographic
    hillshade. The lighting is VTK's: no hillshade texture is baked in, so slopes stay shaded
    the same way under the drape.
Camera:
    From the south-south-east (bearing 157.5° from the target), 35° above the horizon, fitted to
    the lava footprint padded by 30 % (``frame="lava"``) or to the whole DEM (``frame="all"``).
"""

from __future__ import annotations

import os
import sys
import textwrap
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .errors import LavaHazardError, LavaHazardWarning, OutputError, TerrainError

__all__ = ["RenderError", "hazard_map", "lava_colors", "thickness_texture"]

#: Name of the terrain variable in a result dataset.
TERRAIN_VAR = "topographic__elevation"

#: Temperature (K) drawn as fully molten, glowing lava and as cold crust by :func:`lava_colors`.
HOT_TEMPERATURE = 1400.0
CRUST_TEMPERATURE = 900.0

# Light and camera directions: bearings in degrees clockwise from north, elevations above horizon.
_LIGHT_BEARING, _LIGHT_ELEVATION = 315.0, 35.0
_CAMERA_BEARING, _CAMERA_ELEVATION = 157.5, 35.0
_FRAME_PADDING = 0.30
_VIEW_ANGLE = 30.0
_MAX_TEXTURE_SIDE = 2048
_LIFT = 3e-3  # height of the drape above the terrain, as a fraction of the framed extent
_CHUNK_ELEMENTS = 2_000_000  # particle x stencil-pixel pairs held in memory at once

# Glowing-hot to cooled-crust ramp, from CRUST_TEMPERATURE (0) to HOT_TEMPERATURE (1).
_GLOW_RAMP = (
    (0.00, (0.20, 0.17, 0.15)),  # cold crust: dark grey-brown
    (0.25, (0.36, 0.22, 0.14)),  # warm crust: brown
    (0.50, (0.72, 0.13, 0.03)),  # dull red glow
    (0.75, (1.00, 0.45, 0.02)),  # orange
    (1.00, (1.00, 0.94, 0.50)),  # yellow-white, fully molten
)
# Terrain colour by normalised elevation.
_TERRAIN_RAMP = (
    (0.0, (0.46, 0.42, 0.36)),
    (0.5, (0.64, 0.60, 0.54)),
    (1.0, (0.86, 0.84, 0.80)),
)


class RenderError(LavaHazardError, ValueError):
    """A picture cannot be made from the data given (names the variable or argument at fault)."""


# --------------------------------------------------------------------------------------------
# Particles -> texture
# --------------------------------------------------------------------------------------------


def thickness_texture(
    x_particles,
    y_particles,
    volume,
    smoothing_length,
    *,
    x_range: tuple[float, float],
    y_range: tuple[float, float],
    resolution: int | tuple[int, int],
) -> np.ndarray:
    r"""Rasterise SPH particles into a lava-thickness image ("render to texture").

    The thickness at a pixel centre :math:`\mathbf{x}` is the SPH sum

    .. math:: h(\mathbf{x}) = \sum_j V_j \, W(|\mathbf{x} - \mathbf{x}_j|, l_j),
              \qquad W(r, l) = \frac{4}{\pi l^8} (l^2 - r^2)^3 \text{ for } r < l,

    with the 2-D Poly6 kernel, which integrates to one over the plane, so that the image holds
    the particles' volume: ``h.sum() * pixel_area == volume.sum()`` for particles well inside the
    range and pixels much smaller than the smoothing lengths.

    Parameters
    ----------
    x_particles, y_particles : array_like of float, shape (n_particles,)
        Particle positions (m).
    volume : array_like of float, shape (n_particles,)
        Particle volumes (m³), non-negative.
    smoothing_length : float or array_like of float, shape (n_particles,)
        Kernel support radius :math:`l_j` of each particle (m), positive.
    x_range, y_range : tuple of float
        ``(min, max)`` edges of the image (m); pixel ``(i, j)`` covers
        ``[x_min + j dx, x_min + (j + 1) dx] x [y_min + i dy, y_min + (i + 1) dy]``.
    resolution : int or tuple of int
        Number of pixels: ``(n_rows, n_cols)``, or one int for both.

    Returns
    -------
    ndarray of float, shape (n_rows, n_cols)
        Lava thickness (m) at the pixel centres, row 0 at the south (``y_min``), like the
        ``(y, x)`` variables of a result dataset.

    Raises
    ------
    RenderError
        If the arrays disagree in shape, hold non-finite values, negative volumes or
        non-positive smoothing lengths, or if the range or resolution is empty.

    References
    ----------
    Müller, M., Charypar, D. & Gross, M. (2003). Particle-based fluid simulation for interactive
    applications. *Proc. ACM SIGGRAPH/Eurographics Symposium on Computer Animation*, 154-159.
    https://doi.org/10.2312/SCA03/154-159

    Examples
    --------
    >>> import numpy as np
    >>> h = thickness_texture([0.0], [0.0], [2.0], 10.0, x_range=(-20, 20), y_range=(-20, 20),
    ...                       resolution=80)
    >>> round(float(h.sum() * 0.5 * 0.5), 4)
    2.0
    """
    x, y, v, support = _particle_arrays(x_particles, y_particles, volume, smoothing_length)
    (out,) = _splat(x, y, support, [v], x_range=x_range, y_range=y_range, resolution=resolution)
    return out


def _particle_arrays(x, y, volume, smoothing_length, *extra):
    """Validate particle arrays and return them as 1-D float arrays of one length."""
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    v = np.asarray(volume, dtype=np.float64).ravel()
    n = x.size
    support = np.asarray(smoothing_length, dtype=np.float64)
    support = np.full(n, float(support)) if support.ndim == 0 else support.ravel()
    named = {"x": x, "y": y, "volume": v, "smoothing_length": support}
    for name, arr in extra:
        named[name] = np.asarray(arr, dtype=np.float64).ravel()
    sizes = {name: arr.size for name, arr in named.items()}
    if len(set(sizes.values())) != 1:
        raise RenderError(f"particle arrays must have one length, got sizes {sizes}")
    for name in ("x", "y", "volume", "smoothing_length"):
        if not np.isfinite(named[name]).all():
            raise RenderError(f"particle {name} holds non-finite values")
    if (v < 0).any():
        raise RenderError(f"particle volume must be >= 0 m3, got a minimum of {v.min()!r}")
    if n and (support <= 0).any():
        raise RenderError(f"smoothing_length must be > 0 m, got a minimum of {support.min()!r}")
    return tuple(named.values())


def _pixel_grid(x_range, y_range, resolution):
    """Return ``(x0, y0, dx, dy, n_rows, n_cols)`` of an image, validating the arguments."""
    try:
        x0, x1 = (float(a) for a in x_range)
        y0, y1 = (float(a) for a in y_range)
    except (TypeError, ValueError):
        raise RenderError(
            f"x_range and y_range must be (min, max) pairs, got {x_range!r}, {y_range!r}"
        ) from None
    if not (np.isfinite([x0, x1, y0, y1]).all() and x1 > x0 and y1 > y0):
        raise RenderError(
            f"x_range and y_range must be finite with min < max, got {x_range!r}, {y_range!r}"
        )
    shape = np.atleast_1d(np.asarray(resolution))
    if shape.size == 1:
        shape = np.repeat(shape, 2)
    if shape.size != 2 or not np.issubdtype(shape.dtype, np.integer) or (shape < 1).any():
        raise RenderError(
            f"resolution must be a positive int or (n_rows, n_cols), got {resolution!r}"
        )
    n_rows, n_cols = int(shape[0]), int(shape[1])
    return x0, y0, (x1 - x0) / n_cols, (y1 - y0) / n_rows, n_rows, n_cols


def _splat(x, y, support, values, *, x_range, y_range, resolution):
    """Sum ``Σ_j values_k[j] W(|x - x_j|, l_j)`` at the pixel centres for each ``values_k``.

    Particles are sorted by smoothing length and taken in chunks so that the particle x
    stencil-pixel arrays stay under ``_CHUNK_ELEMENTS`` elements.
    """
    x0, y0, dx, dy, n_rows, n_cols = _pixel_grid(x_range, y_range, resolution)
    out = np.zeros((len(values), n_rows * n_cols))
    if x.size == 0:
        return out.reshape(len(values), n_rows, n_cols)
    order = np.argsort(support, kind="stable")
    x, y, support = x[order], y[order], support[order]
    values = [np.asarray(val, dtype=np.float64)[order] for val in values]
    # Stencil half-widths (pixels) of each particle, bounded by the image size.
    kx_all = np.minimum(np.ceil(support / dx).astype(np.intp) + 1, n_cols)
    ky_all = np.minimum(np.ceil(support / dy).astype(np.intp) + 1, n_rows)
    cost = (2 * kx_all + 1) * (2 * ky_all + 1)
    start = 0
    while start < x.size:
        # Sorted by support, a chunk [start, stop) costs (stop - start) * cost[stop - 1] elements.
        k = np.arange(start + 1, x.size + 1)
        stop = start + max(1, int(np.count_nonzero((k - start) * cost[k - 1] <= _CHUNK_ELEMENTS)))
        kx, ky = int(kx_all[stop - 1]), int(ky_all[stop - 1])
        sl = slice(start, stop)
        col0 = np.floor((x[sl] - x0) / dx).astype(np.intp)
        row0 = np.floor((y[sl] - y0) / dy).astype(np.intp)
        cols = col0[:, None, None] + np.arange(-kx, kx + 1)[None, None, :]
        rows = row0[:, None, None] + np.arange(-ky, ky + 1)[None, :, None]
        rx = x0 + (cols + 0.5) * dx - x[sl, None, None]
        ry = y0 + (rows + 0.5) * dy - y[sl, None, None]
        ll = (support[sl] ** 2)[:, None, None]
        q = np.maximum(ll - (rx * rx + ry * ry), 0.0)
        w = 4.0 / (np.pi * ll**4) * q**3
        inside = (w > 0) & (cols >= 0) & (cols < n_cols) & (rows >= 0) & (rows < n_rows)
        flat = np.broadcast_to(rows * n_cols + cols, w.shape)[inside]
        for i, val in enumerate(values):
            contrib = (w * val[sl, None, None])[inside]
            out[i] += np.bincount(flat, weights=contrib, minlength=n_rows * n_cols)
        start = stop
    return out.reshape(len(values), n_rows, n_cols)


def lava_colors(
    thickness,
    temperature=None,
    *,
    cmap: str | None = None,
    clim: tuple[float, float] | None = None,
    fade: float = 0.05,
) -> np.ndarray:
    """Colour lava for display: by temperature (glowing to crusted) or by thickness.

    Parameters
    ----------
    thickness : array_like of float, shape (...)
        Lava thickness (m). Zero, negative and NaN thickness is fully transparent.
    temperature : array_like of float, shape (...), optional
        Lava temperature (K). When given, colour follows a glowing-hot to cooled-crust ramp:
        yellow-white at :data:`HOT_TEMPERATURE` (1400 K) and above, through orange and dull
        red, to dark grey-brown crust at :data:`CRUST_TEMPERATURE` (900 K) and below. NaN
        temperature is transparent.
    cmap : str, optional
        Matplotlib colour map for thickness when no temperature is given; ``"inferno"``.
    clim : tuple of float, optional
        Thickness range (m) spanned by ``cmap``; ``(0, max thickness)``. Ignored with
        ``temperature``, whose range is fixed by the ramp.
    fade : float, optional
        Thickness, as a fraction of the largest, below which lava fades linearly to
        transparent, so a rasterised flow has a soft edge rather than a dark fringe.

    Returns
    -------
    ndarray of float, shape (..., 4)
        RGBA in [0, 1].
    """
    import matplotlib as mpl

    h = np.asarray(thickness, dtype=np.float64)
    ok = np.isfinite(h) & (h > 0)
    h_max = float(h[ok].max()) if ok.any() else 1.0
    if temperature is not None:
        t = np.broadcast_to(np.asarray(temperature, dtype=np.float64), h.shape)
        ok &= np.isfinite(t)
        s = (np.nan_to_num(t, nan=CRUST_TEMPERATURE) - CRUST_TEMPERATURE) / (
            HOT_TEMPERATURE - CRUST_TEMPERATURE
        )
        rgba = _glow_cmap()(np.clip(s, 0.0, 1.0))
    else:
        lo, hi = clim if clim is not None else (0.0, h_max)
        if not hi > lo:
            hi = lo + 1.0
        norm = np.clip((np.nan_to_num(h) - lo) / (hi - lo), 0.0, 1.0)
        rgba = mpl.colormaps[cmap or "inferno"](norm)
    alpha = np.clip(np.nan_to_num(h) / (fade * h_max), 0.0, 1.0) if fade > 0 else 1.0
    rgba[..., 3] = np.where(ok, alpha, 0.0)
    return rgba


def _ramp_cmap(name, ramp):
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list(name, list(ramp))


def _glow_cmap():
    """Return the glowing-hot to cooled-crust colour map over [CRUST, HOT] temperature."""
    return _ramp_cmap("lava_glow", _GLOW_RAMP)


# --------------------------------------------------------------------------------------------
# Hazard map
# --------------------------------------------------------------------------------------------


def hazard_map(
    ds,
    var: str = "max_lava_thickness",
    *,
    path: str | os.PathLike | None = None,
    time=None,
    vertical_exaggeration: float = 1.5,
    cmap: str | None = None,
    clim: tuple[float, float] | None = None,
    title: str | None = None,
    window_size: tuple[int, int] = (1200, 900),
    frame: str = "lava",
    show_vents: bool = True,
    particles: Mapping[str, object] | None = None,
) -> np.ndarray:
    """Render a result variable draped on the 3-D terrain, off-screen.

    The terrain (``topographic__elevation``) is drawn as a smooth-shaded 3-D surface, lit from
    the north-west; the variable is draped on a copy of it lifted slightly above the ground,
    transparent where the variable is NaN or (for amounts, not times) zero. Vents are red
    spheres. A scalar bar carries the variable's long name and units. See the module docstring
    for the colour, light and camera choices.

    Parameters
    ----------
    ds : xarray.Dataset
        A result as :func:`lavahazard.simulate` returns it: ``(y, x)`` variables on ascending
        ``x``/``y`` coordinates (m), ``topographic__elevation`` (m, NaN at nodata), and optionally
        ``vent_x(vent)``, ``vent_y(vent)`` (m). Variables carry ``long_name`` and ``units``.
    var : str, optional
        Variable to drape, on ``(y, x)`` or ``(time, y, x)``.
    path : str or path-like, optional
        Where to write the image as PNG (written to a temporary file in the same folder, then
        renamed into place, so a reader never sees half a file).
    time : float or datetime-like, optional
        For a variable with a ``time`` dimension, the time to show (the nearest one is taken);
        the last time when omitted. An error for a variable without ``time``.
    vertical_exaggeration : float, optional
        Factor applied to elevations (and to nothing else).
    cmap : str, optional
        Matplotlib colour map name. Default by the variable's units: ``"plasma_r"`` for times
        (``"s"``), ``"viridis"`` for fractions (``"1"``) and densities (``"m-2"``), else
        ``"inferno"``.
    clim : tuple of float, optional
        Colour range, in the variable's units. Default: ``(0, 1)`` for fractions, else
        ``(0, max)`` with the maximum rounded up to two significant digits, taken over all
        times for a variable with a ``time`` dimension so that frames of an animation share
        one scale. Times are shown in s, min, h or d, whichever keeps the scalar-bar labels
        short (the bar title says which).
    title : str, optional
        Text at the top; the variable's ``long_name`` (with the time shown, for snapshots).
    window_size : tuple of int, optional
        ``(width, height)`` of the image in pixels.
    frame : {"lava", "all"}, optional
        ``"lava"`` fits the camera to the cells where the variable is drawn, padded by 30 %;
        ``"all"`` to the whole DEM.
    show_vents : bool, optional
        Mark ``vent_x``/``vent_y`` with red spheres when the dataset has them.
    particles : mapping, optional
        SPH particles to drape instead of ``var``: keys ``"x"``, ``"y"`` (m), ``"volume"`` (m³),
        ``"smoothing_length"`` (m) and optionally ``"temperature"`` (K), each an array of shape
        ``(n_particles,)``. Their thickness is rasterised by :func:`thickness_texture` over the
        particles' footprint, at a pixel size of a quarter of the median smoothing length (never
        coarser than the DEM spacing, at most 2048 pixels a side), coloured by
        :func:`lava_colors` and mapped onto the terrain surface with texture coordinates, so the
        flow is drawn finer than the DEM. ``var``, ``time`` apply no more; ``cmap`` and ``clim``
        apply to thickness colouring.

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
        The RGB image.

    Raises
    ------
    TerrainError
        If the dataset has no ``topographic__elevation``, or it has no finite value.
    RenderError
        If ``var`` is not in the dataset (the message lists those that can be drawn), has no
        finite value, has dimensions other than ``(y, x)`` and ``time``, or if an argument is
        out of its range.
    OutputError
        If ``path`` cannot be written.

    Warns
    -----
    LavaHazardWarning
        If the variable is zero everywhere (or the particles hold no volume): the terrain is
        drawn alone, framed whole.

    Examples
    --------
    >>> img = hazard_map(ds, "arrival_time", path="arrival.png")  # doctest: +SKIP
    >>> img.shape  # doctest: +SKIP
    (900, 1200, 3)
    """
    width, height = _check_window(window_size)
    if frame not in ("lava", "all"):
        raise RenderError(f"frame must be 'lava' or 'all', got {frame!r}")
    exag = float(vertical_exaggeration)
    if not (np.isfinite(exag) and exag > 0):
        raise RenderError(f"vertical_exaggeration must be > 0, got {vertical_exaggeration!r}")
    out_path = _check_output_path(path) if path is not None else None

    x, y, elev = _terrain(ds)
    if particles is not None:
        drape = _particle_drape(particles, x, y, cmap=cmap, clim=clim)
    else:
        drape = _variable_drape(ds, var, x, y, time=time, cmap=cmap, clim=clim)
    if drape["mask"] is None:
        warnings.warn(
            f"nothing to drape: {drape['what']} is zero everywhere; rendering the terrain only",
            LavaHazardWarning,
            stacklevel=2,
        )
    if title is None:
        title = drape["title"]

    pv = _pyvista()
    plotter = pv.Plotter(off_screen=True, window_size=(width, height))
    try:
        _draw(plotter, x, y, elev, exag, drape, ds if show_vents else None, title, frame)
        image = np.asarray(plotter.screenshot(return_img=True))
    finally:
        plotter.close()
    image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
    if out_path is not None:
        _write_png(image, out_path)
    return image


#: The system libraries the VTK wheels open at run time, by render window, and the Debian /
#: Ubuntu packages that hold them (libegl1 brings Mesa's EGL; libgl1-mesa-dri the software
#: renderer a machine without a GPU driver needs).
GL_LIBRARIES = {
    "egl": (("libEGL.so.1", "libGL.so.1"), "libegl1 libgl1 libgl1-mesa-dri"),
    "x11": (("libGL.so.1", "libX11.so.6"), "libgl1 libx11-6 libxcursor1 libgl1-mesa-dri"),
    "osmesa": (("libOSMesa.so.8",), "libosmesa6"),
}


def _pyvista():
    """Import pyvista, steering VTK to a display-less (EGL) window where there is no display.

    The OpenGL libraries that window needs are looked for first (a few milliseconds), so
    that a bare machine gets an error naming the packages to install instead of a VTK crash.
    """
    if sys.platform.startswith("linux"):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
        check_gl_libraries(os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", ""))
    import pyvista as pv

    return pv


def check_gl_libraries(window: str) -> None:
    """Check that the system OpenGL libraries of a VTK render window can be loaded (Linux).

    Parameters
    ----------
    window : str
        ``VTK_DEFAULT_OPENGL_WINDOW``: ``"vtkEGLRenderWindow"``, ``"vtkOSOpenGLRenderWindow"``
        (OSMesa), or anything else for an X11 window.

    Raises
    ------
    RenderError
        If a library is missing; the message names it and the Debian / Ubuntu packages.
    """
    import ctypes

    kind = "egl" if "EGL" in window else "osmesa" if "OSOpenGL" in window else "x11"
    names, packages = GL_LIBRARIES[kind]
    missing = []
    for name in names:
        try:
            ctypes.CDLL(name)
        except OSError:
            missing.append(name)
    if missing:
        raise RenderError(
            f"off-screen rendering needs the system OpenGL libraries {', '.join(missing)}, "
            f"which are not installed: on Debian / Ubuntu, apt-get install {packages}"
        )


def _check_window(window_size):
    try:
        width, height = (int(v) for v in window_size)
    except (TypeError, ValueError):
        raise RenderError(f"window_size must be (width, height), got {window_size!r}") from None
    if width < 16 or height < 16 or width > 16384 or height > 16384:
        raise RenderError(
            f"window_size must be between 16 and 16384 pixels a side, got {window_size!r}"
        )
    return width, height


def _check_output_path(path) -> Path:
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"cannot write the image to {str(p)!r}: it is a folder")
    if not p.parent.is_dir():
        raise OutputError(
            f"cannot write the image to {str(p)!r}: folder {str(p.parent)!r} is missing"
        )
    if not os.access(p.parent, os.W_OK):
        raise OutputError(f"cannot write the image to {str(p)!r}: folder is not writable")
    return p


def _write_png(image: np.ndarray, path: Path) -> None:
    """Write ``image`` to ``path`` as PNG atomically (temporary file, then ``os.replace``)."""
    import matplotlib.image as mpimg

    from .io import atomic_output

    with atomic_output(path, what="image") as tmp, open(tmp, "wb") as fh:
        mpimg.imsave(fh, image, format="png")


def _terrain(ds):
    """Return ascending ``x``, ``y`` (m) and elevation ``(ny, nx)`` (m, NaN at nodata)."""
    if TERRAIN_VAR not in ds.variables:
        raise TerrainError(
            f"the dataset has no terrain variable {TERRAIN_VAR!r} to render on; "
            f"it holds {sorted(map(str, ds.data_vars))}"
        )
    da = _on_yx(ds[TERRAIN_VAR], TERRAIN_VAR, TerrainError)
    x = np.asarray(da["x"], dtype=np.float64)
    y = np.asarray(da["y"], dtype=np.float64)
    elev = np.asarray(da, dtype=np.float64)
    if x.size < 2 or y.size < 2:
        raise TerrainError(f"the terrain must be at least 2 x 2 nodes, got {elev.shape}")
    if not np.isfinite(elev).any():
        raise TerrainError(f"{TERRAIN_VAR!r} has no finite value: every node is nodata")
    return x, y, elev


def _on_yx(da, name, error=RenderError):
    """Return ``da`` on ``(y, x)`` with ascending coordinates; raise ``error`` if it cannot be."""
    if set(da.dims) != {"y", "x"}:
        raise error(f"variable {name!r} must be on (y, x), got dimensions {da.dims}")
    for dim in ("x", "y"):
        if dim not in da.coords:
            raise error(f"variable {name!r} has no {dim!r} coordinate (m)")
    return da.transpose("y", "x").sortby("x").sortby("y")


def _drawable(ds) -> list[str]:
    """Names of the dataset variables :func:`hazard_map` can drape."""
    return sorted(
        str(name)
        for name, da in ds.data_vars.items()
        if {"y", "x"} <= set(da.dims) <= {"y", "x", "time"}
    )


def _default_cmap(units: str) -> str:
    if units == "s":
        return "plasma_r"
    if units in ("1", "m-2"):
        return "viridis"
    return "inferno"


def _variable_drape(ds, var, x, y, *, time, cmap, clim):
    """Select, check and mask the variable to drape; return the drape description."""
    if var not in ds.data_vars:
        raise RenderError(
            f"no variable {var!r} in the dataset; variables that can be drawn: {_drawable(ds)}"
        )
    da = ds[var]
    units = str(da.attrs.get("units", ""))
    long_name = str(da.attrs.get("long_name", var))
    title = long_name
    full = da
    if "time" in da.dims:
        if "time" not in da.coords:
            raise RenderError(f"variable {var!r} has a 'time' dimension without a coordinate")
        if time is None:
            da = da.isel(time=-1)
        else:
            try:
                da = da.sel(time=time, method="nearest")
            except (TypeError, ValueError, KeyError) as exc:
                raise RenderError(
                    f"cannot select time={time!r} in {var!r} (times: "
                    f"{np.asarray(da['time']).tolist()}): {exc}"
                ) from None
        t_attrs = ds["time"].attrs
        t_val = da["time"].values
        t_text = (
            f"{float(t_val):g} {t_attrs.get('units', '')}".strip()
            if np.issubdtype(np.asarray(t_val).dtype, np.number)
            else str(t_val)
        )
        title = f"{long_name}, t = {t_text}"
        da = da.drop_vars("time")
    elif time is not None:
        raise RenderError(f"time={time!r} given but variable {var!r} has no 'time' dimension")
    da = _on_yx(da, var)
    if da.shape != (y.size, x.size) or not (np.allclose(da["x"], x) and np.allclose(da["y"], y)):
        raise RenderError(f"variable {var!r} is not on the terrain's (y, x) grid")
    values = np.asarray(da, dtype=np.float64)
    if not np.isfinite(values).any():
        raise RenderError(f"variable {var!r} has no finite value (all NaN): nothing to render")
    is_time = units == "s"
    mask = np.isfinite(values) if is_time else np.isfinite(values) & (values > 0)
    everything = np.asarray(full, dtype=np.float64)
    finite = everything[np.isfinite(everything)]
    if clim is None:
        if units == "1":
            clim = (0.0, 1.0)
        elif is_time:
            scale, _ = _time_display_unit(float(np.abs(finite).max()))
            clim = (min(0.0, float(finite.min())), _nice_ceil(float(finite.max()) / scale) * scale)
        else:
            clim = (0.0, _nice_ceil(float(finite.max())))
    clim = _check_clim(clim)
    if is_time:  # show times in the unit that keeps the labels short
        scale, units = _time_display_unit(max(abs(clim[0]), abs(clim[1])))
        values, clim = values / scale, (clim[0] / scale, clim[1] / scale)
    unit_text = f" ({units})" if units and units != "1" else ""
    return {
        "kind": "scalars",
        "values": values,
        "mask": mask if mask.any() else None,
        "cmap": cmap or _default_cmap("s" if is_time else units),
        "clim": clim,
        "title": title,
        "bar_title": _wrap(long_name) + unit_text,
        "what": f"variable {var!r}",
        "emissive": False,
    }


def _check_clim(clim):
    try:
        lo, hi = (float(c) for c in clim)
    except (TypeError, ValueError):
        raise RenderError(f"clim must be (min, max), got {clim!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi < lo:
        raise RenderError(f"clim must be finite with min <= max, got {clim!r}")
    if hi == lo:
        pad = abs(lo) * 0.05 or 1.0
        lo, hi = lo - pad, hi + pad
    return lo, hi


def _time_display_unit(seconds: float) -> tuple[float, str]:
    """Return ``(seconds per unit, unit)``: s, min, h or d, for times up to ``seconds``."""
    for scale, unit in ((86400.0, "d"), (3600.0, "h"), (60.0, "min")):
        if seconds >= 3 * scale:
            return scale, unit
    return 1.0, "s"


def _nice_ceil(value: float) -> float:
    """Round a positive ``value`` up to two significant digits (5.99 -> 6.0), for bar labels."""
    if not (np.isfinite(value) and value > 0):
        return value
    step = 10.0 ** (np.floor(np.log10(value)) - 1)
    return float(np.ceil(value / step - 1e-9) * step)


def _wrap(text, width=48):
    return "\n".join(textwrap.wrap(text, width)) or text


def _particle_drape(particles, x, y, *, cmap, clim):
    """Rasterise particles into an RGBA texture over their footprint; return the drape."""
    missing = [k for k in ("x", "y", "volume", "smoothing_length") if k not in particles]
    if missing:
        raise RenderError(
            f"particles is missing {missing}; it needs 'x', 'y', 'volume', 'smoothing_length' "
            "and optionally 'temperature'"
        )
    extra = [("temperature", particles["temperature"])] if "temperature" in particles else []
    arrays = _particle_arrays(
        particles["x"], particles["y"], particles["volume"], particles["smoothing_length"], *extra
    )
    px, py, vol, support = arrays[:4]
    temp = arrays[4] if extra else None
    dem_dx = float(min(np.diff(x).min(), np.diff(y).min()))
    base = {
        "kind": "texture",
        "title": "lava thickness from the SPH particles"
        if temp is None
        else "lava temperature from the SPH particles",
        "what": "the particles' volume",
        "emissive": temp is not None,
        "mask": None,
    }
    if temp is None:
        base["cmap"], base["bar_title"] = cmap or "inferno", "lava thickness (m)"
    else:
        base["cmap"], base["bar_title"] = _glow_cmap(), "lava temperature (K)"
        base["clim"] = (CRUST_TEMPERATURE, HOT_TEMPERATURE)
    keep = vol > 0
    if not keep.any():
        base["clim"] = base.get("clim", (0.0, 1.0))
        return base
    px, py, vol, support = px[keep], py[keep], vol[keep], support[keep]
    l_max = float(support.max())
    xr = (max(px.min() - l_max, x[0]), min(px.max() + l_max, x[-1]))
    yr = (max(py.min() - l_max, y[0]), min(py.max() + l_max, y[-1]))
    if not (xr[1] > xr[0] and yr[1] > yr[0]):
        raise RenderError("the particles lie outside the terrain: nothing to drape on it")
    pixel = min(float(np.median(support)) / 4.0, dem_dx)
    pixel = max(pixel, max(xr[1] - xr[0], yr[1] - yr[0]) / _MAX_TEXTURE_SIDE)
    shape = (
        max(2, int(np.ceil((yr[1] - yr[0]) / pixel))),
        max(2, int(np.ceil((xr[1] - xr[0]) / pixel))),
    )
    fields = [vol] if temp is None else [vol, vol * temp[keep]]
    sums = _splat(px, py, support, fields, x_range=xr, y_range=yr, resolution=shape)
    h = sums[0]
    t_img = None
    if temp is not None:
        with np.errstate(invalid="ignore", divide="ignore"):
            t_img = np.where(h > 0, sums[1] / h, np.nan)
    if temp is None:
        base["clim"] = _check_clim(clim) if clim is not None else (0.0, _nice_ceil(h.max()))
    rgba = lava_colors(h, t_img, cmap=base["cmap"] if temp is None else None, clim=base["clim"])
    shown = rgba[..., 3] > 0
    if not shown.any():
        return base
    rows, cols = np.nonzero(shown)
    inside = ((x >= xr[0]) & (x <= xr[1]))[None, :] & ((y >= yr[0]) & (y <= yr[1]))[:, None]
    base.update(
        texture=np.ascontiguousarray((np.clip(rgba, 0, 1) * 255).round().astype(np.uint8)),
        x_range=xr,
        y_range=yr,
        # Framing box from the texture itself (finer than the nodes).
        box=(
            xr[0] + cols.min() * (xr[1] - xr[0]) / shape[1],
            xr[0] + (cols.max() + 1) * (xr[1] - xr[0]) / shape[1],
            yr[0] + rows.min() * (yr[1] - yr[0]) / shape[0],
            yr[0] + (rows.max() + 1) * (yr[1] - yr[0]) / shape[0],
        ),
        mask=inside,  # the nodes under the texture
    )
    return base


# --------------------------------------------------------------------------------------------
# The scene
# --------------------------------------------------------------------------------------------


def _unit(bearing_deg, elevation_deg):
    """Return the unit vector (east, north, up) towards ``bearing`` at ``elevation``."""
    b, e = np.radians(bearing_deg), np.radians(elevation_deg)
    return np.array([np.sin(b) * np.cos(e), np.cos(b) * np.cos(e), np.sin(e)])


def _surface(pv, x, y, z, inside, point_data=None):
    """PolyData surface of the grid nodes where ``inside`` (bool, shape (ny, nx)) holds.

    The cells touching an inside node are kept, then clipped along the 0.5 contour of the
    inside indicator smoothed by a 3 x 3 binomial filter, so the outline runs smoothly about
    half-way between inside and outside nodes rather than as a cell staircase.
    ``point_data`` maps names to node arrays of shape (ny, nx), carried onto the surface.
    """
    xx, yy = np.meshgrid(x, y)
    # Transposed so that x varies fastest: VTK point and cell ids follow a C-order ravel.
    grid = pv.StructuredGrid(xx.T, yy.T, z.T)
    grid.point_data["inside"] = _blur(inside.astype(np.float64)).ravel()
    for name, arr in (point_data or {}).items():
        grid.point_data[name] = np.asarray(arr, dtype=np.float64).ravel()
    keep = _cells_any(inside)
    if not keep.all():
        grid = grid.extract_cells(np.flatnonzero(keep.ravel()))
    surf = grid.extract_surface(algorithm="dataset_surface")
    if not inside.all():
        surf = surf.clip_scalar(scalars="inside", value=0.5, invert=False)
    return surf


def _blur(a):
    """Smooth a node array with the 3 x 3 binomial filter (edges repeated)."""
    p = np.pad(a, 1, mode="edge")
    a = 0.25 * p[:-2, 1:-1] + 0.5 * p[1:-1, 1:-1] + 0.25 * p[2:, 1:-1]
    p = np.pad(a, ((0, 0), (1, 1)), mode="edge")
    return 0.25 * p[:, :-2] + 0.5 * p[:, 1:-1] + 0.25 * p[:, 2:]


def _cells_all(mask):
    return mask[:-1, :-1] & mask[1:, :-1] & mask[:-1, 1:] & mask[1:, 1:]


def _cells_any(mask):
    return mask[:-1, :-1] | mask[1:, :-1] | mask[:-1, 1:] | mask[1:, 1:]


def _fill_from_neighbours(values, mask):
    """Give each masked-out node next to a shown one the mean of its shown 8-neighbours."""
    v = np.where(mask, values, 0.0)
    w = mask.astype(np.float64)
    pv_ = np.pad(v, 1)
    pw = np.pad(w, 1)
    ny, nx = values.shape
    s = sum(pv_[i : i + ny, j : j + nx] for i in range(3) for j in range(3))
    n = sum(pw[i : i + ny, j : j + nx] for i in range(3) for j in range(3))
    with np.errstate(invalid="ignore", divide="ignore"):
        filled = np.where(n > 0, s / n, 0.0)
    return np.where(mask, values, filled)


def _terrain_rgb(elev_filled, lo, hi):
    s = np.clip((elev_filled - lo) / ((hi - lo) or 1.0), 0.0, 1.0)
    return _ramp_cmap("terrain_stone", _TERRAIN_RAMP)(s)[..., :3]


def _draw(plotter, x, y, elev, exag, drape, vent_ds, title, frame):
    """Add terrain, drape, vents, bar, title, lights and camera to ``plotter``."""
    pv = _pyvista()
    width, height = plotter.window_size
    valid = np.isfinite(elev)
    lo, hi = float(np.nanmin(elev)), float(np.nanmax(elev))
    # The scene is built in local coordinates (origin at the south-west node and the lowest
    # elevation): projected coordinates of ~1e6 m would lose precision in VTK's float32 buffers.
    origin = np.array([x[0], y[0], lo])
    x, y = x - origin[0], y - origin[1]
    if drape.get("kind") == "texture" and drape["mask"] is not None:
        drape = dict(drape)
        drape["x_range"] = tuple(v - origin[0] for v in drape["x_range"])
        drape["y_range"] = tuple(v - origin[1] for v in drape["y_range"])
        bx0, bx1, by0, by1 = drape["box"]
        drape["box"] = (bx0 - origin[0], bx1 - origin[0], by0 - origin[1], by1 - origin[1])
    if valid.all():
        elev_fill = elev
    else:  # nodata nodes take the nearest terrain elevation, for the clipped outline only
        from scipy import ndimage

        _, (ii, jj) = ndimage.distance_transform_edt(~valid, return_indices=True)
        elev_fill = elev[ii, jj]
    z_geom = (elev_fill - lo) * exag
    dx = float(min(np.diff(x).min(), np.diff(y).min()))
    if not _cells_all(valid).any():
        raise TerrainError(f"{TERRAIN_VAR!r} has no cell with four finite corners to draw")

    plotter.set_background("#fbfaf7", top="#c9d6e3")
    surf = _surface(pv, x, y, z_geom, valid)
    surf.point_data["rgb"] = _terrain_rgb(surf.points[:, 2] / exag + lo, lo, hi)
    plotter.add_mesh(
        surf,
        scalars="rgb",
        rgb=True,
        smooth_shading=True,
        ambient=0.3,
        diffuse=0.85,
        specular=0.0,
        show_scalar_bar=False,
    )

    mask = drape["mask"]
    # Frame: the lava footprint padded by 30 %, or the whole DEM.
    padding = 0.0
    shown = valid
    if frame == "lava" and mask is not None:
        padding = _FRAME_PADDING
        if "box" in drape:
            bx0, bx1, by0, by1 = drape["box"]
            shown = ((x >= bx0) & (x <= bx1))[None, :] & ((y >= by0) & (y <= by1))[:, None]
        else:
            shown = mask
        shown = shown & valid
        if not shown.any():
            shown = valid
        rows, cols = np.nonzero(shown)
        # A footprint narrower than 20 cells is framed as a 20-cell square around it.
        cx, cy = 0.5 * (x[cols.min()] + x[cols.max()]), 0.5 * (y[rows.min()] + y[rows.max()])
        near = (np.abs(x - cx) <= 10 * dx)[None, :] & (np.abs(y - cy) <= 10 * dx)[:, None]
        shown = shown | (near & valid)
    rows, cols = np.nonzero(shown)
    step = max(1, rows.size // 20000)
    rows, cols = rows[::step], cols[::step]
    frame_points = np.column_stack([x[cols], y[rows], z_geom[rows, cols]])

    # The drape floats above the terrain by a fraction of the scene size: depth precision
    # scales with the camera distance, and VTK's translucent pass (textures with alpha) loses
    # a drape closer than ~5e-4 of the scene to the terrain beneath.
    extent = max(np.ptp(frame_points[:, 0]), np.ptp(frame_points[:, 1]), dx)
    lift = _LIFT * extent
    if mask is not None and drape["kind"] == "scalars":
        filled = _fill_from_neighbours(drape["values"], mask)
        lava = _surface(pv, x, y, z_geom + lift, mask & valid, {"value": filled})
        actor = plotter.add_mesh(
            lava,
            scalars="value",
            cmap=drape["cmap"],
            clim=drape["clim"],
            smooth_shading=True,
            ambient=0.5,
            diffuse=0.55,
            specular=0.0,
            show_scalar_bar=False,
        )
        actor.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(-2.0, -2.0)
    elif mask is not None:
        xr, yr = drape["x_range"], drape["y_range"]
        node_in = ((x >= xr[0] - dx) & (x <= xr[1] + dx))[None, :] & (
            (y >= yr[0] - dx) & (y <= yr[1] + dx)
        )[:, None]
        lava = _surface(pv, x, y, z_geom + lift, node_in & valid)
        u = (lava.points[:, 0] - xr[0]) / (xr[1] - xr[0])
        v = (lava.points[:, 1] - yr[0]) / (yr[1] - yr[0])
        lava.active_texture_coordinates = np.column_stack([u, v])
        # pyvista puts row 0 of an array at the top (v = 1); our row 0 is the south (v = 0).
        tex = pv.Texture(np.flipud(drape["texture"]))
        tex.repeat = False
        tex.interpolate = True
        emissive = drape["emissive"]
        actor = plotter.add_mesh(
            lava,
            texture=tex,
            smooth_shading=True,
            ambient=0.75 if emissive else 0.5,
            diffuse=0.4 if emissive else 0.55,
            specular=0.0,
            show_scalar_bar=False,
        )
        actor.mapper.SetRelativeCoincidentTopologyPolygonOffsetParameters(-2.0, -2.0)

    if vent_ds is not None and "vent_x" in vent_ds and "vent_y" in vent_ds:
        _add_vents(plotter, pv, vent_ds, origin, x, y, z_geom, extent, dx)

    # Text sizes scale with the window height (pyvista points, tuned at 900 pixels).
    scale = height / 900
    title_actor = plotter.add_text(
        title,
        position=(width / 2, height - 12 * scale),
        font_size=max(6, round(13 * scale)),
        color="black",
    )
    title_actor.prop.justification_horizontal = "center"
    title_actor.prop.justification_vertical = "top"
    # Scalar bar with tick labels only; its title is a text just above, since VTK's own
    # title crowds the labels of a horizontal bar.
    bar_y, bar_h = 0.015, 0.07
    plotter.add_scalar_bar(
        "",
        cmap=drape["cmap"],
        clim=drape["clim"],
        n_labels=5,
        fmt="%.4g",
        color="black",
        vertical=False,
        position_x=0.25,
        position_y=bar_y,
        width=0.5,
        height=bar_h,
        label_font_size=max(6, round(14 * scale)),
        unconstrained_font_size=True,
    )
    bar_title = plotter.add_text(
        drape["bar_title"],
        position=(width / 2, (bar_y + bar_h) * height + 2 * scale),
        font_size=max(5, round(8 * scale)),
        color="black",
    )
    bar_title.prop.justification_horizontal = "center"
    bar_title.prop.justification_vertical = "bottom"

    plotter.remove_all_lights()
    sun = pv.Light(light_type="scene light", intensity=1.0)
    sun.positional = False
    sun.focal_point = (0.0, 0.0, 0.0)
    sun.position = tuple(_unit(_LIGHT_BEARING, _LIGHT_ELEVATION))
    plotter.add_light(sun)
    plotter.add_light(pv.Light(light_type="headlight", intensity=0.35))

    _fit_camera(plotter, frame_points, width / height, padding)


def _add_vents(plotter, pv, ds, origin, x, y, z_geom, extent, dx):
    """Add a red sphere on the (local, exaggerated) surface ``z_geom`` at each vent."""
    vx = np.atleast_1d(np.asarray(ds["vent_x"], dtype=np.float64)) - origin[0]
    vy = np.atleast_1d(np.asarray(ds["vent_y"], dtype=np.float64)) - origin[1]
    radius = max(1.0 * dx, 0.01 * extent)
    centres = []
    for px, py in zip(vx, vy, strict=False):
        if not (np.isfinite(px) and np.isfinite(py)):
            continue
        if not (x[0] <= px <= x[-1] and y[0] <= py <= y[-1]):
            continue
        j = int(np.abs(x - px).argmin())
        i = int(np.abs(y - py).argmin())
        centres.append((px, py, z_geom[i, j] + 0.5 * radius))
    if centres:
        spheres = pv.PolyData(np.asarray(centres)).glyph(
            geom=pv.Sphere(radius=radius, theta_resolution=24, phi_resolution=24),
            scale=False,
            orient=False,
        )
        plotter.add_mesh(
            spheres, color="#e41a1c", smooth_shading=True, ambient=0.45, diffuse=0.7, specular=0.3
        )


def _fit_camera(plotter, points, aspect, padding):
    """Look at ``points`` (n, 3) from the SSE at 35°, centred, at the distance that fits them.

    ``padding`` is the fraction of the fitted size left free around the points.
    """
    back = _unit(_CAMERA_BEARING, _CAMERA_ELEVATION)  # from the target towards the camera
    fwd = -back
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    # Keep the picture inside the middle ~75 % of the height (title above, scalar bar below).
    tan_v = np.tan(np.radians(_VIEW_ANGLE / 2)) * 0.75 / (1.0 + padding)
    tan_h = np.tan(np.radians(_VIEW_ANGLE / 2)) * aspect * 0.92 / (1.0 + padding)
    focal = 0.5 * (points.min(axis=0) + points.max(axis=0))
    for _ in range(4):  # fit the distance, then re-centre the perspective projection
        rel = points - focal
        a, b, e = rel @ right, rel @ up, rel @ fwd
        dist = max(float(np.max(np.abs(a) / tan_h - e)), float(np.max(np.abs(b) / tan_v - e)))
        dist = max(dist, 1e-6)
        sa, sb = a / (dist + e), b / (dist + e)
        shift_a = 0.5 * (sa.max() + sa.min()) * dist
        shift_b = 0.5 * (sb.max() + sb.min()) * dist
        if abs(shift_a) + abs(shift_b) < 1e-3 * dist:
            break
        focal = focal + right * shift_a + up * shift_b
    cam = plotter.camera
    cam.view_angle = _VIEW_ANGLE
    cam.focal_point = tuple(focal)
    cam.position = tuple(focal + back * dist)
    cam.up = tuple(up)
    plotter.reset_camera_clipping_range()
