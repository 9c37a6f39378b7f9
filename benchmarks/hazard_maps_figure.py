"""Draw the four hazard maps of an ensemble's NetCDF file as one picture (the docs' figures).

Usage: ``python benchmarks/hazard_maps_figure.py HAZARD.nc OUT.png [--horizon S]
[--extent XMIN,XMAX,YMIN,YMAX] [--time-unit h|d] [--contour M]``.

Panels: the inundation probability, the probability of arrival within ``--horizon`` seconds
(default: the file's second horizon), the median arrival time among the members that arrived,
and the mean of the members' maximum thickness with the sampled vents (``vent_density > 0``);
elevation contours every ``--contour`` metres (default 200) above 0 m; the arrival-time scale
ends at the 99th percentile of the map. ``docs/ensemble.md`` shows the pictures this draws
from ``lavahazard ensemble scenarios/<name>_hazard.toml``.
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")

import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

UNITS = {"h": 3600.0, "d": 86400.0}


def draw(path, out, horizon=None, extent=None, time_unit="h", contour=200.0):
    ds = xr.open_dataset(path)
    horizons = ds["horizon"].values
    if horizon is None:
        horizon = float(horizons[min(1, horizons.size - 1)])
    k = int(np.argmin(np.abs(horizons - horizon)))
    scale, unit = UNITS[time_unit], {"h": "hours", "d": "days"}[time_unit]
    if extent is not None:
        x0, x1, y0, y1 = extent
        ds = ds.sel(x=slice(x0, x1), y=slice(y0, y1) if ds.y[0] < ds.y[-1] else slice(y1, y0))
    x, y = ds.x.values / 1e3, ds.y.values / 1e3
    z = ds["topographic__elevation"].values
    members = int(ds.attrs.get("members_completed", 0))
    p = ds["inundation_probability"].where(ds["inundation_probability"] > 0)
    arr = ds["arrival_probability"].isel(horizon=k)
    arr = arr.where(arr > 0)
    median = ds["arrival_time_quantile"].sel(quantile=0.5, method="nearest") / scale
    thick = ds["mean_thickness"].where(ds["mean_thickness"] > 1e-3)
    vents = ds["vent_density"].values > 0

    # from one interval up: a 0 m contour would trace the roughness of a plain at sea level
    levels = np.arange(contour, max(float(np.nanmax(z)), contour) + contour, contour)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8.6))
    pmax = float(np.nanmax(p.values)) if np.isfinite(p.values).any() else 1.0
    panels = [
        (p, f"inundation probability ({members} members)", "magma_r", "probability", None),
        (arr, f"probability of arrival within {_amount(horizons[k] / scale, unit)}", "magma_r",
         "probability", None),
        (median, "median arrival time (members that arrived)", "viridis",
         f"{unit} after onset", None),
        (thick, "mean of the members' maximum thickness", "cividis_r", "m",
         mcolors.LogNorm(vmin=1e-3, vmax=max(float(np.nanmax(thick.values)), 1e-2))),
    ]  # fmt: skip
    for ax, (field, title, cmap, label, norm) in zip(axes.flat, panels, strict=True):
        kw = {"norm": norm} if norm is not None else {}
        extend = "neither"
        if label == "probability":
            kw.update(vmin=0.0, vmax=pmax)
        elif norm is None and np.isfinite(field.values).any():
            # times: the scale ends at the 99th percentile, so that a few late nodes (lava that
            # crept on for days) do not flatten the colours of the rest
            top = float(np.nanpercentile(field.values, 99))
            extend = "max" if top < float(np.nanmax(field.values)) else "neither"
            kw.update(vmin=0.0, vmax=top)
        m = ax.pcolormesh(x, y, field.values, cmap=cmap, shading="nearest", **kw)
        fig.colorbar(m, ax=ax, label=label, extend=extend)
        ax.contour(x, y, z, levels=levels, colors="0.6", linewidths=0.5)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x (km)")
        ax.set_ylabel("y (km)")
        ax.set_aspect("equal")
    jj, ii = np.nonzero(vents)
    axes[1, 1].scatter(x[ii], y[jj], s=2, c="red", label="sampled vents (vent_density > 0)")
    axes[1, 1].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("hazard")
    ap.add_argument("out")
    ap.add_argument("--horizon", type=float, default=None)
    ap.add_argument("--extent", default=None, help="XMIN,XMAX,YMIN,YMAX in m")
    ap.add_argument("--time-unit", choices=sorted(UNITS), default="h")
    ap.add_argument("--contour", type=float, default=200.0, help="contour interval, m")
    a = ap.parse_args(argv)
    extent = [float(v) for v in a.extent.split(",")] if a.extent else None
    draw(a.hazard, a.out, a.horizon, extent, a.time_unit, a.contour)


def _amount(value, unit):
    """``value`` with its unit, singular for one (``1 day``, ``6 hours``)."""
    return f"{value:g} {unit[:-1] if value == 1 else unit}"


if __name__ == "__main__":
    main()
