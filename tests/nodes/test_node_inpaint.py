"""inpaint: holes filled from a clean plate exactly, or by OpenCV inpainting; the rest untouched."""

import numpy as np

from vfxmodal.graph.kinds import Clip, Image
from vfxmodal.testing import NodeHarness


def test_clean_plate_fills_exactly_the_holes(staged):
    clean = Clip(str(staged / "plate.####.png"), 60, 0, "linear")
    holes = np.zeros((270, 480), np.float32)
    holes[100:120, 200:260] = 1
    rgba = np.zeros((270, 480, 4), np.float32)
    rgba[..., 3] = 1
    h = NodeHarness(
        "inpaint", inputs={"image": Image(rgba, {"holes.A": holes}), "clean": clean}, params={"method": "clean"}
    )
    out = h.evaluate(1004)
    ref = clean.rgba(1004)
    assert np.array_equal(out.rgba[100:120, 200:260], ref[100:120, 200:260])
    assert (out.rgba[holes == 0][:, :3] == 0).all() and "holes.A" in out.layers


def test_telea_fills_a_hole_in_a_flat_field():
    rgba = np.full((40, 50, 4), 0.5, np.float32)
    holes = np.zeros((40, 50), np.float32)
    holes[15:25, 20:30] = 1
    rgba[holes > 0] = 0
    out = NodeHarness("inpaint", inputs={"image": Image(rgba, {"holes.A": holes})}).evaluate()
    assert np.abs(out.rgba[15:25, 20:30, :3] - 0.5).max() < 0.01  # 8-bit inpainting: 1/255


def test_clean_without_its_input_is_refused():
    img = Image(np.zeros((4, 4, 4), np.float32), {"holes.A": np.zeros((4, 4), np.float32)})
    assert NodeHarness("inpaint", inputs={"image": img}, params={"method": "clean"}).problems() == [
        "node.method: method clean needs the clean input connected"
    ]
