"""Result arrays become a CF-conventions :class:`xarray.Dataset`.

:func:`build_dataset` is the one builder every lavahazard output goes through (a single
run, an ensemble hazard map, a comparison), so that every file carries the same
coordinates, grid mapping, units and provenance:

- ``x`` / ``y`` node coordinates (m) with ``standard_name`` ``projection_x_coordinate`` /
  ``projection_y_coordinate`` and ``axis``; an optional ``time`` coordinate (s after the
  eruption onset) and other 1-D coordinates (``quantile``, ``horizon``, ...);
- one data variable per result array, its ``long_name`` / ``units`` / ``standard_name``
  taken from :data:`lavahazard.fields.VARIABLES` (an unregistered name is an error);
- when the CRS is known, a grid-mapping variable ``spatial_ref`` (``grid_mapping_name``,
  the projection parameters, ``crs_wkt`` as WKT from pyproj) that every map variable names
  in its ``grid_mapping`` attribute;
- global ``Conventions``, ``title``, ``source``, ``history``, the scenario TOML text and the
  run statistics.

Writing the dataset to disk is :func:`lavahazard.io.write_netcdf`'s job.
"""

from __future__ import annotations

import datetime as _dt
import numbers
from collections.abc import Mapping, Sequence

import numpy as np
import pyproj
import xarray as xr

from ._version import __version__
from .fields import variable_attrs

__all__ = ["CONVENTIONS", "GRID_MAPPING_NAME", "build_dataset", "grid_mapping_attrs"]

#: The CF version the datasets follow.
CONVENTIONS = "CF-1.11"
#: Name of the grid-mapping variable holding the CRS.
GRID_MAPPING_NAME = "spatial_ref"

_DEFAULT_TITLE = "lavahazard lava-flow simulation"
#: Global attributes the builder owns: ``attrs`` may not set them.
_RESERVED_ATTRS = ("Conventions", "source", "scenario")

_COORD_ATTRS = {
    "x": {
        "standard_name": "projection_x_coordinate",
        "long_name": "x coordinate of projection (node easting)",
        "units": "m",
        "axis": "X",
    },
    "y": {
        "standard_name": "projection_y_coordinate",
        "long_name": "y coordinate of projection (node northing)",
        "units": "m",
        "axis": "Y",
    },
    # Time since the eruption onset, an interval in s rather than "seconds since <date>":
    # a hazard scenario's eruption has no calendar date, and a made-up epoch would put a
    # false date into every CF tool. standard_name and axis make it the T axis for CF
    # readers (cf-xarray, Panoply); xarray opens it as plain float seconds.
    "time": {
        "standard_name": "time",
        "long_name": "time since eruption onset",
        "units": "s",
        "axis": "T",
    },
}


def build_dataset(
    *,
    x,
    y,
    data_vars: Mapping[str, object],
    time=None,
    coords: Mapping[str, object] | None = None,
    crs: str | None = None,
    attrs: Mapping[str, object] | None = None,
    scenario_text: str | None = None,
) -> xr.Dataset:
    """Build the CF dataset of a lavahazard result from plain arrays.

    Parameters
    ----------
    x : array_like of float, shape (n_cols,)
        Node x coordinates (m), strictly ascending.
    y : array_like of float, shape (n_rows,)
        Node y coordinates (m), strictly ascending (row 0 is the south row, as in Landlab).
    data_vars : mapping of str to array_like or tuple
        Variable name -> values. Each name must be registered in
        :data:`lavahazard.fields.VARIABLES`, which gives its ``long_name``, ``units`` and
        ``standard_name``. A value is either an array of shape ``(n_rows, n_cols)``
        (dimensions ``(y, x)``), an array of shape ``(n_time, n_rows, n_cols)`` (dimensions
        ``(time, y, x)``, needs ``time``), or a ``(dims, array)`` tuple for any other layout,
        e.g. ``(("vent",), vent_x)`` or ``(("quantile", "y", "x"), q)``.
        Floating-point arrays are stored as float64; every array is copied.
    time : array_like of float, shape (n_time,), optional
        Snapshot times (s after the eruption onset), strictly ascending; becomes the ``time``
        coordinate.
    coords : mapping of str to array_like, optional
        Further 1-D dimension coordinates (e.g. ``quantile``, ``horizon``), name -> values;
        each name must be registered in :data:`lavahazard.fields.VARIABLES` like a variable.
    crs : str, optional
        Coordinate reference system, WKT or an authority code such as ``"EPSG:32740"``.
        When given, the grid-mapping variable ``spatial_ref`` is added (see
        :func:`grid_mapping_attrs`) and every variable on ``(..., y, x)`` refers to it.
    attrs : mapping of str to object, optional
        Extra global attributes, typically run statistics (``wall_time_s``, ``n_steps``,
        ``particle_steps``, ``emitted_volume_m3``, ``active_volume_m3``,
        ``outflow_volume_m3``, ``volume_error``, ...). Numbers stay numbers, bools become
        0/1, ``None`` values are dropped; values must be str, numbers or 1-D sequences of
        numbers. ``title`` replaces the default title; ``history`` describes what made
        the dataset and is stamped with the current UTC time. ``Conventions``, ``source``
        and ``scenario`` are set by the builder and may not be given.
    scenario_text : str, optional
        The scenario TOML text (after overrides), stored as the ``scenario`` attribute.

    Returns
    -------
    xarray.Dataset
        Dataset with coordinates ``y``, ``x`` (and ``time``, ``coords``), the data variables,
        ``spatial_ref`` when ``crs`` is given, and the global attributes. Coordinates carry
        ``encoding["_FillValue"] = None`` so that no fill value is written for them.

    Raises
    ------
    KeyError
        If a variable or coordinate name is not registered in ``lavahazard.fields``.
    ValueError
        If coordinates are not 1-D, finite and strictly ascending, if an array's shape does
        not match its dimensions, if a name clashes with a coordinate, if ``crs`` cannot
        be parsed, or if ``attrs`` sets a reserved attribute.
    TypeError
        If an attribute value is not a string, number or sequence of numbers.

    Examples
    --------
    >>> import numpy as np
    >>> ds = build_dataset(
    ...     x=np.arange(3) * 10.0,
    ...     y=np.arange(2) * 10.0,
    ...     data_vars={"max_lava_thickness": np.ones((2, 3))},
    ...     attrs={"n_steps": 12},
    ... )
    >>> ds["max_lava_thickness"].attrs["units"]
    'm'
    >>> int(ds.attrs["n_steps"])
    12
    """
    x = _coordinate("x", x)
    y = _coordinate("y", y)
    sizes: dict[str, int] = {"y": y.size, "x": x.size}
    coord_vars: dict[str, xr.Variable] = {
        "y": xr.Variable(("y",), y, _COORD_ATTRS["y"]),
        "x": xr.Variable(("x",), x, _COORD_ATTRS["x"]),
    }
    if time is not None:
        t = _coordinate("time", time)
        sizes["time"] = t.size
        coord_vars["time"] = xr.Variable(("time",), t, _COORD_ATTRS["time"])
    for name, values in (coords or {}).items():
        if name in _COORD_ATTRS or name == GRID_MAPPING_NAME:
            raise ValueError(
                f"coordinate {name!r} is set by the builder (x, y, time, crs), not through coords"
            )
        cattrs = variable_attrs(name)
        c = _coordinate(name, values, ascending=False)
        sizes[name] = c.size
        coord_vars[name] = xr.Variable((name,), c, cattrs)
    for var in coord_vars.values():
        var.encoding["_FillValue"] = None

    gm_attrs = grid_mapping_attrs(crs) if crs is not None else None

    variables: dict[str, xr.Variable] = {}
    for name, value in data_vars.items():
        if name in coord_vars or name == GRID_MAPPING_NAME:
            raise ValueError(f"data variable {name!r} has the name of a coordinate")
        vattrs = variable_attrs(name)
        dims, array = _dims_and_array(name, value, has_time=time is not None)
        for dim, n in zip(dims, array.shape, strict=True):
            expected = sizes.setdefault(dim, n)
            if n != expected:
                raise ValueError(
                    f"data variable {name!r} has {n} values along dimension {dim!r}, "
                    f"expected {expected} (shape {array.shape} for dims {dims})"
                )
        if gm_attrs is not None and dims[-2:] == ("y", "x"):
            vattrs["grid_mapping"] = GRID_MAPPING_NAME
        variables[name] = xr.Variable(dims, array, vattrs)

    if gm_attrs is not None:
        variables[GRID_MAPPING_NAME] = xr.Variable((), np.int32(0), gm_attrs)

    return xr.Dataset(
        data_vars=variables,
        coords=coord_vars,
        attrs=_global_attrs(attrs, scenario_text),
    )


def grid_mapping_attrs(crs: str) -> dict[str, object]:
    """Return the CF grid-mapping attributes of a CRS.

    Parameters
    ----------
    crs : str
        WKT or an authority code (``"EPSG:32740"``).

    Returns
    -------
    dict of str
        The attributes of ``pyproj.CRS(crs).to_cf()``: ``grid_mapping_name``, the
        projection parameters and ``crs_wkt`` (WKT 2), plus ``spatial_ref`` holding the
        same WKT (GDAL reads it).

    Raises
    ------
    ValueError
        If ``crs`` is empty or pyproj cannot parse it.
    """
    if not isinstance(crs, str) or not crs.strip():
        raise ValueError(f"crs must be a non-empty WKT or authority string, got {crs!r}")
    try:
        cf = pyproj.CRS.from_user_input(crs).to_cf()
    except pyproj.exceptions.CRSError as exc:
        raise ValueError(f"crs {crs!r} is not a coordinate reference system: {exc}") from None
    out: dict[str, object] = {}
    for key, value in cf.items():
        if value is None:
            continue
        out[key] = _attr_value(key, value)
    out["spatial_ref"] = out["crs_wkt"]
    return out


def _coordinate(name: str, values, *, ascending: bool = True) -> np.ndarray:
    """Check a 1-D coordinate and return it as a float64 (or original numeric) copy."""
    arr = np.array(values)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(
            f"coordinate {name!r} must be a non-empty 1-D array, got shape {arr.shape}"
        )
    if not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"coordinate {name!r} must be numeric, got dtype {arr.dtype}")
    if np.issubdtype(arr.dtype, np.floating):
        arr = arr.astype(np.float64)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"coordinate {name!r} holds non-finite values")
    if ascending and arr.size > 1 and not np.all(np.diff(arr) > 0):
        raise ValueError(f"coordinate {name!r} must be strictly ascending, got {arr}")
    return arr


def _dims_and_array(name: str, value, *, has_time: bool) -> tuple[tuple[str, ...], np.ndarray]:
    """Split a ``data_vars`` value into dimension names and an owned array."""
    if isinstance(value, tuple):
        if len(value) != 2:
            raise ValueError(
                f"data variable {name!r}: a tuple value must be (dims, array), "
                f"got {len(value)} items"
            )
        dims, array = value
        dims = (dims,) if isinstance(dims, str) else tuple(dims)
        array = np.array(array)
        if len(dims) != array.ndim:
            raise ValueError(
                f"data variable {name!r} has {array.ndim} dimensions "
                f"but dims {dims} names {len(dims)}"
            )
    else:
        array = np.array(value)
        if array.ndim == 2:
            dims = ("y", "x")
        elif array.ndim == 3:
            if not has_time:
                raise ValueError(
                    f"data variable {name!r} is 3-D (time, y, x) but no time coordinate was given"
                )
            dims = ("time", "y", "x")
        else:
            raise ValueError(
                f"data variable {name!r} has shape {array.shape}: give 2-D (y, x) or 3-D "
                "(time, y, x) arrays, or a (dims, array) tuple"
            )
    if np.issubdtype(array.dtype, np.floating):
        array = array.astype(np.float64, copy=False)
    elif array.dtype == object:
        raise ValueError(f"data variable {name!r} has dtype object; give numeric or bool values")
    return dims, array


def _attr_value(key: str, value):
    """Turn an attribute value into something netCDF stores and reads back unchanged."""
    if isinstance(value, (bool, np.bool_)):
        return int(value)
    if isinstance(value, str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, (bytes, bytearray)):
        arr = np.asarray(value)
        if arr.ndim == 1 and arr.size > 0 and arr.dtype.kind in "biuf":
            return arr.astype(np.int64 if arr.dtype.kind in "biu" else np.float64)
    raise TypeError(
        f"attribute {key!r} has value {value!r} of type {type(value).__name__}: "
        "give a str, a number or a 1-D sequence of numbers"
    )


def _global_attrs(attrs: Mapping[str, object] | None, scenario_text: str | None) -> dict:
    """Assemble the global attributes: provenance first, then the caller's."""
    extra = dict(attrs or {})
    for key in _RESERVED_ATTRS:
        if key in extra:
            raise ValueError(
                f"global attribute {key!r} is set by build_dataset and cannot be given in attrs"
                + (" (pass scenario_text instead)" if key == "scenario" else "")
            )
    what = extra.pop("history", None) or "created by lavahazard.maps.build_dataset"
    stamp = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    out: dict[str, object] = {
        "Conventions": CONVENTIONS,
        "title": str(extra.pop("title", None) or _DEFAULT_TITLE),
        "source": f"lavahazard {__version__}",
        "history": f"{stamp}: {what} (lavahazard {__version__})",
    }
    if scenario_text is not None:
        out["scenario"] = str(scenario_text)
    for key, value in extra.items():
        if not isinstance(key, str) or not key:
            raise TypeError(f"attribute names must be non-empty strings, got {key!r}")
        if value is None:
            continue
        out[key] = _attr_value(key, value)
    return out
