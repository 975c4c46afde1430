"""frame: the plate at the shot frame (offset), or a held frame, with a matte's alpha."""

import cv2
import numpy as np

from vfxmodal.graph.kinds import Clip
from vfxmodal.testing import NodeHarness


def test_the_frame_follows_the_shot_through_the_offset(staged):
    clip = Clip(str(staged / "plate.####.png"), 60, 2, "linear")
    img = NodeHarness("frame", inputs={"plate": clip}, frames=(1003, 1012)).evaluate(1005)
    raw = cv2.imread(str(staged / "plate.1003.png"))[:, :, ::-1] / 255.0  # shot 1005 = plate 1003
    assert np.abs(img.rgba[:, :, :3] - raw).max() < 1e-6


def test_past_the_plate_the_frame_holds_its_ends_as_a_warp_does(staged):
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "linear")
    h = NodeHarness("frame", inputs={"plate": clip}, frames=(995, 1020))
    first, last = clip.rgba(1001), clip.rgba(1010)
    assert np.array_equal(h.evaluate(995).rgba, first) and np.array_equal(h.evaluate(1020).rgba, last)
    assert [clip.plate_frame(f) for f in (990, 1001, 1005, 1010, 1030)] == [1001, 1001, 1005, 1010, 1010]


def test_hold_and_matte(staged):
    m = np.zeros((270, 480), np.uint8)
    m[:, 240:] = 255
    cv2.imwrite(str(staged / "half.png"), m)
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "linear")
    h = NodeHarness(
        "frame", inputs={"plate": clip}, params={"hold_plate_frame": 1007, "matte": "half.png"}, folder=staged
    )
    a, b = h.evaluate(1001), h.evaluate(1009)
    assert np.array_equal(a.rgba, b.rgba)  # held
    assert (a.rgba[:, :240] == 0).all() and (a.rgba[:, 240:, 3] == 1).all()
    assert h.hash(1001) == h.hash(1009)  # a held frame is one value


def test_a_hold_outside_the_plate_is_refused(staged):
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "linear")
    problems = NodeHarness("frame", inputs={"plate": clip}, params={"hold_plate_frame": 2000}).problems()
    assert problems == ["node.hold_plate_frame: frame 2000 is outside the plate's frames 1001-1010"]
