"""Terrain in: DEM files and synthetic terrains become a Landlab ``RasterModelGrid``.

Every terrain carries ``topographic__elevation`` at nodes; nodata nodes are closed
(``BC_NODE_IS_CLOSED``) and hold NaN elevation. Landlab row 0 is the south row and
node (0, 0) is the south-west node.

* Readers: :func:`read_dem` dispatches by suffix to :func:`read_esri_ascii`,
  :func:`read_netcdf_dem` and :func:`read_geotiff`; each returns ``(grid, crs)``,
  ``crs`` being WKT text (or an authority code given by the user) or ``None``.
* Synthetic terrains for tests, benchmarks and demos, each
  ``f(shape=(201, 201), spacing=5.0, **params) -> RasterModelGrid`` with node (0, 0)
  at (0, 0): :func:`flat`, :func:`plane`, :func:`cone`, :func:`bowl`, :func:`step`,
  :func:`channel`; :data:`SYNTHETIC_TERRAINS` maps the scenario ``kind`` to them.
* :func:`load_terrain` is the one entry point the scenario layer calls.
* :func:`write_esri_ascii` writes a grid back (atomically), e.g. a post-eruption DEM.
* :func:`terrain_arrays` turns a grid into the plain arrays the Numba kernels sample.
"""

from __future__ import annotations

import inspect
import math
import numbers
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np
from landlab import RasterModelGrid
from scipy import ndimage

from ._optional import require
from .errors import LavaHazardWarning, OutputError, TerrainError

__all__ = [
    "TerrainArrays",
    "terrain_arrays",
    "read_dem",
    "read_esri_ascii",
    "read_netcdf_dem",
    "read_geotiff",
    "write_esri_ascii",
    "flat",
    "plane",
    "cone",
    "bowl",
    "step",
    "channel",
    "SYNTHETIC_TERRAINS",
    "load_terrain",
    "DEM_SUFFIXES",
]

ELEVATION = "topographic__elevation"

#: DEM file suffixes (lower case) -> reader name, as :func:`read_dem` dispatches them.
DEM_SUFFIXES: dict[str, str] = {
    ".asc": "ESRI ASCII",
    ".txt": "ESRI ASCII",
    ".nc": "NetCDF",
    ".nc4": "NetCDF",
    ".cdf": "NetCDF",
    ".tif": "GeoTIFF",
    ".tiff": "GeoTIFF",
}

MIN_SHAPE = (3, 3)
MAX_SLOPE_DEG = 89.0


class TerrainArrays(NamedTuple):
    """The terrain as the kernels see it: plain arrays on the raster, row 0 at the south.

    Attributes
    ----------
    elevation : ndarray of float, shape (n_rows, n_cols)
        Elevation at nodes (m); closed (nodata) nodes hold the elevation of the nearest
        open node, so that interpolation and gradients near a coast stay finite.
    closed : ndarray of bool, shape (n_rows, n_cols)
        True where lava leaves the domain: closed or nodata nodes in regions that reach the
        raster's edge (the sea, a closed boundary). Nodata holes inside the land are
        missing data and count as terrain, filled from the nearest data.
    x0, y0 : float
        Coordinates of node (0, 0) (m).
    dx : float
        Node spacing (m), the same in x and y.
    """

    elevation: np.ndarray
    closed: np.ndarray
    x0: float
    y0: float
    dx: float


def terrain_arrays(grid) -> TerrainArrays:
    """Extract the kernel-side arrays from a ``RasterModelGrid``.

    Parameters
    ----------
    grid : landlab.RasterModelGrid
        Grid with ``topographic__elevation`` at nodes. Nodes with status
        ``CLOSED`` are treated as nodata (lava reaching them leaves the domain as outflow).

    Returns
    -------
    TerrainArrays
    """
    if "topographic__elevation" not in grid.at_node:
        raise TerrainError("the grid has no 'topographic__elevation' field at nodes")
    dx, dy = grid.dx, grid.dy
    if not np.isclose(dx, dy):
        raise TerrainError(f"the grid must have square cells, got dx={dx} m, dy={dy} m")
    shape = grid.shape
    z = np.asarray(grid.at_node["topographic__elevation"], dtype=np.float64).reshape(shape)
    closed = (grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(shape) | ~np.isfinite(z)
    if closed.all():
        raise TerrainError("every node of the terrain is closed or nodata: nothing to flow on")
    if closed.any():
        _, (ii, jj) = ndimage.distance_transform_edt(closed, return_indices=True)
        z = z[ii, jj]
        # nodata regions that do not reach the raster's edge are holes in the data on land,
        # not sea: they become terrain (filled from the nearest data) instead of sinks
        labels, _ = ndimage.label(closed)
        edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        closed = np.isin(labels, edge[edge > 0])
    else:
        z = z.copy()
    x0, y0 = float(grid.node_x[0]), float(grid.node_y[0])
    return TerrainArrays(np.ascontiguousarray(z), np.ascontiguousarray(closed), x0, y0, float(dx))


# --------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------


def _check_shape(shape, *, where: str = "shape") -> tuple[int, int]:
    """Return ``shape`` as two ints, each at least 3, or raise TerrainError."""
    try:
        n_rows, n_cols = shape
    except (TypeError, ValueError):
        raise TerrainError(
            f"{where} must be a pair (n_rows, n_cols) of integers >= {MIN_SHAPE[0]}, got {shape!r}"
        ) from None
    for n in (n_rows, n_cols):
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < MIN_SHAPE[0]:
            raise TerrainError(
                f"{where} must be a pair (n_rows, n_cols) of integers >= {MIN_SHAPE[0]}, "
                f"got {shape!r}"
            )
    return int(n_rows), int(n_cols)


def _check_real(name: str, value, *, low=None, high=None, low_open=False, high_open=False):
    """Return ``value`` as a finite float within the given bounds, or raise TerrainError."""
    left = "(" if low_open else "["
    right = ")" if high_open else "]"
    interval = f"{left}{'-inf' if low is None else low}, {'inf' if high is None else high}{right}"
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise TerrainError(f"{name} must be a finite number in {interval}, got {value!r}")
    value = float(value)
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if too_low or too_high:
        raise TerrainError(f"{name} must be in {interval}, got {value!r}")
    return value


def _check_point(name: str, value) -> tuple[float, float]:
    """Return ``value`` as a finite (x, y) pair of floats, or raise TerrainError."""
    try:
        x, y = value
    except (TypeError, ValueError):
        raise TerrainError(f"{name} must be a pair (x, y) in m, got {value!r}") from None
    return _check_real(f"{name}[0] (x, m)", x), _check_real(f"{name}[1] (y, m)", y)


def _check_crs(crs, *, where: str = "crs"):
    """Return ``crs`` (a non-empty str) or None, or raise TerrainError."""
    if crs is None:
        return None
    if not isinstance(crs, str) or not crs.strip():
        raise TerrainError(
            f"{where} must be WKT text or an authority code such as 'EPSG:32740', got {crs!r}"
        )
    return crs.strip()


# --------------------------------------------------------------------------------------
# Grid construction
# --------------------------------------------------------------------------------------


def _grid_from_array(z, *, spacing: float, xy_of_lower_left=(0.0, 0.0), nodata=None):
    """Build a RasterModelGrid from a south-first 2-D elevation array.

    Parameters
    ----------
    z : ndarray of float, shape (n_rows, n_cols)
        Elevation (m), row 0 at the south.
    spacing : float
        Node spacing (m).
    xy_of_lower_left : tuple of float
        Coordinates of node (0, 0) (m).
    nodata : ndarray of bool, shape (n_rows, n_cols), optional
        True where the node is nodata; those nodes (and non-finite ones) are closed
        and set to NaN.

    Returns
    -------
    landlab.RasterModelGrid
    """
    z = np.array(z, dtype=np.float64)
    grid = RasterModelGrid(z.shape, xy_spacing=spacing, xy_of_lower_left=xy_of_lower_left)
    mask = ~np.isfinite(z)
    if nodata is not None:
        mask |= nodata
    z[mask] = np.nan
    grid.add_field(ELEVATION, z.ravel(), at="node", units="m", clobber=True)
    if mask.any():
        grid.status_at_node[mask.ravel()] = grid.BC_NODE_IS_CLOSED
    return grid


def _synthetic_grid(shape, spacing) -> tuple[RasterModelGrid, np.ndarray, np.ndarray]:
    """Validate ``shape``/``spacing`` and return an empty grid with node x and y (m)."""
    shape = _check_shape(shape)
    spacing = _check_real("spacing (m)", spacing, low=0.0, low_open=True)
    grid = RasterModelGrid(shape, xy_spacing=spacing, xy_of_lower_left=(0.0, 0.0))
    x = grid.x_of_node.reshape(shape)
    y = grid.y_of_node.reshape(shape)
    return grid, x, y


def _finish(grid: RasterModelGrid, z: np.ndarray) -> RasterModelGrid:
    """Attach ``z`` as ``topographic__elevation`` (m) and return the grid."""
    grid.add_field(ELEVATION, np.asarray(z, dtype=np.float64).ravel(), at="node", units="m")
    return grid


def _grid_centre(shape, spacing) -> tuple[float, float]:
    """Coordinates (m) of the centre of a grid whose node (0, 0) is at (0, 0)."""
    return (shape[1] - 1) * spacing / 2.0, (shape[0] - 1) * spacing / 2.0


# --------------------------------------------------------------------------------------
# Readers
# --------------------------------------------------------------------------------------

_ASC_KEYS = {
    "ncols",
    "nrows",
    "xllcorner",
    "xllcenter",
    "yllcorner",
    "yllcenter",
    "cellsize",
    "dx",
    "dy",
    "nodata_value",
}


def _read_prj(path: Path):
    """Return the WKT in the ``.prj`` next to ``path`` (same stem), or None."""
    for suffix in (".prj", ".PRJ"):
        prj = path.with_suffix(suffix)
        if prj.is_file():
            try:
                text = prj.read_text(encoding="utf-8", errors="replace").strip()
            except OSError as exc:
                raise TerrainError(f"cannot read the CRS file {prj}: {exc}") from exc
            return text or None
    return None


def _parse_asc_header(path: Path, lines: list[str]) -> tuple[dict[str, str], int]:
    """Split the ESRI ASCII header from the body.

    Returns the header as ``{lower-case key: value text}`` and the number of header lines.
    """
    header: dict[str, str] = {}
    n_header = 0
    for n_header, line in enumerate(lines):
        tokens = line.split()
        if not tokens:
            continue
        key = tokens[0]
        try:
            float(key)
        except ValueError:
            pass
        else:
            break  # the first number: the body starts here
        if key.lower() not in _ASC_KEYS:
            raise TerrainError(
                f"{path}: line {n_header + 1}: unknown ESRI ASCII header key {key!r}; "
                f"expected one of ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter, "
                f"cellsize, NODATA_value"
            )
        if len(tokens) != 2:
            raise TerrainError(
                f"{path}: line {n_header + 1}: header key {key!r} must be followed by exactly "
                f"one value, got {line.strip()!r}"
            )
        if key.lower() in header:
            raise TerrainError(f"{path}: header key {key!r} appears twice")
        header[key.lower()] = tokens[1]
    else:
        n_header = len(lines)
    return header, n_header


def _header_number(path: Path, header: dict[str, str], key: str, *, integer=False):
    """Parse one header value as a number; the error names the file and key."""
    text = header[key]
    try:
        value = int(text) if integer else float(text)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise TerrainError(f"{path}: header {key} must be {kind}, got {text!r}") from None
    if not integer and not math.isfinite(value):
        raise TerrainError(f"{path}: header {key} must be finite, got {text!r}")
    return value


def read_esri_ascii(path, *, nodata_value=None):
    """Read an ESRI ASCII grid (``.asc``) into a ``RasterModelGrid``.

    The header holds ``ncols``, ``nrows``, ``xllcorner`` or ``xllcenter``, ``yllcorner``
    or ``yllcenter``, ``cellsize`` (or equal ``dx`` and ``dy``) and optionally
    ``NODATA_value``, keys case-insensitive, in any order. ``xllcorner`` is the lower-left
    corner of the lower-left *cell*, so node (0, 0) lies half a cell inside it;
    ``xllcenter`` is node (0, 0) itself. The first body row is the north row; it becomes
    the last Landlab row.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.asc`` file. A ``.prj`` file with the same stem, when present, gives the CRS.
    nodata_value : float, optional
        Value marking nodata; overrides the header's ``NODATA_value`` (some DEMs mark the
        sea with 0.0 and say nothing). NaN in the body is always nodata.

    Returns
    -------
    grid : landlab.RasterModelGrid
        ``topographic__elevation`` (m) at nodes; nodata nodes closed and NaN.
    crs : str or None
        The ``.prj`` text (WKT), or None when there is no ``.prj``.

    Raises
    ------
    TerrainError
        When the file is missing, the header or body is malformed, or every node is nodata.
    """
    path = _existing_file(path)
    try:
        text = path.read_text(encoding="ascii", errors="replace")
    except OSError as exc:
        raise TerrainError(f"cannot read the DEM file {path}: {exc}") from exc
    lines = text.splitlines()
    header, n_header = _parse_asc_header(path, lines)

    missing = [k for k in ("ncols", "nrows") if k not in header]
    for axis in ("x", "y"):
        corner, centre = f"{axis}llcorner", f"{axis}llcenter"
        if corner in header and centre in header:
            raise TerrainError(f"{path}: the header has both {corner} and {centre}; give one")
        if corner not in header and centre not in header:
            missing.append(f"{corner}|{centre}")
    if "cellsize" not in header and not ("dx" in header and "dy" in header):
        missing.append("cellsize")
    if missing:
        raise TerrainError(
            f"{path}: the ESRI ASCII header lacks {', '.join(missing)} "
            f"(found: {', '.join(header) or 'no header at all'})"
        )
    n_cols = _header_number(path, header, "ncols", integer=True)
    n_rows = _header_number(path, header, "nrows", integer=True)
    if n_cols < MIN_SHAPE[1] or n_rows < MIN_SHAPE[0]:
        raise TerrainError(
            f"{path}: the grid must have at least {MIN_SHAPE[0]} rows and {MIN_SHAPE[1]} "
            f"columns, the header says nrows={n_rows}, ncols={n_cols}"
        )
    if "cellsize" in header:
        cellsize = _header_number(path, header, "cellsize")
    else:
        dx = _header_number(path, header, "dx")
        dy = _header_number(path, header, "dy")
        if not np.isclose(dx, dy, rtol=1e-9, atol=0.0):
            raise TerrainError(
                f"{path}: only square cells are supported, the header says dx={dx}, dy={dy}"
            )
        cellsize = dx
    if cellsize <= 0.0:
        raise TerrainError(f"{path}: header cellsize must be > 0, got {cellsize!r}")
    if "xllcorner" in header:
        x0 = _header_number(path, header, "xllcorner") + 0.5 * cellsize
    else:
        x0 = _header_number(path, header, "xllcenter")
    if "yllcorner" in header:
        y0 = _header_number(path, header, "yllcorner") + 0.5 * cellsize
    else:
        y0 = _header_number(path, header, "yllcenter")

    if nodata_value is not None:
        nodata = _check_real("nodata_value", nodata_value)
        nodata_text = f"nodata_value={nodata_value!r}"
    elif "nodata_value" in header:
        try:
            nodata = float(header["nodata_value"])
        except ValueError:
            raise TerrainError(
                f"{path}: header NODATA_value must be a number, got {header['nodata_value']!r}"
            ) from None
        nodata_text = f"NODATA_value={header['nodata_value']}"
    else:
        nodata = None
        nodata_text = "no NODATA_value, only NaN"

    tokens = " ".join(lines[n_header:]).split()
    expected = n_rows * n_cols
    if len(tokens) != expected:
        raise TerrainError(
            f"{path}: expected nrows x ncols = {n_rows} x {n_cols} = {expected} values after "
            f"the header, found {len(tokens)}"
        )
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        bad = next(i for i, t in enumerate(tokens) if not _is_float(t))
        row, col = divmod(bad, n_cols)
        raise TerrainError(
            f"{path}: value {tokens[bad]!r} at body row {row + 1}, column {col + 1} "
            f"(line {n_header + 1 + row} if one row per line) is not a number"
        ) from None
    z = values.reshape(n_rows, n_cols)[::-1]  # the file runs north to south
    mask = ~np.isfinite(z)
    if nodata is not None and math.isfinite(nodata):
        mask |= z == nodata
    if mask.all():
        raise TerrainError(f"every node of {path} is nodata ({nodata_text})")
    grid = _grid_from_array(z, spacing=cellsize, xy_of_lower_left=(x0, y0), nodata=mask)
    return grid, _read_prj(path)


def _is_float(text: str) -> bool:
    """Whether ``text`` parses as a float."""
    try:
        float(text)
    except ValueError:
        return False
    return True


#: Accepted (x, y) coordinate names of a NetCDF DEM, lower case.
NETCDF_XY_NAMES = (
    ("x", "y"),
    ("lon", "lat"),
    ("longitude", "latitude"),
    ("easting", "northing"),
)


def _xy_dims(dims) -> tuple[str, str] | None:
    """Return the (x, y) dimension names among ``dims`` (case-insensitive), or None."""
    lower = {d.lower(): d for d in dims}
    for xname, yname in NETCDF_XY_NAMES:
        if xname in lower and yname in lower:
            return lower[xname], lower[yname]
    return None


def _uniform_spacing(path, name: str, coord: np.ndarray) -> float:
    """Return the (signed) uniform spacing of a 1-D coordinate, or raise TerrainError."""
    steps = np.diff(coord)
    if steps.size == 0 or not np.all(np.isfinite(steps)) or np.any(steps == 0.0):
        raise TerrainError(
            f"{path}: coordinate {name!r} must be finite and strictly monotonic, got "
            f"{coord.tolist()}"
        )
    mean = steps.mean()
    if not np.allclose(steps, mean, rtol=1e-6, atol=0.0):
        raise TerrainError(
            f"{path}: coordinate {name!r} must be uniformly spaced; measured spacings range "
            f"from {float(steps.min())!r} to {float(steps.max())!r}"
        )
    return float(mean)


def _netcdf_crs(ds, da):
    """CRS WKT from the CF grid-mapping variable of ``da`` (or a ``spatial_ref``/``crs``)."""
    names = []
    mapping = da.attrs.get("grid_mapping") or da.encoding.get("grid_mapping")
    if mapping:
        # CF allows "name" or "name: coord coord ..." forms; take the variable names.
        names.extend(t.rstrip(":") for t in str(mapping).split() if t.endswith(":") or ":" not in t)
    names.extend(["spatial_ref", "crs"])
    for name in names:
        if name in ds.variables:
            attrs = ds.variables[name].attrs
            for key in ("crs_wkt", "spatial_ref"):
                wkt = attrs.get(key)
                if isinstance(wkt, str) and wkt.strip():
                    return wkt.strip()
    return None


def read_netcdf_dem(path, *, variable=None, nodata_value=None):
    """Read a raster DEM from any xarray-readable file (NetCDF, ...).

    The elevation variable must be 2-D on (y, x) coordinates named ``x``/``y``,
    ``lon``/``lat``, ``longitude``/``latitude`` or ``easting``/``northing``
    (case-insensitive), uniformly and equally spaced. Coordinates are node (cell-centre)
    positions. Either axis may run in decreasing order; rows are flipped so that row 0
    is the south.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    variable : str, optional
        Name of the elevation variable. Default: the only 2-D data variable (size-1
        extra dimensions such as ``band`` are dropped).
    nodata_value : float, optional
        Extra value marking nodata. NaN, which xarray puts wherever ``_FillValue`` or
        ``missing_value`` is, always marks nodata.

    Returns
    -------
    grid : landlab.RasterModelGrid
        ``topographic__elevation`` (m) at nodes; nodata nodes closed and NaN.
    crs : str or None
        WKT from the CF grid-mapping variable's ``crs_wkt`` (or ``spatial_ref``)
        attribute, or None.

    Raises
    ------
    TerrainError
        When the file is missing or unreadable, the variable is absent or ambiguous, the
        coordinates are missing or not uniformly and equally spaced, or all is nodata.

    Warns
    -----
    LavaHazardWarning
        When the coordinates are in degrees: the solver works in metres.
    """
    import xarray as xr

    path = _existing_file(path)
    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        raise TerrainError(f"cannot open {path} as a NetCDF/xarray dataset: {exc}") from exc
    with ds:
        if variable is not None:
            if variable not in ds.data_vars:
                raise TerrainError(
                    f"{path}: no variable {variable!r}; data variables: {sorted(ds.data_vars)}"
                )
            da = ds[variable]
        else:
            candidates = [
                name for name, v in ds.data_vars.items() if v.squeeze(drop=True).ndim == 2
            ]
            if len(candidates) != 1:
                problem = "no 2-D data variable" if not candidates else "several 2-D variables"
                raise TerrainError(
                    f"{path}: {problem} ({candidates}); name the elevation with variable=... "
                    f"(data variables: {sorted(ds.data_vars)})"
                )
            da = ds[candidates[0]]
        name = da.name
        extra = [d for d in da.dims if da.sizes[d] == 1]
        da = da.squeeze(extra, drop=True) if extra else da
        dims = _xy_dims(da.dims) if da.ndim == 2 else None
        if dims is None:
            raise TerrainError(
                f"{path}: variable {name!r} has dimensions {da.dims}; expected 2-D (y, x) with "
                f"coordinate names among {[f'{x}/{y}' for x, y in NETCDF_XY_NAMES]}"
            )
        xdim, ydim = dims
        da = da.transpose(ydim, xdim)
        if xdim not in da.coords or ydim not in da.coords:
            raise TerrainError(f"{path}: variable {name!r} lacks coordinate values for {dims}")
        x = np.asarray(da[xdim].values, dtype=np.float64)
        y = np.asarray(da[ydim].values, dtype=np.float64)
        units = " ".join(str(da[d].attrs.get("units", "")) for d in dims).lower()
        z = np.asarray(da.values, dtype=np.float64)
        crs = _netcdf_crs(ds, ds[name])
    if x.size < MIN_SHAPE[1] or y.size < MIN_SHAPE[0]:
        raise TerrainError(
            f"{path}: variable {name!r} must have at least {MIN_SHAPE[0]} x {MIN_SHAPE[1]} "
            f"nodes, got {y.size} x {x.size}"
        )
    dx = _uniform_spacing(path, xdim, x)
    dy = _uniform_spacing(path, ydim, y)
    if not np.isclose(abs(dx), abs(dy), rtol=1e-6, atol=0.0):
        raise TerrainError(
            f"{path}: cells must be square; measured spacings {xdim}: {abs(dx)!r}, "
            f"{ydim}: {abs(dy)!r}"
        )
    if "degree" in units:
        warnings.warn(
            f"{path}: coordinates {xdim}/{ydim} are in degrees; lavahazard takes coordinates "
            f"and spacing in metres: reproject the DEM to a projected CRS",
            LavaHazardWarning,
            stacklevel=2,
        )
    if dx < 0:
        x, z = x[::-1], z[:, ::-1]
    if dy < 0:
        y, z = y[::-1], z[::-1]
    mask = ~np.isfinite(z)
    if nodata_value is not None:
        mask |= z == _check_real("nodata_value", nodata_value)
    if mask.all():
        raise TerrainError(
            f"every node of {path} is nodata (variable {name!r}, NaN/_FillValue"
            f"{'' if nodata_value is None else f', nodata_value={nodata_value!r}'})"
        )
    grid = _grid_from_array(z, spacing=abs(dx), xy_of_lower_left=(x[0], y[0]), nodata=mask)
    return grid, crs


def read_geotiff(path, *, nodata_value=None):
    """Read a single-band GeoTIFF DEM (needs the ``geo`` extra: rasterio).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.tif`` file: one band, square cells, no rotation.
    nodata_value : float, optional
        Value marking nodata; overrides the file's nodata tag. NaN is always nodata.

    Returns
    -------
    grid : landlab.RasterModelGrid
        ``topographic__elevation`` (m) at nodes; nodata nodes closed and NaN.
    crs : str or None
        The file's CRS as WKT, or None.

    Raises
    ------
    TerrainError
        When the file is missing or unreadable, has several bands, rotated or non-square
        cells, or is all nodata.
    MissingDependencyError
        When rasterio (the ``geo`` extra) is missing.
    """
    path = _existing_file(path)
    rasterio = require("rasterio", extra="geo", purpose=f"reading the GeoTIFF {path}")
    from rasterio.errors import RasterioError

    try:
        with rasterio.open(path) as src:
            if src.count != 1:
                raise TerrainError(f"{path}: a DEM must have one band, this file has {src.count}")
            z = src.read(1).astype(np.float64)
            t = src.transform
            file_nodata = src.nodata
            crs = src.crs.to_wkt() if src.crs is not None else None
    except RasterioError as exc:
        raise TerrainError(f"cannot read {path} as a GeoTIFF: {exc}") from exc
    if t.b != 0.0 or t.d != 0.0:
        raise TerrainError(f"{path}: rotated or sheared rasters are not supported (transform {t})")
    dx, dy = t.a, t.e
    if dx <= 0.0 or not np.isclose(dx, abs(dy), rtol=1e-6, atol=0.0):
        raise TerrainError(
            f"{path}: cells must be square with x increasing; pixel size is {dx!r} x {abs(dy)!r}"
        )
    n_rows, n_cols = z.shape
    if n_rows < MIN_SHAPE[0] or n_cols < MIN_SHAPE[1]:
        raise TerrainError(
            f"{path}: the raster must have at least {MIN_SHAPE[0]} x {MIN_SHAPE[1]} cells, "
            f"got {n_rows} x {n_cols}"
        )
    x0 = t.c + 0.5 * dx
    if dy < 0:  # north-up: row 0 is the north row
        z = z[::-1]
        y0 = t.f + (n_rows - 0.5) * dy
    else:
        y0 = t.f + 0.5 * dy
    nodata = _check_real("nodata_value", nodata_value) if nodata_value is not None else file_nodata
    mask = ~np.isfinite(z)
    if nodata is not None and math.isfinite(nodata):
        mask |= z == nodata
    if mask.all():
        raise TerrainError(f"every node of {path} is nodata (nodata={nodata!r})")
    grid = _grid_from_array(z, spacing=float(dx), xy_of_lower_left=(x0, y0), nodata=mask)
    return grid, crs


def _existing_file(path) -> Path:
    """Return ``path`` as a Path to an existing file, or raise TerrainError naming it."""
    try:
        p = Path(os.fspath(path)).expanduser()
    except TypeError:
        raise TerrainError(f"a DEM path must be a str or path, got {path!r}") from None
    if not p.is_file():
        where = (
            ""
            if p.is_absolute()
            else f" (relative paths are resolved from the current directory {Path.cwd()})"
        )
        what = "is a directory, not a file" if p.is_dir() else "not found"
        raise TerrainError(f"DEM file {str(p)!r} {what}{where}")
    return p


def read_dem(path, *, crs=None, nodata_value=None):
    """Read a DEM file into a ``RasterModelGrid``, choosing the reader by suffix.

    ``.asc``/``.txt``: :func:`read_esri_ascii` (CRS from a sibling ``.prj``);
    ``.nc``/``.nc4``/``.cdf``: :func:`read_netcdf_dem`; ``.tif``/``.tiff``:
    :func:`read_geotiff` (the ``geo`` extra).

    Parameters
    ----------
    path : str or os.PathLike
        The DEM file. Relative paths are resolved from the current working directory.
    crs : str, optional
        CRS (WKT or an authority code such as ``"EPSG:32740"``); overrides the file's.
    nodata_value : float, optional
        Value marking nodata; overrides the file's own marker.

    Returns
    -------
    grid : landlab.RasterModelGrid
        ``topographic__elevation`` (m) at nodes; nodata nodes closed and NaN.
    crs : str or None
        ``crs`` when given, else the file's CRS, else None.

    Raises
    ------
    TerrainError
        When the file is missing, its suffix unknown, its content malformed or all nodata.
    """
    crs = _check_crs(crs)
    p = _existing_file(path)
    kind = DEM_SUFFIXES.get(p.suffix.lower())
    if kind is None:
        raise TerrainError(
            f"DEM file {str(p)!r} has an unknown suffix {p.suffix!r}; supported: "
            + ", ".join(f"{s} ({k})" for s, k in DEM_SUFFIXES.items())
        )
    if kind == "ESRI ASCII":
        grid, file_crs = read_esri_ascii(p, nodata_value=nodata_value)
    elif kind == "NetCDF":
        grid, file_crs = read_netcdf_dem(p, nodata_value=nodata_value)
    else:
        grid, file_crs = read_geotiff(p, nodata_value=nodata_value)
    return grid, crs if crs is not None else file_crs


# --------------------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------------------


def _atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file next to ``path``, then rename it onto ``path``."""
    from .io import atomic_output

    with atomic_output(path, what="DEM") as tmp:
        tmp.write_text(text, encoding="ascii", newline="\n")


def write_esri_ascii(grid, path, *, crs=None, nodata_value=-9999.0) -> Path:
    """Write a grid's ``topographic__elevation`` as an ESRI ASCII file, atomically.

    The file is written to a temporary file in the same folder and renamed onto
    ``path``, so a reader never sees half a file. Closed and non-finite nodes are
    written as ``nodata_value``. Values are written with the shortest text that reads
    back to the same float, so :func:`read_esri_ascii` restores the elevations exactly.
    The header uses ``xllcorner``/``yllcorner`` (node (0, 0) minus half a cell).

    Parameters
    ----------
    grid : landlab.RasterModelGrid
        Grid with square cells and ``topographic__elevation`` (m) at nodes.
    path : str or os.PathLike
        Output file (``.asc`` recommended). Its folder must exist.
    crs : str, optional
        CRS text (WKT) written to a ``.prj`` next to ``path`` (same stem). When None, no
        ``.prj`` is written and an existing one is left as it is.
    nodata_value : float
        Value written at closed nodes. Must not equal any open node's elevation.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    TerrainError
        When the grid has no elevation, non-square cells, or an open node equals
        ``nodata_value``.
    OutputError
        When the file cannot be written.
    """
    crs = _check_crs(crs)
    nodata = _check_real("nodata_value", nodata_value)
    if not isinstance(grid, RasterModelGrid):
        raise TerrainError(f"write_esri_ascii needs a RasterModelGrid, got {type(grid).__name__}")
    if ELEVATION not in grid.at_node:
        raise TerrainError(f"the grid has no {ELEVATION!r} field at nodes: nothing to write")
    if not np.isclose(grid.dx, grid.dy, rtol=1e-9, atol=0.0):
        raise TerrainError(f"ESRI ASCII needs square cells, got dx={grid.dx} m, dy={grid.dy} m")
    path = Path(os.fspath(path)).expanduser()
    if path.suffix.lower() == ".prj":
        raise OutputError(f"{path}: the DEM path must not end in .prj (that is the CRS file)")
    n_rows, n_cols = grid.shape
    z = np.asarray(grid.at_node[ELEVATION], dtype=np.float64).reshape(n_rows, n_cols)
    closed = (grid.status_at_node == grid.BC_NODE_IS_CLOSED).reshape(n_rows, n_cols)
    closed = closed | ~np.isfinite(z)
    if np.any(z[~closed] == nodata):
        raise TerrainError(
            f"nodata_value={nodata_value!r} equals the elevation of an open node; "
            f"choose a value outside [{float(np.min(z[~closed]))!r}, "
            f"{float(np.max(z[~closed]))!r}] m"
        )
    z = np.where(closed, nodata, z)[::-1]  # north row first
    dx = float(grid.dx)
    lines = [
        f"ncols {n_cols}",
        f"nrows {n_rows}",
        f"xllcorner {float(grid.x_of_node[0]) - 0.5 * dx!r}",
        f"yllcorner {float(grid.y_of_node[0]) - 0.5 * dx!r}",
        f"cellsize {dx!r}",
        f"NODATA_value {nodata!r}",
    ]
    lines.extend(" ".join(map(repr, row)) for row in z.tolist())
    _atomic_write_text(path, "\n".join(lines) + "\n")
    if crs is not None:
        _atomic_write_text(path.with_suffix(".prj"), crs + "\n")
    return path


# --------------------------------------------------------------------------------------
# Synthetic terrains
# --------------------------------------------------------------------------------------


def flat(shape=(201, 201), spacing=5.0, *, elevation=0.0) -> RasterModelGrid:
    """Build a horizontal plane.

    Parameters
    ----------
    shape : tuple of int
        (n_rows, n_cols), each >= 3.
    spacing : float
        Node spacing (m), > 0.
    elevation : float
        Elevation of every node (m).

    Returns
    -------
    landlab.RasterModelGrid
        Node (0, 0) at (0, 0); ``topographic__elevation`` at nodes.
    """
    grid, x, _ = _synthetic_grid(shape, spacing)
    elevation = _check_real("elevation (m)", elevation)
    return _finish(grid, np.full(x.shape, elevation))


def plane(
    shape=(201, 201), spacing=5.0, *, slope_deg=5.0, aspect_deg=90.0, elevation=0.0
) -> RasterModelGrid:
    """Build an inclined plane.

    ``z = elevation - tan(slope) * ((x - xc) sin(aspect) + (y - yc) cos(aspect))``,
    with (xc, yc) the grid centre: the surface descends towards the compass direction
    ``aspect``.

    Parameters
    ----------
    shape : tuple of int
        (n_rows, n_cols), each >= 3.
    spacing : float
        Node spacing (m), > 0.
    slope_deg : float
        Inclination (degrees), in [0, 89].
    aspect_deg : float
        Compass direction the slope faces, i.e. the downhill direction (degrees clockwise
        from north, +y), in [0, 360]: 90 descends towards +x, 180 towards -y.
    elevation : float
        Elevation at the grid centre (m).

    Returns
    -------
    landlab.RasterModelGrid
        Node (0, 0) at (0, 0); ``topographic__elevation`` at nodes.
    """
    grid, x, y = _synthetic_grid(shape, spacing)
    slope = _check_real("slope_deg (degrees)", slope_deg, low=0.0, high=MAX_SLOPE_DEG)
    aspect = math.radians(_check_real("aspect_deg (degrees)", aspect_deg, low=0.0, high=360.0))
    elevation = _check_real("elevation (m)", elevation)
    xc, yc = _grid_centre(grid.shape, grid.dx)
    downhill = (x - xc) * math.sin(aspect) + (y - yc) * math.cos(aspect)
    return _finish(grid, elevation - math.tan(math.radians(slope)) * downhill)


def cone(
    shape=(301, 301),
    spacing=10.0,
    *,
    height=600.0,
    base_radius=None,
    crater_radius=None,
    crater_depth=40.0,
    n_gullies=8,
    gully_depth=8.0,
    gully_width=None,
    roughness=1.0,
    roughness_length=None,
    seed=0,
    centre=None,
) -> RasterModelGrid:
    """Build a stratovolcano: concave-up cone, summit crater, radial gullies, roughness.

    With ``r`` the distance from ``centre``, ``R = base_radius`` and
    ``rc = crater_radius``, the smooth edifice is

    * flank, ``rc <= r <= R``: ``z = height * ((R - r) / (R - rc))**1.5`` (concave up,
      the crater rim at ``height``, the foot at 0);
    * crater, ``r < rc``: ``z = height - crater_depth * (1 - (r / rc)**2)`` (a paraboloid
      pit whose floor is ``crater_depth`` below the rim);
    * plain, ``r > R``: ``z = 0``.

    ``n_gullies`` radial gullies, at azimuths ``360 k / n_gullies`` degrees clockwise
    from north (k = 0, 1, ...), are cut into the flank:
    ``- gully_depth * exp(-(d / gully_width)**2) * sin(pi * (r - rc) / (R - rc))``, ``d``
    being the distance to the gully's axis (on its side of the summit), so each gully
    vanishes at the rim and the foot and is deepest at mid-flank. Finally Gaussian white
    noise from ``numpy.random.default_rng(seed)``, smoothed by a Gaussian filter of
    standard deviation ``roughness_length`` and rescaled to standard deviation
    ``roughness``, is added everywhere: the same seed gives the same terrain.

    Parameters
    ----------
    shape : tuple of int
        (n_rows, n_cols), each >= 3.
    spacing : float
        Node spacing (m), > 0.
    height : float
        Elevation of the crater rim above the plain (m), > 0.
    base_radius : float, optional
        Radius of the foot of the cone (m), > 0. Default: 0.45 times the smaller grid
        extent.
    crater_radius : float, optional
        Radius of the crater rim (m), in [0, base_radius). Default: 0.08 * base_radius.
    crater_depth : float
        Depth of the crater floor below the rim (m), >= 0.
    n_gullies : int
        Number of radial gullies, >= 0.
    gully_depth : float
        Maximum gully depth (m), >= 0.
    gully_width : float, optional
        Gaussian half-width of a gully (m), > 0. Default: ``max(2 * spacing,
        0.03 * base_radius)``.
    roughness : float
        Standard deviation of the added smooth noise (m), >= 0.
    roughness_length : float, optional
        Correlation length of the noise (m, the Gaussian filter's standard deviation),
        > 0. Default: ``2 * spacing``.
    seed : int
        Seed of the noise, >= 0.
    centre : tuple of float, optional
        (x, y) of the summit (m). Default: the grid centre.

    Returns
    -------
    landlab.RasterModelGrid
        Node (0, 0) at (0, 0); ``topographic__elevation`` at nodes.
    """
    grid, x, y = _synthetic_grid(shape, spacing)
    shape, spacing = grid.shape, grid.dx
    extent = min(shape[0] - 1, shape[1] - 1) * spacing
    height = _check_real("height (m)", height, low=0.0, low_open=True)
    if base_radius is None:
        base_radius = 0.45 * extent
    R = _check_real("base_radius (m)", base_radius, low=0.0, low_open=True)
    if crater_radius is None:
        crater_radius = 0.08 * R
    rc = _check_real("crater_radius (m)", crater_radius, low=0.0, high=R, high_open=True)
    crater_depth = _check_real("crater_depth (m)", crater_depth, low=0.0)
    if isinstance(n_gullies, bool) or not isinstance(n_gullies, numbers.Integral) or n_gullies < 0:
        raise TerrainError(f"n_gullies must be an integer >= 0, got {n_gullies!r}")
    gully_depth = _check_real("gully_depth (m)", gully_depth, low=0.0)
    if gully_width is None:
        gully_width = max(2.0 * spacing, 0.03 * R)
    gully_width = _check_real("gully_width (m)", gully_width, low=0.0, low_open=True)
    roughness = _check_real("roughness (m)", roughness, low=0.0)
    if roughness_length is None:
        roughness_length = 2.0 * spacing
    roughness_length = _check_real("roughness_length (m)", roughness_length, low=0.0, low_open=True)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise TerrainError(f"seed must be an integer >= 0, got {seed!r}")
    xc, yc = _grid_centre(shape, spacing) if centre is None else _check_point("centre", centre)

    dxc, dyc = x - xc, y - yc
    r = np.hypot(dxc, dyc)
    flank = height * np.clip((R - r) / (R - rc), 0.0, None) ** 1.5
    if rc > 0.0:
        crater = height - crater_depth * (1.0 - (r / rc) ** 2)
        z = np.where(r < rc, crater, flank)
    else:
        z = flank

    if n_gullies > 0 and gully_depth > 0.0:
        taper = np.where((r > rc) & (r < R), np.sin(np.pi * (r - rc) / (R - rc)), 0.0)
        carve = np.zeros_like(z)
        for k in range(int(n_gullies)):
            az = 2.0 * np.pi * k / n_gullies  # clockwise from north
            ux, uy = math.sin(az), math.cos(az)
            along = dxc * ux + dyc * uy
            across = np.abs(-dxc * uy + dyc * ux)
            profile = np.where(along > 0.0, np.exp(-((across / gully_width) ** 2)), 0.0)
            carve = np.maximum(carve, profile)
        z = z - gully_depth * carve * taper

    if roughness > 0.0:
        rng = np.random.default_rng(int(seed))
        noise = ndimage.gaussian_filter(
            rng.standard_normal(shape), sigma=roughness_length / spacing, mode="reflect"
        )
        std = noise.std()
        if std > 0.0:
            z = z + roughness * (noise - noise.mean()) / std
    return _finish(grid, z)


def bowl(shape=(201, 201), spacing=5.0, *, depth=20.0, radius=None, centre=None):
    """Build a closed paraboloid pit in a flat plain.

    ``z = depth * (min(r, radius) / radius)**2``, with ``r`` the distance from
    ``centre``: the floor (0 m) at the centre, the rim and the plain beyond at ``depth``.

    Parameters
    ----------
    shape : tuple of int
        (n_rows, n_cols), each >= 3.
    spacing : float
        Node spacing (m), > 0.
    depth : float
        Depth of the pit below its rim (m), > 0.
    radius : float, optional
        Rim radius (m), > 0. Default: 0.45 times the smaller grid extent.
    centre : tuple of float, optional
        (x, y) of the deepest point (m). Default: the grid centre.

    Returns
    -------
    landlab.RasterModelGrid
        Node (0, 0) at (0, 0); ``topographic__elevation`` at nodes.
    """
    grid, x, y = _synthetic_grid(shape, spacing)
    depth = _check_real("depth (m)", depth, low=0.0, low_open=True)
    if radius is None:
        radius = 0.45 * min(grid.shape[0] - 1, grid.shape[1] - 1) * grid.dx
    radius = _check_real("radius (m)", radius, low=0.0, low_open=True)
    if centre is None:
        xc, yc = _grid_centre(grid.shape, grid.dx)
    else:
        xc, yc = _check_point("centre", centre)
    r = np.minimum(np.hypot(x - xc, y - yc), radius)
    return _finish(grid, depth * (r / radius) ** 2)


def step(shape=(201, 201), spacing=5.0, *, height=20.0, position=None, slope_deg=0.0):
    """Build a vertical cliff across the grid: high at small x, low at large x.

    ``z = tan(slope) * (x_max - x) + height * (x < position)``: every node with
    ``x < position`` is on the upper side, so the whole drop of ``height`` lies between
    two adjacent node columns (within one cell), on a background plane descending
    towards +x whose east edge is at 0 m.

    Parameters
    ----------
    shape : tuple of int
        (n_rows, n_cols), each >= 3.
    spacing : float
        Node spacing (m), > 0.
    height : float
        Height of the cliff (m), >= 0.
    position : float, optional
        x of the cliff (m), in (x of the first column, x of the last column]. Default: the
        grid centre.
    slope_deg : float
        Background slope descending towards +x (degrees), in [0, 89].

    Returns
    -------
    landlab.RasterModelGrid
        Node (0, 0) at (0, 0); ``topographic__elevation`` at nodes.
    """
    grid, x, _ = _synthetic_grid(shape, spacing)
    height = _check_real("height (m)", height, low=0.0)
    x_max = float(x[0, -1])
    if position is None:
        position = _grid_centre(grid.shape, grid.dx)[0]
    position = _check_real("position (m)", position, low=0.0, high=x_max, low_open=True)
    slope = _check_real("slope_deg (degrees)", slope_deg, low=0.0, high=MAX_SLOPE_DEG)
    z = math.tan(math.radians(slope)) * (x_max - x) + np.where(x < position, height, 0.0)
    return _finish(grid, z)


def channel(
    shape=(201, 201), spacing=5.0, *, width=None, depth=5.0, slope_deg=2.0, axis="x"
) -> RasterModelGrid:
    """Build a straight rectangular channel incised in a plane, running downhill.

    With ``s`` the coordinate along ``axis`` and ``n`` the distance from the channel's
    centre line (the grid's centre line along ``axis``),
    ``z = tan(slope) * (s_max - s) - depth * (n <= width / 2)``: the plane descends
    towards +``axis`` to 0 m at the far edge, and nodes within ``width / 2`` of the
    centre line are ``depth`` lower.

    Parameters
    ----------
    shape : tuple of int
        (n_rows, n_cols), each >= 3.
    spacing : float
        Node spacing (m), > 0.
    width : float, optional
        Channel width (m), > 0 and smaller than the grid's cross extent. Default:
        3 * spacing (three node columns on an odd grid).
    depth : float
        Depth of the channel floor below the banks (m), >= 0.
    slope_deg : float
        Downhill slope along the channel (degrees), in [0, 89].
    axis : {"x", "y"}
        The channel runs downhill towards +x (``"x"``) or +y (``"y"``).

    Returns
    -------
    landlab.RasterModelGrid
        Node (0, 0) at (0, 0); ``topographic__elevation`` at nodes.
    """
    grid, x, y = _synthetic_grid(shape, spacing)
    if axis not in ("x", "y"):
        raise TerrainError(f"axis must be 'x' or 'y', got {axis!r}")
    along, across = (x, y) if axis == "x" else (y, x)
    cross_extent = float(across.max())
    if width is None:
        width = 3.0 * grid.dx
    width = _check_real(
        "width (m)", width, low=0.0, high=cross_extent, low_open=True, high_open=True
    )
    depth = _check_real("depth (m)", depth, low=0.0)
    slope = _check_real("slope_deg (degrees)", slope_deg, low=0.0, high=MAX_SLOPE_DEG)
    centre_line = cross_extent / 2.0
    in_channel = np.abs(across - centre_line) <= width / 2.0 + 1e-9 * grid.dx
    z = math.tan(math.radians(slope)) * (float(along.max()) - along) - depth * in_channel
    return _finish(grid, z)


#: Scenario ``kind`` -> synthetic terrain function.
SYNTHETIC_TERRAINS: dict[str, Callable[..., RasterModelGrid]] = {
    "flat": flat,
    "plane": plane,
    "cone": cone,
    "bowl": bowl,
    "step": step,
    "channel": channel,
}


def load_terrain(
    kind, *, shape=None, spacing=None, path=None, crs=None, nodata_value=None, **params
):
    """Build the terrain a scenario asks for.

    Parameters
    ----------
    kind : str
        ``"file"`` (read ``path`` with :func:`read_dem`) or a key of
        :data:`SYNTHETIC_TERRAINS`.
    shape : tuple of int, optional
        (n_rows, n_cols) of a synthetic terrain; None: the function's default. Not for
        ``"file"``.
    spacing : float, optional
        Node spacing of a synthetic terrain (m); None: the function's default. Not for
        ``"file"``.
    path : str or os.PathLike, optional
        The DEM file; required for ``"file"``, refused otherwise.
    crs : str, optional
        CRS (WKT or authority code); overrides the file's, and is the CRS of a synthetic
        terrain.
    nodata_value : float, optional
        Nodata marker overriding the file's; only for ``"file"``.
    **params
        Keyword parameters of the synthetic terrain function (see each function).

    Returns
    -------
    grid : landlab.RasterModelGrid
        ``topographic__elevation`` (m) at nodes.
    crs : str or None
        The CRS, or None when unknown.

    Raises
    ------
    TerrainError
        For an unknown kind, a parameter the kind does not take, or any error of the
        reader or the terrain function.
    """
    kinds = ["file", *SYNTHETIC_TERRAINS]
    if kind == "file":
        wrong = [
            name
            for name, value in (("shape", shape), ("spacing", spacing), *params.items())
            if value is not None
        ]
        if wrong:
            raise TerrainError(
                f"terrain kind 'file' does not take {', '.join(wrong)}; it takes path, crs, "
                f"nodata_value (shape and spacing come from the file)"
            )
        if path is None:
            raise TerrainError("terrain kind 'file' needs a path to the DEM file")
        return read_dem(path, crs=crs, nodata_value=nodata_value)
    if kind not in SYNTHETIC_TERRAINS:
        raise TerrainError(f"unknown terrain kind {kind!r}; known kinds: {', '.join(kinds)}")
    function = SYNTHETIC_TERRAINS[kind]
    for name, value in (("path", path), ("nodata_value", nodata_value)):
        if value is not None:
            raise TerrainError(f"{name} applies only to terrain kind 'file', not {kind!r}")
    accepted = [p for p in inspect.signature(function).parameters if p not in ("shape", "spacing")]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise TerrainError(
            f"terrain kind {kind!r} does not take parameter(s) {', '.join(map(repr, unknown))}; "
            f"it takes shape, spacing, {', '.join(accepted)}"
        )
    kwargs = dict(params)
    if shape is not None:
        kwargs["shape"] = shape
    if spacing is not None:
        kwargs["spacing"] = spacing
    return function(**kwargs), _check_crs(crs)
