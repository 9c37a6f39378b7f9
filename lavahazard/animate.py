"""A single eruption as it advances: frames of the lava on the 3-D terrain, written as GIF or MP4.

:func:`animate` runs a scenario with the Landlab component
(:meth:`lavahazard.component.LavaFlowSPH.from_scenario`, the solver :func:`lavahazard.simulate`
builds), stops at ``frames`` evenly spaced times, and draws each with
:func:`lavahazard.render.hazard_map`: the SPH particles rasterised into a thickness texture
finer than the DEM (the seed paper's "render to texture"), or coloured from glowing to
crusted when the scenario has the ``cooling`` effect. The simulated clock is written in the
top-left corner. Frames go to a file with imageio: GIF through Pillow, MP4 (H.264) through
imageio-ffmpeg.

Choices this module makes for the film
--------------------------------------
Times
    Frame ``k`` (1 .. ``frames``) shows the lava at ``k * duration / frames``: the last frame
    is the end of the run; there is no empty frame at the onset.
Framing and colour
    One camera and one colour scale for the whole film, so that frames compare: the view is
    fitted to everywhere the lava went during the run (the terrain is cropped to that box,
    padded by 30 % on each side, at least 20 cells and 40 % of its length wide, and drawn
    whole), and the thickness scale runs from 0 to the largest particle thickness of any
    frame.
Terrain
    The ground as it was at each frame: with ``solidification`` the frozen lava is part of it.
Files
    Written through :func:`lavahazard.io.atomic_output` (a temporary file beside the
    output, then renamed into place), so a reader never sees half a film.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ._optional import install_hint
from .errors import LavaHazardWarning, MissingDependencyError, OutputError
from .progress import progress_meter
from .render import RenderError, hazard_map

__all__ = ["FORMATS", "animate", "check_film_path", "eruption_frames", "write_film"]

#: Film suffixes (lower case) -> what writes them.
FORMATS = {".gif": "Pillow", ".mp4": "imageio-ffmpeg"}

_PAD = 0.30  # fraction of the lava's extent added around it
_MIN_CELLS = 20  # the cropped terrain is at least this many cells a side (where the DEM allows)


def check_film_path(path) -> Path:
    """Check a film output path (suffix, writer, folder) before anything runs.

    Parameters
    ----------
    path : str or os.PathLike
        ``.gif`` or ``.mp4`` file.

    Returns
    -------
    pathlib.Path
        The absolute output path.

    Raises
    ------
    OutputError
        If the suffix is neither ``.gif`` nor ``.mp4``, if ``.mp4`` is asked for without
        imageio-ffmpeg installed (the message suggests ``.gif``), or if the file cannot be
        written there.
    """
    from .io import check_output_path

    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise OutputError(
            f"cannot write a film to {str(path)!r}: the file name must end in .gif or .mp4"
        )
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise MissingDependencyError(
                f"writing {str(path)!r} needs imageio-ffmpeg for MP4, which is not installed: "
                f"{install_hint('video')}; or write a GIF instead: -o "
                f"{Path(path).with_suffix('.gif').name}"
            ) from None
    return check_output_path(path)


def eruption_frames(scenario, *, frames=40, window_size=(960, 720), progress=False):
    """Run a scenario and draw the lava at ``frames`` evenly spaced times.

    Parameters
    ----------
    scenario : lavahazard.Scenario
        A validated scenario; ``[run] duration`` sets the span of the film.
    frames : int, optional
        Number of frames, >= 1.
    window_size : tuple of int, optional
        ``(width, height)`` of each frame in pixels.
    progress : bool, optional
        Show a progress bar (simulation, then drawing).

    Returns
    -------
    images : list of ndarray of uint8, shape (height, width, 3)
        The frames, clock drawn in.
    times : ndarray of float, shape (frames,)
        Simulated time of each frame (s after onset).

    Raises
    ------
    lavahazard.render.RenderError
        If ``frames`` or ``window_size`` is out of range.
    """
    from .component import LavaFlowSPH

    n = _check_frames(frames)
    width, height = _check_window(window_size)
    duration = float(scenario.run.duration)
    times = duration * np.arange(1, n + 1) / n

    comp = LavaFlowSPH.from_scenario(scenario)
    solidifies = "solidification" in comp.effects
    cooling = "cooling" in comp.effects
    bar = _bar(progress, 2 * n, scenario.run.name)
    states = []
    try:
        for t in times:
            comp.run_one_step(t - comp.current_time)
            p = comp.particles
            elevation = comp.grid.at_node["topographic__elevation"].copy() if solidifies else None
            states.append((p, elevation))
            if bar is not None:
                bar.update(1)
        full = comp.to_dataset(crs=scenario.terrain.crs)
        box = _lava_box(states, full)
        crop = {} if box is None else {"x": slice(box[0], box[1]), "y": slice(box[2], box[3])}
        ds = full.sel(crop)
        h_max = max((float(p["thickness"].max()) for p, _ in states if p["x"].size), default=0.0)
        clim = None if cooling else (0.0, _nice_ceil(h_max) if h_max > 0 else 1.0)
        what = "temperature" if cooling else "thickness"
        title = f"{scenario.run.name}: lava {what}"
        nodata = ~np.isfinite(full["topographic__elevation"].values)
        images = []
        for (particles, elevation), t in zip(states, times, strict=True):
            frame_ds = ds
            if elevation is not None:  # the ground of that moment, frozen lava included
                z = np.where(nodata, np.nan, elevation.reshape(nodata.shape))
                frame_ds = full.copy()
                frame_ds["topographic__elevation"] = full["topographic__elevation"].copy(data=z)
                frame_ds = frame_ds.sel(crop)
            particles = {k: v for k, v in particles.items() if k != "thickness"}
            with warnings.catch_warnings():
                # an empty frame (a vent not yet erupting) is the terrain alone, as meant
                warnings.filterwarnings("ignore", "nothing to drape", LavaHazardWarning)
                image = hazard_map(
                    frame_ds, particles=particles, clim=clim, title=title,
                    window_size=(width, height), frame="all",
                )  # fmt: skip
            images.append(_stamp_clock(image, _clock_text(t, duration)))
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return images, times


def write_film(images, path, *, fps=10.0) -> Path:
    """Write frames to a GIF or MP4 file, atomically.

    Parameters
    ----------
    images : sequence of ndarray of uint8, shape (height, width, 3)
        The frames, all of one size.
    path : str or os.PathLike
        ``.gif`` (Pillow, looping) or ``.mp4`` (H.264 by imageio-ffmpeg; an odd width or
        height is padded by one pixel, as the codec needs even sizes).
    fps : float, optional
        Frames per second, > 0.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    OutputError
        If the path is not a ``.gif``/``.mp4`` file that can be written, or MP4 is asked
        for without imageio-ffmpeg.
    RenderError
        If there is no frame, the frames differ in size, or ``fps`` is not positive.
    """
    import imageio.v2 as iio
    import imageio.v3 as iio3

    from .io import atomic_output

    out = check_film_path(path)
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise RenderError(f"fps must be a number > 0, got {fps!r}")
    frames = [np.ascontiguousarray(im, dtype=np.uint8) for im in images]
    if not frames:
        raise RenderError("no frame to write")
    if len({f.shape for f in frames}) != 1:
        raise RenderError(f"the frames differ in size: {sorted({f.shape for f in frames})}")
    suffix = out.suffix.lower()
    with atomic_output(out, what="film", suffix=suffix) as tmp:
        if suffix == ".gif":
            iio3.imwrite(tmp, np.stack(frames), plugin="pillow", duration=1000.0 / fps, loop=0)
        else:
            h, w = frames[0].shape[:2]
            pad = ((0, h % 2), (0, w % 2), (0, 0))
            with iio.get_writer(
                tmp, format="FFMPEG", fps=fps, codec="libx264", quality=8,
                pixelformat="yuv420p", macro_block_size=1,
            ) as writer:  # fmt: skip
                for f in frames:
                    writer.append_data(np.pad(f, pad, mode="edge") if any(pad[0] + pad[1]) else f)
    return out


def animate(scenario, path, *, frames=40, fps=10.0, window_size=(960, 720), progress=False):
    """Film a scenario's eruption as it advances and write it as GIF or MP4.

    Parameters
    ----------
    scenario : lavahazard.Scenario
        A validated scenario.
    path : str or os.PathLike
        Output ``.gif`` or ``.mp4`` file; checked before the run starts.
    frames : int, optional
        Number of frames, evenly spaced over ``[run] duration``.
    fps : float, optional
        Frames per second of the film.
    window_size : tuple of int, optional
        ``(width, height)`` of the frames in pixels.
    progress : bool, optional
        Show a progress bar.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    OutputError
        If the file cannot be written (wrong suffix, no MP4 writer, unwritable folder).
    lavahazard.render.RenderError
        If ``frames``, ``fps`` or ``window_size`` is out of range.

    Examples
    --------
    >>> import lavahazard
    >>> from lavahazard.animate import animate
    >>> sc = lavahazard.Scenario.default().with_overrides(["run.duration=600"])
    >>> animate(sc, "eruption.gif", frames=10)  # doctest: +SKIP
    """
    out = check_film_path(path)
    fps = float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise RenderError(f"fps must be a number > 0, got {fps!r}")
    images, _ = eruption_frames(scenario, frames=frames, window_size=window_size, progress=progress)
    return write_film(images, out, fps=fps)


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


def _check_frames(frames) -> int:
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or frames < 1:
        raise RenderError(f"frames must be an integer >= 1, got {frames!r}")
    return int(frames)


def _check_window(window_size):
    try:
        width, height = (int(v) for v in window_size)
    except (TypeError, ValueError):
        raise RenderError(f"window_size must be (width, height), got {window_size!r}") from None
    if width < 16 or height < 16:
        raise RenderError(f"window_size must be at least 16 x 16 pixels, got {window_size!r}")
    return width, height


def _bar(progress, total, name):
    return progress_meter(progress, total=total, desc=f"{name} (run, then draw)", unit="frame")


def _lava_box(states, ds):
    """Return the box ``(x0, x1, y0, y1)`` (m) around all the lava of the film, padded, or None."""
    xs, ys = [], []
    for p, _ in states:
        if p["x"].size:
            reach = float(p["smoothing_length"].max())
            xs += [float(p["x"].min()) - reach, float(p["x"].max()) + reach]
            ys += [float(p["y"].min()) - reach, float(p["y"].max()) + reach]
    x, y = ds["x"].values, ds["y"].values
    for v in ("vent_x", "vent_y"):
        if v in ds and ds[v].size:
            (xs if v == "vent_x" else ys).extend(ds[v].values.tolist())
    if not xs:
        return None
    dx = float(x[1] - x[0])
    ext_x, ext_y = max(xs) - min(xs), max(ys) - min(ys)
    least = max(_MIN_CELLS * dx, 0.4 * max(ext_x, ext_y))  # no sliver for a narrow flow
    half_x = max(ext_x, least) * (0.5 + _PAD)
    half_y = max(ext_y, least) * (0.5 + _PAD)
    cx, cy = 0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys))
    x0, x1 = max(cx - half_x, x[0]), min(cx + half_x, x[-1])
    y0, y1 = max(cy - half_y, y[0]), min(cy + half_y, y[-1])
    return x0, x1, y0, y1


def _nice_ceil(value: float) -> float:
    """Round up to two significant digits (5.99 -> 6.0), for the scalar bar."""
    step = 10.0 ** (math.floor(math.log10(value)) - 1)
    return math.ceil(value / step - 1e-9) * step


def _clock_text(t: float, duration: float) -> str:
    """``t = 12.5 s`` for short runs, ``t = 1:02:03`` (h:mm:ss) from two minutes on."""
    if duration < 120.0:
        return f"t = {t:.1f} s"
    s = int(round(t))
    return f"t = {s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"


def _stamp_clock(image: np.ndarray, text: str) -> np.ndarray:
    """Write ``text`` in the top-left corner of an RGB image, on a pale box."""
    from PIL import Image, ImageDraw, ImageFont

    img = Image.fromarray(image)
    height = image.shape[0]
    size = max(10, round(height * 0.04))
    font = ImageFont.load_default(size=size)
    draw = ImageDraw.Draw(img, "RGBA")
    margin = max(4, size // 2)
    left, top, right, bottom = draw.textbbox((margin, margin), text, font=font)
    pad = max(2, size // 4)
    draw.rectangle((left - pad, top - pad, right + pad, bottom + pad), fill=(255, 255, 255, 190))
    draw.text((margin, margin), text, fill=(20, 20, 20, 255), font=font)
    return np.asarray(img.convert("RGB"))
