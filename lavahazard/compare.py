"""Footprint fit: how well a simulated lava footprint matches a mapped one.

The observed footprint (a polygon file, a raster mask, a shapely geometry or a mask
DataArray) is brought onto the nodes of the simulated grid and both become boolean masks;
every area is a node count times the cell area (each node stands for the cell around it):

- Jaccard index ``area(sim ∩ obs) / area(sim ∪ obs)``,
- hit rate ``area(sim ∩ obs) / area(obs)``,
- false-alarm rate ``area(sim − obs) / area(sim)`` (simulated outside the observed).

Vector outlines are read with pyogrio (GDAL/OGR: GeoPackage, shapefile, GeoJSON, KML, ...)
and reprojected into the simulation's CRS with pyproj; a file without a CRS is taken to
be in the simulation's CRS, with a warning. Polygons are rasterised by testing node centres
(a node strictly inside the polygon is lava, :func:`shapely.contains_xy`); raster masks on
another grid are resampled onto the simulated nodes by nearest neighbour, and must be in
the simulation's CRS (checked when both CRSs are known).

Vector inputs need the ``geo`` extra (``pyogrio`` and ``shapely``). pyogrio, maintained by
the GeoPandas developers, reads through GDAL/OGR's drivers from wheels that bundle GDAL (as
rasterio's do) and hands over the geometries as WKB arrays, without pandas or geopandas;
fiona would read the same formats feature by feature. A GeoJSON file is WGS 84 by RFC 7946,
and OGR says so; one whose coordinates are not degrees (written in projected metres without
the legacy ``crs`` member) is taken as having no CRS.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from pathlib import Path

import numpy as np
import pyproj
import xarray as xr

from ._optional import require
from .errors import LavaHazardError, LavaHazardWarning, TerrainError

__all__ = ["FootprintError", "FootprintFit", "footprint_fit", "observed_mask", "rasterize_geometry"]

_SIMULATED_VARIABLES = ("max_lava_thickness", "lava_thickness")
_RASTER_SUFFIXES = (".asc", ".nc")


class FootprintError(LavaHazardError, ValueError):
    """A footprint cannot be compared: missing or malformed file, empty or off-grid footprint."""


@dataclasses.dataclass(frozen=True)
class FootprintFit:
    """Scores of a simulated footprint against an observed one.

    Attributes
    ----------
    jaccard : float
        ``area(sim ∩ obs) / area(sim ∪ obs)`` (1), 0 when both are empty.
    hit_rate : float
        ``area(sim ∩ obs) / area(obs)`` (1): the share of the observed flow that was simulated.
    false_alarm_rate : float
        ``area(sim − obs) / area(sim)`` (1): the share of the simulated flow outside the
        observed one; 0 when the simulated footprint is empty.
    simulated_area_m2, observed_area_m2, intersection_area_m2, union_area_m2 : float
        Areas (m²) on the simulated grid: node count times ``cell_area_m2``.
    cell_area_m2 : float
        Area of one grid cell (m²).
    threshold_m : float
        Thickness (m) above which a simulated node counts as inundated (NaN when the
        simulated input was already a boolean mask).
    """

    jaccard: float
    hit_rate: float
    false_alarm_rate: float
    simulated_area_m2: float
    observed_area_m2: float
    intersection_area_m2: float
    union_area_m2: float
    cell_area_m2: float
    threshold_m: float = float("nan")

    def to_dict(self) -> dict[str, float]:
        """Return the scores and areas as a plain ``{name: float}`` dictionary."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def __str__(self) -> str:
        rows = [
            ("Jaccard index", f"{self.jaccard:.4f}", ""),
            ("hit rate", f"{self.hit_rate:.4f}", ""),
            ("false-alarm rate", f"{self.false_alarm_rate:.4f}", ""),
            ("simulated area", f"{self.simulated_area_m2:.1f}", "m2"),
            ("observed area", f"{self.observed_area_m2:.1f}", "m2"),
            ("intersection area", f"{self.intersection_area_m2:.1f}", "m2"),
            ("union area", f"{self.union_area_m2:.1f}", "m2"),
            ("cell area", f"{self.cell_area_m2:.1f}", "m2"),
        ]
        if not np.isnan(self.threshold_m):
            rows.append(("thickness threshold", f"{self.threshold_m:g}", "m"))
        w0 = max(len(r[0]) for r in rows)
        w1 = max(len(r[1]) for r in rows)
        lines = [f"{'footprint fit':<{w0 + 2}}  {'value':>{w1}}  unit"]
        lines += [f"  {name:<{w0}}  {value:>{w1}}  {unit}".rstrip() for name, value, unit in rows]
        return "\n".join(lines)


def footprint_fit(
    simulated,
    observed,
    *,
    threshold: float = 0.1,
    observed_variable: str | None = None,
    observed_layer: str | None = None,
) -> FootprintFit:
    """Score a simulated lava footprint against a mapped (observed) one.

    Parameters
    ----------
    simulated : xarray.Dataset or xarray.DataArray
        A result dataset (its ``max_lava_thickness``, else ``lava_thickness``, is used) or a
        DataArray of thickness (m) or of booleans, on dimensions ``(y, x)`` with regularly
        spaced 1-D ``x`` / ``y`` coordinates (m).
    observed : str, os.PathLike, shapely geometry or xarray.DataArray
        The mapped footprint:

        - any vector file GDAL/OGR reads (GeoPackage, shapefile, GeoJSON, KML, ...), through
          pyogrio: the union of its polygons, reprojected into the simulation's CRS;
        - ``.asc`` or ``.nc`` raster mask: nonzero and finite values are lava;
        - a shapely (multi)polygon;
        - a DataArray mask (bool, or nonzero and finite = lava) on ``(y, x)``.

        Polygons are rasterised on the simulated nodes; rasters on another grid are resampled
        by nearest neighbour (nodes outside the raster are not lava).
    threshold : float, default 0.1
        Thickness (m) above which (strictly) a simulated node is inundated. Ignored for a
        boolean ``simulated``.
    observed_variable : str, optional
        Variable of a ``.nc`` mask; by default its only variable on ``(y, x)``.
    observed_layer : str, optional
        Layer of a vector file; by default its only layer.

    Returns
    -------
    FootprintFit
        Jaccard index, hit rate, false-alarm rate and the areas (m²).

    Raises
    ------
    FootprintError
        If a file is missing or malformed, the observed footprint covers no node of the
        simulated grid, the grids are not regular, a raster mask is in another CRS, or a
        vector file has several layers and none is named.
    MissingDependencyError
        If a vector input needs pyogrio / shapely (the ``geo`` extra) and they are missing.

    Warns
    -----
    LavaHazardWarning
        If part of the observed footprint lies outside the simulated grid (that part is
        ignored, which raises the hit rate), or if a vector file has no CRS while the
        simulation has one (its coordinates are then taken to be in the simulation's CRS).

    Examples
    --------
    >>> import numpy as np, xarray as xr
    >>> x = np.arange(10) * 10.0
    >>> y = np.arange(8) * 10.0
    >>> sim = xr.DataArray(np.zeros((8, 10)), coords={"y": y, "x": x}, dims=("y", "x"))
    >>> sim[1:4, 1:5] = 2.0
    >>> obs = xr.zeros_like(sim, dtype=bool)
    >>> obs[2:5, 3:7] = True
    >>> fit = footprint_fit(sim, obs)
    >>> round(fit.jaccard, 3), fit.intersection_area_m2
    (0.2, 400.0)
    """
    if not (np.isfinite(threshold) and threshold >= 0):
        raise FootprintError(f"threshold must be a finite thickness >= 0 m, got {threshold!r}")
    sim, threshold_m, sim_crs = _simulated_mask(simulated, threshold)
    x = sim.coords["x"].values
    y = sim.coords["y"].values
    dx = _spacing("simulated", "x", x)
    dy = _spacing("simulated", "y", y)
    cell_area = dx * dy
    obs = observed_mask(
        observed, x=x, y=y, crs=sim_crs, variable=observed_variable, layer=observed_layer
    )

    sim_m = np.asarray(sim.values, dtype=bool)
    n_sim = int(np.count_nonzero(sim_m))
    n_obs = int(np.count_nonzero(obs))
    n_int = int(np.count_nonzero(sim_m & obs))
    n_uni = n_sim + n_obs - n_int
    return FootprintFit(
        jaccard=n_int / n_uni if n_uni else 0.0,
        hit_rate=n_int / n_obs,
        false_alarm_rate=(n_sim - n_int) / n_sim if n_sim else 0.0,
        simulated_area_m2=n_sim * cell_area,
        observed_area_m2=n_obs * cell_area,
        intersection_area_m2=n_int * cell_area,
        union_area_m2=n_uni * cell_area,
        cell_area_m2=cell_area,
        threshold_m=threshold_m,
    )


def observed_mask(
    observed,
    *,
    x,
    y,
    crs: str | None = None,
    variable: str | None = None,
    layer: str | None = None,
) -> np.ndarray:
    """Bring an observed footprint onto grid nodes as a boolean mask.

    Parameters
    ----------
    observed : str, os.PathLike, shapely geometry or xarray.DataArray
        As in :func:`footprint_fit`.
    x : ndarray of float, shape (n_cols,)
        Node x coordinates of the target grid (m).
    y : ndarray of float, shape (n_rows,)
        Node y coordinates of the target grid (m).
    crs : str, optional
        CRS of the target grid: vector footprints in another CRS are reprojected into it;
        raster masks must be in it.
    variable : str, optional
        Variable of a ``.nc`` mask.
    layer : str, optional
        Layer of a vector file holding several (GeoPackage, KML, ...).

    Returns
    -------
    ndarray of bool, shape (n_rows, n_cols)
        True where the observed footprint covers the node.

    Raises
    ------
    FootprintError
        See :func:`footprint_fit`; in particular if the footprint covers no node.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    label = "the observed DataArray"
    if isinstance(observed, xr.DataArray):
        mask = _resample_raster(observed, x, y, label=label)
    elif isinstance(observed, (str, os.PathLike)):
        path = Path(observed)
        label = str(path)
        if not path.exists():
            raise FootprintError(f"observed footprint {path} does not exist")
        if path.suffix.lower() in _RASTER_SUFFIXES:
            if path.suffix.lower() == ".asc":
                raster, file_crs = _read_asc(path)
            else:
                raster, file_crs = _read_nc(path, variable)
            _check_crs(file_crs, crs, label)
            mask = _resample_raster(raster, x, y, label=label)
        else:
            geom, file_crs = _read_vector(path, layer)
            geom = _to_crs(geom, file_crs, crs, label)
            mask = rasterize_geometry(geom, x, y, label=label)
    elif hasattr(observed, "geom_type") and hasattr(observed, "bounds"):
        label = f"the observed {observed.geom_type}"
        mask = rasterize_geometry(observed, x, y, label=label)
    else:
        raise FootprintError(
            f"observed footprint must be a file path, a shapely geometry or an xarray.DataArray, "
            f"got {type(observed).__name__}"
        )
    if not mask.any():
        raise FootprintError(
            f"observed footprint {label} covers no node of the simulated grid "
            f"(x {x[0]:g}..{x[-1]:g} m, y {y[0]:g}..{y[-1]:g} m): check its extent and CRS"
        )
    return mask


def rasterize_geometry(geom, x, y, *, label: str = "the geometry") -> np.ndarray:
    """Rasterise a polygon on grid nodes: a node strictly inside is True.

    Parameters
    ----------
    geom : shapely.Polygon or shapely.MultiPolygon
        Footprint polygon(s), in the grid's CRS (m); holes are honoured.
    x : ndarray of float, shape (n_cols,)
        Node x coordinates (m), ascending.
    y : ndarray of float, shape (n_rows,)
        Node y coordinates (m), ascending.
    label : str, optional
        How to name the geometry in messages.

    Returns
    -------
    ndarray of bool, shape (n_rows, n_cols)
        True at nodes inside ``geom`` (nodes on its boundary are outside).

    Raises
    ------
    FootprintError
        If ``geom`` is empty or has no area, or lies wholly outside the grid.

    Warns
    -----
    LavaHazardWarning
        If part of ``geom`` lies outside the grid.
    """
    shapely = _require_shapely()
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if geom.is_empty or geom.area <= 0:
        raise FootprintError(
            f"observed footprint {label} is empty or has no area ({geom.geom_type})"
        )
    mask = np.zeros((y.size, x.size), dtype=bool)
    xmin, ymin, xmax, ymax = geom.bounds
    hx = 0.5 * (x[-1] - x[0]) / max(x.size - 1, 1)
    hy = 0.5 * (y[-1] - y[0]) / max(y.size - 1, 1)
    gxmin, gxmax, gymin, gymax = x[0] - hx, x[-1] + hx, y[0] - hy, y[-1] + hy
    if xmax < gxmin or xmin > gxmax or ymax < gymin or ymin > gymax:
        raise FootprintError(
            f"observed footprint {label} (x {xmin:g}..{xmax:g} m, y {ymin:g}..{ymax:g} m) does "
            f"not overlap the simulated grid (x {gxmin:g}..{gxmax:g} m, y {gymin:g}..{gymax:g} m): "
            "check that both are in the same CRS"
        )
    if xmin < gxmin or xmax > gxmax or ymin < gymin or ymax > gymax:
        warnings.warn(
            f"observed footprint {label} extends beyond the simulated grid; the part outside "
            "is ignored",
            LavaHazardWarning,
            stacklevel=3,
        )
    # test only the nodes inside the bounding box of the geometry
    i0, i1 = np.searchsorted(y, ymin, "left"), np.searchsorted(y, ymax, "right")
    j0, j1 = np.searchsorted(x, xmin, "left"), np.searchsorted(x, xmax, "right")
    if i1 > i0 and j1 > j0:
        shapely.prepare(geom)
        xx, yy = np.meshgrid(x[j0:j1], y[i0:i1])
        mask[i0:i1, j0:j1] = shapely.contains_xy(geom, xx, yy)
    return mask


def _simulated_mask(simulated, threshold: float) -> tuple[xr.DataArray, float, str | None]:
    """Return the simulated footprint as a boolean (y, x) DataArray, the threshold and CRS."""
    crs = None
    if isinstance(simulated, xr.Dataset):
        name = next((n for n in _SIMULATED_VARIABLES if n in simulated.data_vars), None)
        if name is None:
            have = ", ".join(map(str, simulated.data_vars)) or "none"
            raise FootprintError(
                "the simulated dataset has none of the variables "
                f"{', '.join(_SIMULATED_VARIABLES)} (it has {have})"
            )
        crs = _dataset_crs(simulated)
        da = simulated[name]
    elif isinstance(simulated, xr.DataArray):
        da = simulated
        name = da.name or "the simulated DataArray"
    else:
        raise FootprintError(
            f"simulated must be an xarray.Dataset or DataArray, got {type(simulated).__name__}"
        )
    da = _as_yx(da, f"simulated {name}")
    if da.dtype == bool:
        return da, float("nan"), crs
    values = np.asarray(da.values, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        mask = np.isfinite(values) & (values > threshold)
    return da.copy(data=mask), float(threshold), crs


def _as_yx(da: xr.DataArray, label: str) -> xr.DataArray:
    """Check that a DataArray is on (y, x) with 1-D coordinates, and order its dims so."""
    if set(da.dims) != {"y", "x"}:
        raise FootprintError(f"{label} must have dimensions (y, x), got {da.dims}")
    for c in ("x", "y"):
        if c not in da.coords or da.coords[c].ndim != 1:
            raise FootprintError(f"{label} has no 1-D {c!r} coordinate")
    return da.transpose("y", "x")


def _spacing(label: str, name: str, c: np.ndarray) -> float:
    """Return the regular spacing (m) of a strictly ascending 1-D coordinate."""
    if c.size < 2:
        raise FootprintError(f"the {label} grid needs at least 2 nodes along {name}, got {c.size}")
    d = np.diff(c.astype(np.float64))
    if not np.all(d > 0):
        raise FootprintError(f"the {label} {name} coordinate must be strictly ascending")
    if not np.allclose(d, d[0], rtol=1e-6, atol=0.0):
        raise FootprintError(
            f"the {label} grid is not regular along {name} (spacing {d.min():g}..{d.max():g} m)"
        )
    return float(d.mean())


def _nearest(src: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Find the nearest ``src`` index of each target, and whether it is inside ``src``'s cells.

    ``src`` is strictly ascending with at least two values; a target farther than half a
    spacing beyond either end is outside. Ties go to the lower coordinate.
    """
    i = np.clip(np.searchsorted(src, targets), 1, src.size - 1)
    lower = targets - src[i - 1] <= src[i] - targets
    idx = np.where(lower, i - 1, i)
    half_lo = 0.5 * (src[1] - src[0])
    half_hi = 0.5 * (src[-1] - src[-2])
    inside = (targets >= src[0] - half_lo) & (targets <= src[-1] + half_hi)
    return idx, inside


def _resample_raster(da: xr.DataArray, x: np.ndarray, y: np.ndarray, *, label: str) -> np.ndarray:
    """Resample a mask raster onto nodes ``x``, ``y`` by nearest neighbour."""
    da = _as_yx(da, f"observed raster {label}")
    da = da.sortby("y").sortby("x")
    values = np.asarray(da.values)
    if values.dtype == bool:
        lava = values
    elif np.issubdtype(values.dtype, np.number):
        with np.errstate(invalid="ignore"):
            lava = np.isfinite(values) & (values != 0)
    else:
        raise FootprintError(f"observed raster {label} has non-numeric values ({values.dtype})")
    ox = da.coords["x"].values.astype(np.float64)
    oy = da.coords["y"].values.astype(np.float64)
    _spacing(f"observed raster {label}", "x", ox)
    _spacing(f"observed raster {label}", "y", oy)
    same = ox.shape == x.shape and oy.shape == y.shape and np.allclose(ox, x) and np.allclose(oy, y)
    if same:
        return lava.copy()
    jx, inx = _nearest(ox, x)
    iy, iny = _nearest(oy, y)
    mask = lava[np.ix_(iy, jx)] & np.outer(iny, inx)
    # lava outside the simulated grid is ignored: say so
    hx = 0.5 * (x[-1] - x[0]) / (x.size - 1) if x.size > 1 else 0.0
    hy = 0.5 * (y[-1] - y[0]) / (y.size - 1) if y.size > 1 else 0.0
    out_x = (ox < x[0] - hx) | (ox > x[-1] + hx)
    out_y = (oy < y[0] - hy) | (oy > y[-1] + hy)
    if (lava & (out_y[:, None] | out_x[None, :])).any():
        warnings.warn(
            f"observed footprint {label} extends beyond the simulated grid; the part outside "
            "is ignored",
            LavaHazardWarning,
            stacklevel=4,
        )
    return mask


def _require_shapely():
    return require("shapely", extra="geo", purpose="comparing with a vector footprint")


def _read_vector(path: Path, layer: str | None):
    """Read the union of a vector file's polygons with GDAL/OGR, and the file's CRS (or None).

    pyogrio reads every format OGR reads (GeoPackage, shapefile, GeoJSON, KML, FlatGeobuf,
    ...). The CRS is None where the file has none, or where OGR reports WGS 84 for
    coordinates that are no longitudes and latitudes (a GeoJSON file without its legacy
    ``crs`` member, written in projected metres).
    """
    shapely = _require_shapely()
    pyogrio = require("pyogrio", extra="geo", purpose=f"reading the vector footprint {path}")
    try:
        with warnings.catch_warnings():
            # an unclosed ring: shapely closes it below (on_invalid="fix")
            warnings.filterwarnings("ignore", "Non closed ring", RuntimeWarning)
            layers = [str(name) for name, _ in pyogrio.list_layers(path)]
    except pyogrio.errors.DataSourceError as exc:
        raise FootprintError(
            f"observed footprint {path} is not a vector file GDAL/OGR reads: {exc}"
        ) from None
    layer = _one_of(path, layer, layers, "layer", "name one (--layer, observed_layer)")
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "Non closed ring", RuntimeWarning)
            meta, _, wkb, _ = pyogrio.raw.read(path, layer=layer, read_geometry=True)
    except (pyogrio.errors.DataSourceError, pyogrio.errors.DataLayerError) as exc:
        raise FootprintError(f"observed footprint {path} cannot be read: {exc}") from None
    geoms = []
    for k, g in enumerate(shapely.from_wkb(wkb, on_invalid="fix") if wkb is not None else []):
        if g is None or g.is_empty:
            continue
        parts = shapely.get_parts(g) if g.geom_type == "GeometryCollection" else [g]
        for part in parts:
            if part.geom_type not in ("Polygon", "MultiPolygon"):
                raise FootprintError(
                    f"observed footprint {path}: feature {k} is a {part.geom_type}, "
                    "expected polygons"
                )
            geoms.append(shapely.force_2d(part))
    if not geoms:
        raise FootprintError(f"observed footprint {path} holds no polygon")
    geom = _union(geoms)
    crs = meta.get("crs") or None
    prj = path.with_suffix(".prj")
    if crs is None and path.suffix.lower() == ".shp" and prj.is_file():
        crs = prj.read_text().strip() or None  # OGR skips WKT 2 in a .prj; pyproj reads it
    if crs is not None:
        try:
            c = pyproj.CRS.from_user_input(crs)
        except pyproj.exceptions.CRSError as exc:
            raise FootprintError(
                f"observed footprint {path}: its CRS is unreadable: {exc}"
            ) from None
        xmin, ymin, xmax, ymax = geom.bounds
        if c.is_geographic and (max(abs(xmin), abs(xmax)) > 360 or max(abs(ymin), abs(ymax)) > 90):
            crs = None  # OGR's default WGS 84 for coordinates that are not degrees
    return geom, crs


def _to_crs(geom, file_crs: str | None, simulated_crs: str | None, label: str):
    """Reproject a footprint geometry into the simulation's CRS, saying what was assumed."""
    if simulated_crs is None:
        return geom  # a synthetic terrain: its metres are the only frame there is
    if file_crs is None:
        warnings.warn(
            f"observed footprint {label} has no CRS; its coordinates are taken to be in the "
            f"simulation's CRS ({pyproj.CRS.from_user_input(simulated_crs).name})",
            LavaHazardWarning,
            stacklevel=4,
        )
        return geom
    src = pyproj.CRS.from_user_input(file_crs)
    dst = pyproj.CRS.from_user_input(simulated_crs)
    if src.equals(dst, ignore_axis_order=True):
        return geom
    shapely = _require_shapely()
    transformer = pyproj.Transformer.from_crs(src, dst, always_xy=True)

    def forward(xy):
        x, y = transformer.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([x, y])

    out = shapely.transform(geom, forward)
    if not np.all(np.isfinite(out.bounds)):
        raise FootprintError(
            f"observed footprint {label} cannot be reprojected from {src.name!r} to the "
            f"simulation's {dst.name!r} (coordinates outside the projection's domain)"
        )
    return out


def _union(geoms):
    shapely = _require_shapely()
    geoms = [g if g.is_valid else shapely.make_valid(g) for g in geoms]
    return shapely.union_all(geoms)


def _read_asc(path: Path) -> tuple[xr.DataArray, str | None]:
    """Read an ESRI ASCII mask with :mod:`lavahazard.terrain` as a (y, x) DataArray."""
    from .terrain import read_esri_ascii

    try:
        grid, crs = read_esri_ascii(path)
    except TerrainError as exc:
        raise FootprintError(f"observed footprint {path} is not a usable .asc mask: {exc}") from exc
    shape = grid.shape
    values = np.asarray(grid.at_node["topographic__elevation"], dtype=np.float64).reshape(shape)
    x = np.asarray(grid.x_of_node).reshape(shape)[0, :]
    y = np.asarray(grid.y_of_node).reshape(shape)[:, 0]
    da = xr.DataArray(values, coords={"y": y, "x": x}, dims=("y", "x"))
    return da, crs


def _read_nc(path: Path, variable: str | None) -> tuple[xr.DataArray, str | None]:
    """Read a NetCDF mask variable on (y, x), and the CRS of its grid mapping (or None)."""
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise FootprintError(
            f"observed footprint {path} is not a readable NetCDF file: {exc}"
        ) from exc
    candidates = [n for n, v in ds.data_vars.items() if set(v.dims) == {"y", "x"}]
    variable = _one_of(
        path, variable, candidates, "variable", "name one with observed_variable", " on (y, x)"
    )
    return ds[variable], _dataset_crs(ds, ds[variable])


def _dataset_crs(ds: xr.Dataset, da: xr.DataArray | None = None) -> str | None:
    """Return the WKT of a dataset's grid mapping, if any."""
    names = []
    for v in ([da] if da is not None else []) + list(ds.data_vars.values()):
        gm = v.attrs.get("grid_mapping") or v.encoding.get("grid_mapping")
        if gm:
            names.append(gm)
    names.append("spatial_ref")
    for gm in names:
        if gm in ds.variables:
            attrs = ds[gm].attrs
            wkt = attrs.get("crs_wkt") or attrs.get("spatial_ref")
            if wkt:
                return str(wkt)
    return None


def _check_crs(observed_crs: str | None, simulated_crs: str | None, label: str) -> None:
    """Raise if both CRSs are known and pyproj says they differ."""
    if not observed_crs or not simulated_crs:
        return
    try:
        a = pyproj.CRS.from_user_input(observed_crs)
        b = pyproj.CRS.from_user_input(simulated_crs)
    except pyproj.exceptions.CRSError:
        return  # cannot tell; the extent check still catches gross mismatches
    if not a.equals(b, ignore_axis_order=True):
        raise FootprintError(
            f"observed footprint {label} is in CRS {a.name!r} but the simulation is in "
            f"{b.name!r}; reproject the raster mask first (vector outlines are reprojected)"
        )


def _one_of(path, given, names, what, name_it, where=""):
    """``given`` if it is one of ``names``, else the only one of them; else a FootprintError.

    ``what`` is what the names are (``"layer"``), ``name_it`` how to choose one, ``where`` what
    qualifies them (``" on (y, x)"``); the messages name the file ``path`` and what it has.
    """
    have = ", ".join(map(str, names)) or "none"
    if given is None:
        if len(names) != 1:
            raise FootprintError(
                f"observed footprint {path} has {len(names)} {what}s{where} ({have}): {name_it}"
            )
        return names[0]
    if given not in names:
        raise FootprintError(
            f"observed footprint {path} has no {what} {given!r}{where}; it has {have}"
        )
    return given
