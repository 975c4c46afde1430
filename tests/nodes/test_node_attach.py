"""attach: an element composited with its anchor on the displaced path."""

import cv2
import numpy as np

from vfxmodal.io.modefile import Mode, ModeSet
from vfxmodal.testing import NodeHarness
from vfxmodal.values import Image, Trajectory


def test_the_anchor_lands_on_the_displaced_point(tmp_path):
    dot = np.zeros((9, 9, 4), np.uint8)
    dot[4, 4] = 255  # one opaque white pixel at the anchor
    cv2.imwrite(str(tmp_path / "dot.png"), dot)
    shape = np.zeros((60, 80, 2), np.complex64)
    shape[:, :, 1] = 1.0  # 1 px down per unit coordinate
    modes = ModeSet([Mode(2.0, 0.0, shape)], fps=60)
    state = Trajectory([1001], np.array([[[3.0, 0.0]]]), np.array([4 * np.pi]))  # q = 3: 3 px down
    bg = Image(np.zeros((60, 80, 4), np.float32))
    h = NodeHarness(
        "attach",
        inputs={"image": bg, "modes": modes, "state": state},
        params={"element": "dot.png", "point": [30, 20], "anchor": [4, 4]},
        frames=(1001, 1001),
        folder=tmp_path,
    )
    a = h.evaluate().rgba[:, :, 3]
    assert a[23, 30] == 1.0 and a.sum() == 1.0  # exactly at (30, 20 + 3)


def test_an_element_that_does_not_exist_or_no_path(tmp_path):
    img = Image(np.zeros((4, 4, 4), np.float32))
    modes = ModeSet([Mode(2.0, 0.0, np.zeros((4, 4, 2), np.complex64))], fps=60)
    state = Trajectory([1001], np.zeros((1, 1, 2)), np.array([1.0]))
    (tmp_path / "e.png").write_bytes(b"not a png")
    h = NodeHarness(
        "attach", inputs={"image": img, "modes": modes, "state": state}, params={"element": "e.png"}, folder=tmp_path
    )
    assert h.problems() == [
        "node.point: give a path (point) or connect a track",
        f"node.element: {tmp_path}/e.png: cannot read this image (an RGBA PNG)",
    ]
