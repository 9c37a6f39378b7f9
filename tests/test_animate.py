"""Tests of lavahazard.animate and ``lavahazard animate``: films of one eruption."""

from __future__ import annotations

import sys

import imageio.v2 as iio
import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import lavahazard as lh
from lavahazard.animate import animate, check_film_path, eruption_frames, write_film
from lavahazard.cli import EXIT_USER_ERROR, main
from lavahazard.errors import MissingDependencyError, OutputError
from lavahazard.render import RenderError

SIZE = (320, 240)  # (width, height)
SCENE = (slice(40, 200), slice(0, 320))  # below the title and clock, above the scalar bar
CLOCK = (slice(0, 30), slice(0, 110))

TINY_TOML = """
[run]
name = "tiny"
duration = 120.0

[terrain]
kind = "plane"
shape = [41, 81]
spacing = 5.0
slope_deg = 10.0
aspect_deg = 90.0

[lava]
viscosity = 1.0e4

[[vents]]
x = 40.0
y = 100.0
radius = 5.0
effusion_rate = 5.0

[numerics]
particle_spacing = 2.5
"""


@pytest.fixture(scope="module")
def tiny_toml(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    path.write_text(TINY_TOML)
    return path


@pytest.fixture(scope="module")
def tiny(tiny_toml):
    return lh.Scenario.from_toml(tiny_toml)


@pytest.fixture(scope="module")
def frames(tiny):
    return eruption_frames(tiny, frames=4, window_size=SIZE)


def _lava_pixels(img):
    """Strongly coloured pixels of the scene (the inferno drape), not grey terrain or sky."""
    scene = img[SCENE].astype(int)
    return (scene.max(axis=2) - scene.min(axis=2)) > 80


def test_frames_follow_the_eruption(frames, tiny):
    images, times = frames
    np.testing.assert_allclose(times, [30.0, 60.0, 90.0, 120.0])
    assert len(images) == 4
    for img in images:
        assert img.shape == (SIZE[1], SIZE[0], 3) and img.dtype == np.uint8
    lava = [_lava_pixels(img).sum() for img in images]
    assert lava[0] > 20  # the vent's lava is there in the first frame
    assert all(b > a for a, b in zip(lava, lava[1:], strict=False))  # and grows
    # the camera and the colour scale stay put: the picture away from the lava is the same
    calm = ~(_lava_pixels(images[0]) | _lava_pixels(images[-1]))
    diff = np.abs(images[0][SCENE].astype(int) - images[-1][SCENE].astype(int)).sum(axis=2)
    assert np.median(diff[calm]) == 0
    # the clock differs from frame to frame
    for a, b in zip(images, images[1:], strict=False):
        assert np.abs(a[CLOCK].astype(int) - b[CLOCK].astype(int)).sum() > 0


def test_hot_lava_glows(tiny):
    """With cooling, the particles are coloured by temperature: hot lava is orange-yellow."""
    hot = tiny.with_overrides(["physics.effects=['viscous', 'cooling']"])
    images, _ = eruption_frames(hot, frames=1, window_size=SIZE)
    scene = images[-1][SCENE].astype(int)
    r, b = scene[..., 0], scene[..., 2]
    assert np.count_nonzero((r > 200) & (r - b > 60)) > 400  # inferno thickness: ~200


def test_gif(frames, tmp_path):
    images, _ = frames
    out = write_film(images, tmp_path / "run.gif", fps=5)
    with Image.open(out) as gif:
        assert gif.n_frames == 4
        assert gif.size == SIZE
        assert gif.info["duration"] == 200  # ms per frame at 5 fps
    back = iio.mimread(out)
    assert len(back) == 4
    first, last = (np.asarray(f)[..., :3] for f in (back[0], back[-1]))
    assert _lava_pixels(last).sum() > _lava_pixels(first).sum()
    assert not list(tmp_path.glob(".*"))  # no temporary file left
    assert out.stat().st_mode & 0o044  # readable by others (umask permitting), not 0600


def test_mp4(frames, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    images, _ = frames
    odd = [img[:-1, :-1] for img in images]  # odd sizes are padded for H.264
    out = write_film(odd, tmp_path / "run.mp4", fps=4)
    with iio.get_reader(out, format="FFMPEG") as reader:
        assert reader.count_frames() == 4
        first = reader.get_data(0)
    assert first.shape == (SIZE[1], SIZE[0], 3)


def test_mp4_without_ffmpeg_suggests_gif(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails
    with pytest.raises(MissingDependencyError, match=r"imageio-ffmpeg.*'\.\[video\]'.*run\.gif"):
        check_film_path(tmp_path / "run.mp4")


def test_bad_arguments(tiny, tmp_path):
    with pytest.raises(OutputError, match=r"\.gif or \.mp4"):
        animate(tiny, tmp_path / "run.avi")
    with pytest.raises(RenderError, match="frames"):
        eruption_frames(tiny, frames=0)
    with pytest.raises(RenderError, match="fps"):
        animate(tiny, tmp_path / "run.gif", fps=0)
    with pytest.raises(RenderError, match="differ in size"):
        write_film([np.zeros((20, 20, 3)), np.zeros((20, 30, 3))], tmp_path / "x.gif")


def test_cli_animate(tiny_toml, tmp_path):
    out = tmp_path / "films" / "tiny.gif"
    result = CliRunner().invoke(
        main,
        [
            "animate", str(tiny_toml), "-o", str(out), "--frames", "3", "--fps", "3",
            "--size", "200x150", "--set", "run.duration=60",
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert str(out) in result.output
    with Image.open(out) as gif:
        assert gif.n_frames == 3 and gif.size == (200, 150)


def test_cli_animate_user_errors(tiny_toml, tmp_path, monkeypatch):
    runner = CliRunner()
    bad = runner.invoke(main, ["animate", str(tiny_toml), "-o", str(tmp_path / "x.avi")])
    assert bad.exit_code == EXIT_USER_ERROR and ".gif or .mp4" in bad.stderr
    bad = runner.invoke(main, ["animate", str(tiny_toml), "-o", "x.gif", "--size", "big"])
    assert bad.exit_code == EXIT_USER_ERROR and "WIDTHxHEIGHT" in bad.output
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    bad = runner.invoke(main, ["animate", str(tiny_toml), "-o", str(tmp_path / "x.mp4")])
    assert bad.exit_code == EXIT_USER_ERROR and "x.gif" in bad.stderr
    assert "Traceback" not in bad.output
