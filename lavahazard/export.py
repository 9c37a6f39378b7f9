"""One map of a result as a GIS raster: north-up GeoTIFF or ESRI ASCII grid, with nodata.

A result's maps sit on Landlab's node grid, south row first; GIS rasters start at the north
row. :func:`export_raster` takes one variable (one time, quantile or horizon of it), flips it
north-up, and writes it with the affine transform of the node cells (each node stands for
the square cell around it), the result's CRS and a nodata value where the map holds NaN
(lava never came, closed nodes):

- ``.tif`` / ``.tiff``: single-band float32 GeoTIFF (deflate, floating-point predictor),
  the CRS in the GeoKeys, the variable's ``units`` and ``long_name`` as band tags
  (rasterio, the ``geo`` extra);
- ``.asc``: ESRI ASCII grid, float32 values to 9 significant digits (each reads back to the
  same float32), the CRS as ESRI WKT in a ``.prj`` beside it (no extra needed).

Both are written atomically through :func:`lavahazard.io.atomic_output`.
"""

from __future__ import annotations

import io as _io
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pyproj
import xarray as xr

from ._optional import require
from .errors import LavaHazardError
from .io import atomic_output, check_output_path

__all__ = ["ExportError", "FORMATS", "NODATA", "export_raster", "select_map"]

#: Value written where the map holds NaN (no lava, closed node).
NODATA = -9999.0
#: File suffixes and the raster format each one writes.
FORMATS = {".tif": "GeoTIFF", ".tiff": "GeoTIFF", ".asc": "ESRI ASCII grid"}


class ExportError(LavaHazardError, ValueError):
    """A map cannot be exported: unknown variable, bad selection, irregular grid, bad suffix."""


def select_map(
    ds: xr.Dataset,
    variable: str,
    *,
    time: float | None = None,
    at: Mapping[str, float] | None = None,
) -> xr.DataArray:
    """Pick one 2-D map on ``(y, x)`` out of a result variable.

    Parameters
    ----------
    ds : xarray.Dataset
        A result (``lavahazard run`` or ``lavahazard ensemble`` output).
    variable : str
        Name of a data variable on ``(..., y, x)``.
    time : float, optional
        For a variable on ``(time, y, x)``: the time since onset (s); the nearest snapshot
        is taken. Default: the last snapshot.
    at : mapping of str to float, optional
        Values of the other leading dimensions, nearest taken, e.g. ``{"quantile": 0.5}``
        or ``{"horizon": 3600}``; each such dimension must be given.

    Returns
    -------
    xarray.DataArray
        The map on ``(y, x)``, with the selected coordinates kept as scalars.

    Raises
    ------
    ExportError
        If the variable is missing or not on ``(..., y, x)``, a selection names a dimension
        the variable lacks, or a leading dimension is left unselected.
    """
    maps = [str(v) for v, da in ds.data_vars.items() if da.dims[-2:] == ("y", "x")]
    if variable not in maps:
        import difflib

        close = difflib.get_close_matches(variable, maps, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        what = "is not a map on (..., y, x)" if variable in ds.variables else "is not in the result"
        raise ExportError(f"{variable!r} {what}{hint} (its maps: {', '.join(maps)})")
    da = ds[variable]
    chosen = dict(at or {})
    if time is not None:
        chosen["time"] = float(time)
    for dim, value in chosen.items():
        if dim not in da.dims[:-2]:
            raise ExportError(
                f"variable {variable!r} has no dimension {dim!r} to select "
                f"(its dimensions: {', '.join(da.dims)})"
            )
        da = da.sel({dim: value}, method="nearest")
    leading = list(da.dims[:-2])
    if leading == ["time"]:
        da = da.isel(time=-1)
    elif leading:
        values = {d: ", ".join(f"{v:g}" for v in ds[d].values) for d in leading}
        raise ExportError(
            f"variable {variable!r} has one map per {' and '.join(leading)}: choose one with "
            + " ".join(f"--at {d}=VALUE ({values[d]})" for d in leading)
        )
    return da


def export_raster(
    ds: xr.Dataset,
    variable: str,
    path: str | os.PathLike,
    *,
    time: float | None = None,
    at: Mapping[str, float] | None = None,
) -> Path:
    """Write one map of a result as a north-up, georeferenced raster with nodata.

    Parameters
    ----------
    ds : xarray.Dataset
        A result, with regularly spaced, ascending ``x`` / ``y`` node coordinates (m) and,
        when the CRS is known, the ``spatial_ref`` grid mapping (its ``crs_wkt``).
    variable : str
        The variable to write (see :func:`select_map`).
    path : str or os.PathLike
        Output file; its suffix chooses the format (:data:`FORMATS`).
    time : float, optional
        Snapshot time since onset (s), nearest taken (see :func:`select_map`).
    at : mapping of str to float, optional
        Other selections, e.g. ``{"quantile": 0.9}``.

    Returns
    -------
    pathlib.Path
        The absolute path written (for ``.asc``, a ``.prj`` is written beside it when the
        CRS is known).

    Raises
    ------
    ExportError
        Bad variable or selection, unknown suffix, a grid that is not regular (or, for
        ``.asc``, not square).
    MissingDependencyError
        For a GeoTIFF without rasterio (the ``geo`` extra).
    OutputError
        If the file cannot be written.

    Examples
    --------
    >>> from lavahazard.io import open_result  # doctest: +SKIP
    >>> ds = open_result("out.nc")  # doctest: +SKIP
    >>> export_raster(ds, "max_lava_thickness", "thickness.tif")  # doctest: +SKIP
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in FORMATS:
        raise ExportError(
            f"cannot export to {target}: the file name must end in "
            + ", ".join(FORMATS)
            + " (GeoTIFF or ESRI ASCII grid)"
        )
    da = select_map(ds, variable, time=time, at=at)
    x = np.asarray(ds["x"].values, dtype=np.float64)
    y = np.asarray(ds["y"].values, dtype=np.float64)
    dx, dy = _spacing("x", x), _spacing("y", y)
    values = np.asarray(da.values, dtype=np.float32)[::-1]  # north row first
    values = np.where(np.isfinite(values), values, np.float32(NODATA))
    west, north = x[0] - dx / 2, y[-1] + dy / 2
    crs = _crs_of(ds)
    out = check_output_path(target)
    if suffix == ".asc":
        if not np.isclose(dx, dy, rtol=1e-9, atol=0.0):
            raise ExportError(
                f"cannot export to {target}: ESRI ASCII needs square cells, "
                f"the grid has dx={dx:g} m, dy={dy:g} m (write a .tif)"
            )
        _write_asc(out, values, west=west, south=y[0] - dy / 2, cellsize=dx, crs=crs)
    else:
        _write_geotiff(out, values, west=west, north=north, dx=dx, dy=dy, crs=crs, da=da)
    return out


def _spacing(name: str, c: np.ndarray) -> float:
    """Return the regular spacing (m) of an ascending coordinate, or raise ExportError."""
    if c.size < 2:
        raise ExportError(f"cannot export a map with {c.size} node(s) along {name}")
    d = np.diff(c)
    if not (np.all(d > 0) and np.allclose(d, d[0], rtol=1e-9, atol=0.0)):
        raise ExportError(f"the result's {name} coordinate is not regularly spaced and ascending")
    return float(d[0])


def _crs_of(ds: xr.Dataset) -> pyproj.CRS | None:
    """Return the result's CRS, from its grid-mapping variable, or None."""
    if "spatial_ref" not in ds.variables:
        return None
    wkt = ds["spatial_ref"].attrs.get("crs_wkt") or ds["spatial_ref"].attrs.get("spatial_ref")
    if not wkt:
        return None
    try:
        return pyproj.CRS.from_user_input(wkt)
    except pyproj.exceptions.CRSError as exc:
        raise ExportError(f"the result's CRS (spatial_ref crs_wkt) is unreadable: {exc}") from None


def _write_geotiff(out: Path, values, *, west, north, dx, dy, crs, da) -> None:
    rasterio = require("rasterio", extra="geo", purpose=f"writing the GeoTIFF {out}")
    profile = {
        "driver": "GTiff",
        "height": values.shape[0],
        "width": values.shape[1],
        "count": 1,
        "dtype": "float32",
        "crs": rasterio.crs.CRS.from_wkt(crs.to_wkt()) if crs is not None else None,
        "transform": rasterio.Affine(dx, 0.0, west, 0.0, -dy, north),
        "nodata": NODATA,
        "compress": "deflate",
        "predictor": 3,
    }
    with atomic_output(out, what="GeoTIFF", suffix=".tif") as tmp:
        with rasterio.open(tmp, "w", **profile) as dst:
            dst.write(values, 1)
            tags = {k: str(da.attrs[k]) for k in ("units", "long_name") if k in da.attrs}
            dst.update_tags(1, **tags)
            dst.set_band_description(1, str(da.name))


def _write_asc(out: Path, values, *, west, south, cellsize, crs) -> None:
    n_rows, n_cols = values.shape
    text = _io.StringIO()
    text.write(
        f"ncols {n_cols}\nnrows {n_rows}\nxllcorner {float(west)!r}\n"
        f"yllcorner {float(south)!r}\ncellsize {float(cellsize)!r}\nNODATA_value {NODATA!r}\n"
    )
    np.savetxt(text, values, fmt="%.9g")
    with atomic_output(out, what="ESRI ASCII grid", suffix=".asc") as tmp:
        tmp.write_text(text.getvalue())
    if crs is not None:
        wkt = crs.to_wkt("WKT1_ESRI") or crs.to_wkt("WKT1_GDAL")  # ESRI's .prj dialect first
        with atomic_output(out.with_suffix(".prj"), what="CRS file", suffix=".prj") as tmp:
            tmp.write_text(wkt + "\n")
