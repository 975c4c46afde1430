"""track: Lucas–Kanade through the plate, or a CSV / Nuke file converted once."""

import cv2
import numpy as np

from vfxmodal.graph.kinds import Clip, Track
from vfxmodal.math.synthetic import band_limited_texture
from vfxmodal.testing import NodeHarness


def test_lk_follows_a_known_shift(tmp_path):
    tex = band_limited_texture((120, 160), np.random.default_rng(3))
    for i, f in enumerate(range(1001, 1011)):
        m = np.float32([[1, 0, 0.3 * i], [0, 1, -0.2 * i]])
        img = cv2.warpAffine(tex, m, (160, 120), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT)
        cv2.imwrite(str(tmp_path / f"p.{f}.png"), np.clip(img * 255, 0, 255).astype(np.uint8))
    clip = Clip(str(tmp_path / "p.####.png"), 24, 0, "srgb")
    track = NodeHarness("track", inputs={"plate": clip}, params={"points": [[80, 60]]}).evaluate()
    assert isinstance(track, Track)
    moved = track.points[:, 0] - track.points[0, 0]
    want = np.stack([0.3 * np.arange(10), -0.2 * np.arange(10)], 1)
    assert np.abs(moved - want).max() < 0.1  # px; measured 0.069 on 8-bit frames


def test_a_nuke_style_csv_is_flipped_once(staged):
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "srgb")
    params = {"source": "csv", "path": "track.csv", "origin": "bottom-left"}
    track = NodeHarness("track", inputs={"plate": clip}, params=params, folder=staged).evaluate()
    # Nuke's pixel centres sit at .5 with y up; inside, centres are integers with y down
    assert np.allclose(track.points[:, 0, 1], 270 - 0.5 - 12)
    assert np.allclose(track.points[:, 0, 0], [10 + f % 3 - 0.5 for f in range(1001, 1011)])


def test_points_outside_the_plate_are_refused(staged):
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "srgb")
    problems = NodeHarness("track", inputs={"plate": clip}, params={"points": [[500, 10]]}).problems()
    assert problems == ["node.points: [500, 10] is outside the 480x270 plate"]
