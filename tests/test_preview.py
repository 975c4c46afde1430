"""vfxmodal preview: a review movie of a rendered shot (frame numbers, force arrows) and a motion plot."""

import cv2
import imageio.v3 as iio
import numpy as np
import pytest
from staging import GOOD

from vfxmodal.app import cli
from vfxmodal.app.preview import read_display


def _red(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 170) & (g < 110) & (b < 110)


def test_a_rendered_shot_becomes_a_movie_with_its_force_arrows(staged, capsys):
    shot = staged / "t.yaml"
    shot.write_text(GOOD.replace("point: [10, 10]", "point: [240, 135]"))
    args = [str(shot), "--cache", str(staged / "c")]
    assert cli.main(["-q", "preview", *args, "-o", str(staged / "r.mp4")]) == 2  # not rendered yet
    assert "frames 1001-1010 are not rendered yet; run vfxmodal render first" in capsys.readouterr().err
    # part of the shot rendered (the README renders 1001-1024 of a longer shot): the preview is of it
    assert cli.main(["-q", "render", *args, "--frames", "1001-1004"]) == 0
    assert cli.main(["preview", *args, "-o", str(staged / "part.mp4"), "--plot", str(staged / "part.png")]) == 0
    assert "previewing the rendered frames 1001-1004 (1005-1010 not rendered" in capsys.readouterr().err
    assert iio.imread(staged / "part.mp4", plugin="pyav").shape[0] == 4 and (staged / "part.png").exists()
    assert cli.main(["-q", "preview", *args, "-o", str(staged / "r.mp4"), "--frames", "1003-1008"]) == 2
    assert "frames 1005-1008 are not rendered yet" in capsys.readouterr().err
    assert cli.main(["-q", "render", *args]) == 0
    assert cli.main(["-q", "preview", *args, "-o", str(staged / "r.mp4"), "--plot", str(staged / "m.png")]) == 0
    movie = iio.imread(staged / "r.mp4", plugin="pyav")
    assert movie.shape == (10, 270, 480, 3)
    assert iio.immeta(staged / "r.mp4", plugin="pyav")["fps"] == pytest.approx(24)
    # the impulse at 1002 shows an arrow from (240, 135) downwards for 6 frames, then none
    near = (slice(130, 185), slice(225, 255))
    assert _red(movie[1][near]).sum() > 40 and _red(movie[6][near]).sum() > 40
    # no arrow: only the noise plate's own red (measured 0-5: the live plate's frames differ)
    assert _red(movie[0][near]).sum() <= 10 and _red(movie[8][near]).sum() <= 10
    # the picture is the render (compared blurred: the staged plate is per-pixel noise, which H.264
    # at its default quality smooths away): mean 8-bit error measured 1.4-1.9
    still = read_display(str(staged / "out" / "t.1010.exr"))
    blurred = [cv2.GaussianBlur(a[40:, 300:].astype(np.float32), (0, 0), 3) for a in (movie[9], still)]
    assert np.abs(blurred[0] - blurred[1]).mean() < 3
    assert (staged / "m.png").stat().st_size > 10_000


def test_an_exr_sequence_plays_at_its_header_rate(staged):
    shot = staged / "t.yaml"
    shot.write_text(GOOD)
    assert cli.main(["-q", "render", str(shot), "--cache", str(staged / "c")]) == 0
    out = staged / "seq.mp4"
    assert cli.main(["-q", "preview", str(staged / "out" / "t.####.exr"), "-o", str(out)]) == 0
    assert iio.improps(out, plugin="pyav").shape[0] == 10
    assert iio.immeta(out, plugin="pyav")["fps"] == pytest.approx(24)
