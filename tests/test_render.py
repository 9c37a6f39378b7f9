"""Tests of lavahazard.render: off-screen hazard maps and the particle texture."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
import xarray as xr

from lavahazard import render
from lavahazard.errors import LavaHazardError, LavaHazardWarning, OutputError, TerrainError
from lavahazard.fields import variable_attrs
from lavahazard.render import RenderError, hazard_map, lava_colors, thickness_texture

WINDOW = (400, 300)  # (width, height)
SCENE = slice(0, 240)  # image rows above the scalar bar and its title
N, DX = 121, 10.0
CENTRE = (N - 1) * DX / 2


def _blob(xx, yy, cx, cy, *, peak=5.0, sx=50.0, sy=70.0):
    h = peak * np.exp(-(((xx - cx) / sx) ** 2 + ((yy - cy) / sy) ** 2))
    return np.where(h > 0.1, h, 0.0)


def make_result(lava_at=(CENTRE + 250.0, CENTRE - 150.0), *, sea=True) -> xr.Dataset:
    """A cone terrain (NaN 'sea' at its foot) with a Gaussian lava blob, as simulate() returns."""
    x = np.arange(N) * DX
    y = np.arange(N) * DX
    xx, yy = np.meshgrid(x, y)
    r = np.hypot(xx - CENTRE, yy - CENTRE)
    z = 600.0 - 0.5 * r + 10.0 * np.sin(6 * np.arctan2(yy - CENTRE, xx - CENTRE))
    if sea:
        z[z < 200.0] = np.nan
    h = _blob(xx, yy, *lava_at)
    h[~np.isfinite(z)] = np.nan
    vent = (lava_at[0], lava_at[1] + 100.0)
    t_arr = np.where(h > 0, np.hypot(xx - vent[0], yy - vent[1]) * 4.0, np.nan)
    ds = xr.Dataset(coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})})
    ds["topographic__elevation"] = (("y", "x"), z, variable_attrs("topographic__elevation"))
    ds["max_lava_thickness"] = (("y", "x"), h, variable_attrs("max_lava_thickness"))
    ds["lava_thickness"] = (("y", "x"), 0.5 * h, variable_attrs("lava_thickness"))
    ds["arrival_time"] = (("y", "x"), t_arr, variable_attrs("arrival_time"))
    ds["vent_x"] = ("vent", [vent[0]])
    ds["vent_y"] = ("vent", [vent[1]])
    return ds


def _changed(a: np.ndarray, b: np.ndarray, tol: int = 40) -> np.ndarray:
    """Scene pixels (above the scalar bar) where two images differ clearly."""
    return np.abs(a[SCENE].astype(int) - b[SCENE].astype(int)).sum(axis=2) > tol


def _saturated(img: np.ndarray) -> np.ndarray:
    """Strongly coloured scene pixels (lava), as opposed to grey terrain and pale sky."""
    img = img[SCENE].astype(int)
    return (img.max(axis=2) - img.min(axis=2)) > 90


@pytest.fixture(scope="module")
def ds():
    return make_result()


@pytest.fixture(scope="module")
def bare_all(ds):
    """The same terrain with no lava at all, framed whole."""
    empty = ds.copy()
    empty["max_lava_thickness"] = xr.zeros_like(ds["max_lava_thickness"])
    with pytest.warns(LavaHazardWarning, match="zero everywhere"):
        return hazard_map(empty, window_size=WINDOW, frame="all", show_vents=False)


# ------------------------------------------------------------------------------------------
# hazard_map
# ------------------------------------------------------------------------------------------


def test_image_shape_and_png_round_trip(ds, tmp_path):
    path = tmp_path / "map.png"
    img = hazard_map(ds, window_size=WINDOW, path=path)
    assert img.shape == (300, 400, 3)
    assert img.dtype == np.uint8
    assert path.is_file()
    back = mpimg.imread(path)
    assert back.shape[:2] == (300, 400)
    np.testing.assert_array_equal(np.round(back[..., :3] * 255).astype(np.uint8), img)
    # Atomic write: no temporary file is left next to the image.
    assert [p.name for p in tmp_path.iterdir()] == ["map.png"]


def test_lava_is_drawn_only_where_it_is(ds, bare_all):
    img = hazard_map(ds, window_size=WINDOW, frame="all", show_vents=False)
    changed = _changed(img, bare_all)
    # The lava shows...
    assert changed.mean() > 0.005
    # ...but the drape is transparent away from it: most of the terrain is untouched.
    assert changed.mean() < 0.2
    assert not changed[:30, :30].any() and not changed[-30:, -30:].any()


def test_lava_lands_on_the_correct_side(bare_all):
    """The camera looks from the south-south-east: east is on the right of the picture."""
    cols = {}
    for side, dx in (("east", 350.0), ("west", -350.0)):
        img = hazard_map(
            make_result(lava_at=(CENTRE + dx, CENTRE - 100.0)),
            window_size=WINDOW,
            frame="all",
            show_vents=False,
        )
        _, c = np.nonzero(_changed(img, bare_all))
        cols[side] = c.mean()
    assert cols["east"] > WINDOW[0] / 2 > cols["west"]


def test_frame_lava_zooms_on_the_flow(ds):
    framed = hazard_map(ds, window_size=WINDOW, show_vents=False)
    whole = hazard_map(ds, window_size=WINDOW, frame="all", show_vents=False)
    assert _saturated(framed).sum() > 2 * _saturated(whole).sum() > 0


def test_all_zero_renders_the_terrain_with_a_warning(ds, bare_all):
    assert bare_all.shape == (300, 400, 3)
    # The terrain is drawn: plenty of pixels are neither sky nor lava.
    assert (bare_all.std(axis=2) < 20).mean() > 0.2
    assert not _saturated(bare_all).any()


def test_vents_are_red_spheres(ds):
    with_vents = hazard_map(ds, "arrival_time", window_size=WINDOW)
    without = hazard_map(ds, "arrival_time", window_size=WINDOW, show_vents=False)
    diff = _changed(with_vents, without)
    assert diff.sum() > 10
    red = with_vents[SCENE][diff].astype(int)
    assert np.median(red[:, 0] - red[:, 1]) > 60


def test_time_selects_the_nearest_snapshot():
    east = make_result(lava_at=(CENTRE + 300.0, CENTRE - 100.0))
    west = make_result(lava_at=(CENTRE - 300.0, CENTRE - 100.0))
    snaps = np.stack([west["max_lava_thickness"], east["max_lava_thickness"]])
    ds = east.copy()
    ds["lava_thickness_snapshots"] = (
        ("time", "y", "x"),
        snaps,
        variable_attrs("lava_thickness_snapshots"),
    )
    ds = ds.assign_coords(time=("time", [100.0, 200.0], {"units": "s"}))
    kw = dict(window_size=WINDOW, frame="all", clim=(0.0, 5.0), title="t", show_vents=False)
    # The scenes (not the scalar-bar titles, which name the variables) are the same.
    near_200 = hazard_map(ds, "lava_thickness_snapshots", time=180.0, **kw)[SCENE]
    assert np.array_equal(near_200, hazard_map(ds, "max_lava_thickness", **kw)[SCENE])
    last = hazard_map(ds, "lava_thickness_snapshots", **kw)[SCENE]
    assert np.array_equal(last, near_200)
    near_100 = hazard_map(ds, "lava_thickness_snapshots", time=120.0, **kw)[SCENE]
    assert np.array_equal(near_100, hazard_map(west, "max_lava_thickness", **kw)[SCENE])
    assert not np.array_equal(near_100, near_200)
    with pytest.raises(RenderError, match="no 'time' dimension"):
        hazard_map(ds, "max_lava_thickness", time=100.0, **kw)


def test_projected_coordinates_render_the_same_scene(ds):
    """UTM-sized coordinates (~1e6 m) and high elevations must not blur or shift the picture."""
    far = ds.assign_coords(x=ds["x"] + 500_000.0, y=ds["y"] + 7_600_000.0)
    far["vent_x"] = ds["vent_x"] + 500_000.0
    far["vent_y"] = ds["vent_y"] + 7_600_000.0
    far["topographic__elevation"] = far["topographic__elevation"] + 2000.0
    kw = dict(window_size=WINDOW, title="t")
    near_img = hazard_map(ds, **kw)
    far_img = hazard_map(far, **kw)
    assert _changed(near_img, far_img).mean() < 0.002


def test_nan_only_variable_is_a_clear_error(ds):
    bad = ds.copy()
    bad["arrival_time"] = xr.full_like(ds["arrival_time"], np.nan)
    with pytest.raises(RenderError, match=r"'arrival_time' has no finite value") as info:
        hazard_map(bad, "arrival_time", window_size=WINDOW)
    assert isinstance(info.value, LavaHazardError) and isinstance(info.value, ValueError)


def test_unknown_variable_lists_the_available_ones(ds):
    with pytest.raises(RenderError, match="no variable 'max_thickness'") as info:
        hazard_map(ds, "max_thickness", window_size=WINDOW)
    for name in ("arrival_time", "lava_thickness", "max_lava_thickness"):
        assert repr(name) in str(info.value)
    assert "vent_x" not in str(info.value)  # not drawable


def test_missing_terrain_is_a_terrain_error(ds):
    with pytest.raises(TerrainError, match="topographic__elevation"):
        hazard_map(ds.drop_vars("topographic__elevation"), window_size=WINDOW)


def test_bad_arguments_are_named(ds, tmp_path):
    with pytest.raises(RenderError, match="frame"):
        hazard_map(ds, frame="dem", window_size=WINDOW)
    with pytest.raises(RenderError, match="vertical_exaggeration"):
        hazard_map(ds, vertical_exaggeration=0, window_size=WINDOW)
    with pytest.raises(OutputError, match="missing"):
        hazard_map(ds, path=tmp_path / "nowhere" / "map.png", window_size=WINDOW)


def test_default_colormaps_follow_the_units():
    assert render._default_cmap("m") == "inferno"
    assert render._default_cmap("K") == "inferno"
    assert render._default_cmap("1") == "viridis"
    assert render._default_cmap("s") == "plasma_r"


# ------------------------------------------------------------------------------------------
# thickness_texture and lava_colors
# ------------------------------------------------------------------------------------------


def _reference_texture(x, y, v, sl, x_range, y_range, shape):
    """Slow, obvious sum over all particles and all pixels."""
    n_rows, n_cols = shape
    px = x_range[0] + (np.arange(n_cols) + 0.5) * (x_range[1] - x_range[0]) / n_cols
    py = y_range[0] + (np.arange(n_rows) + 0.5) * (y_range[1] - y_range[0]) / n_rows
    out = np.zeros(shape)
    for xj, yj, vj, lj in zip(x, y, v, sl, strict=True):
        r2 = (px[None, :] - xj) ** 2 + (py[:, None] - yj) ** 2
        out += vj * np.where(r2 < lj**2, 4 / (np.pi * lj**8) * (lj**2 - r2) ** 3, 0.0)
    return out


def test_texture_one_particle_at_its_centre():
    # Pixel (row 5, col 4) of a 10 x 10 image over [0, 10] m has its centre at (4.5, 5.5).
    vol, sl = 3.0, 2.5
    h = thickness_texture([4.5], [5.5], [vol], sl, x_range=(0, 10), y_range=(0, 10), resolution=10)
    assert h.shape == (10, 10)
    assert h[5, 4] == pytest.approx(vol * 4 / (np.pi * sl**2), rel=1e-12)
    assert np.unravel_index(h.argmax(), h.shape) == (5, 4)  # row = y, col = x
    assert h[5, 4 + 3] == 0.0  # beyond the support


def test_texture_holds_the_particle_volume():
    rng = np.random.default_rng(3)
    n = 500
    x, y = rng.uniform(200, 800, n), rng.uniform(300, 600, n)
    vol = rng.uniform(1, 10, n)
    sl = rng.uniform(15, 40, n)
    h = thickness_texture(x, y, vol, sl, x_range=(0, 1000), y_range=(0, 900), resolution=(450, 500))
    pixel_area = (1000 / 500) * (900 / 450)
    assert h.sum() * pixel_area == pytest.approx(vol.sum(), rel=0.01)


def test_texture_matches_the_reference_in_small_chunks(monkeypatch):
    rng = np.random.default_rng(7)
    n = 60
    x, y = rng.uniform(-5, 45, n), rng.uniform(-5, 25, n)  # some beyond the edges
    vol, sl = rng.uniform(0, 2, n), rng.uniform(0.5, 6, n)
    args = dict(x_range=(0.0, 40.0), y_range=(0.0, 20.0), resolution=(30, 50))
    expected = _reference_texture(x, y, vol, sl, (0.0, 40.0), (0.0, 20.0), (30, 50))
    np.testing.assert_allclose(thickness_texture(x, y, vol, sl, **args), expected, atol=1e-12)
    monkeypatch.setattr(render, "_CHUNK_ELEMENTS", 500)  # many chunks, one particle each at least
    np.testing.assert_allclose(thickness_texture(x, y, vol, sl, **args), expected, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(volume=[-1.0]), "volume"),
        (dict(smoothing_length=0.0), "smoothing_length"),
        (dict(x_particles=[np.nan]), "non-finite"),
        (dict(y_particles=[1.0, 2.0]), "one length"),
        (dict(resolution=0), "resolution"),
        (dict(x_range=(5, 5)), "x_range"),
    ],
)
def test_texture_rejects_bad_input(kwargs, match):
    args = dict(
        x_particles=[1.0],
        y_particles=[1.0],
        volume=[1.0],
        smoothing_length=1.0,
        x_range=(0, 10),
        y_range=(0, 10),
        resolution=8,
    )
    args.update(kwargs)
    with pytest.raises(RenderError, match=match):
        thickness_texture(**args)


def test_lava_colors_glow_to_crust():
    h = np.array([1.0, 1.0, 1.0, 0.0, np.nan, 1.0])
    t = np.array([1400.0, 1150.0, 900.0, 1400.0, 1400.0, np.nan])
    rgba = lava_colors(h, t)
    assert rgba.shape == (6, 4)
    hot, mid, crust = rgba[0], rgba[1], rgba[2]
    assert hot[0] > 0.9 and hot[1] > 0.8 and hot[2] < hot[1]  # yellow-white
    assert mid[0] > 2 * mid[1] and mid[0] > 2 * mid[2]  # red
    assert crust[:3].max() < 0.3  # dark crust
    assert hot[:3].sum() > mid[:3].sum() > crust[:3].sum()
    np.testing.assert_array_equal(rgba[3:, 3], 0.0)  # no lava, NaN lava, NaN temperature
    assert (rgba[:3, 3] == 1.0).all()
    # Outside the ramp's range the ends are kept.
    np.testing.assert_allclose(lava_colors([1.0], [2000.0])[0], hot)


def test_lava_colors_by_thickness_use_the_colormap():
    import matplotlib as mpl

    h = np.array([[0.0, 1.0], [2.0, 4.0]])
    rgba = lava_colors(h, fade=0.0)
    np.testing.assert_allclose(rgba[..., :3], mpl.colormaps["inferno"](h / 4.0)[..., :3])
    assert rgba[0, 0, 3] == 0.0 and (rgba.reshape(-1, 4)[1:, 3] == 1.0).all()
    # The default fade makes the thinnest lava translucent.
    assert 0.0 < lava_colors([[0.1, 4.0]])[0, 0, 3] < 1.0


def test_hazard_map_drapes_particles(bare_all):
    rng = np.random.default_rng(5)
    n = 800
    x = CENTRE + 350.0 + rng.normal(0, 40, n)
    y = CENTRE - 100.0 + rng.normal(0, 60, n)
    particles = dict(x=x, y=y, volume=np.full(n, 2.0), smoothing_length=np.full(n, 25.0))
    img = hazard_map(
        make_result(), particles=particles, window_size=WINDOW, frame="all", show_vents=False
    )
    changed = _changed(img, bare_all)
    assert 0.002 < changed.mean() < 0.2
    assert np.nonzero(changed)[1].mean() > WINDOW[0] / 2  # east: on the right
    hot = hazard_map(
        make_result(),
        particles=dict(particles, temperature=np.full(n, 1400.0)),
        window_size=WINDOW,
        show_vents=False,
    )
    glowing = hot[SCENE][_saturated(hot)].astype(int)
    assert len(glowing) > 100
    assert np.median(glowing[:, 0]) > 200 and np.median(glowing[:, 1]) > 150  # yellow
    with pytest.raises(RenderError, match="smoothing_length"):
        hazard_map(make_result(), particles=dict(x=x, y=y, volume=x), window_size=WINDOW)


def test_missing_opengl_library_is_an_error_naming_the_packages(ds, monkeypatch, tmp_path):
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        pytest.skip("the check runs on Linux, where VTK opens the system OpenGL libraries")
    real = ctypes.CDLL

    def without_egl(name, *args, **kwargs):
        if name == "libEGL.so.1":
            raise OSError(f"{name}: cannot open shared object file")
        return real(name, *args, **kwargs)

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    monkeypatch.setattr(ctypes, "CDLL", without_egl)
    with pytest.raises(
        RenderError, match=r"libEGL\.so\.1.*apt-get install libegl1 libgl1 libgl1-mesa-dri"
    ):
        hazard_map(ds, path=tmp_path / "map.png", window_size=WINDOW)
    assert not (tmp_path / "map.png").exists()
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")
    monkeypatch.setattr(ctypes, "CDLL", lambda name, *a, **k: (_ for _ in ()).throw(OSError(name)))
    with pytest.raises(RenderError, match=r"libOSMesa\.so\.8.*libosmesa6"):
        render.check_gl_libraries("vtkOSOpenGLRenderWindow")
