"""read: a plate as a clip; colour decoded to scene-linear; a bad plate is this node's error."""

import cv2
import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.graph.kinds import Clip
from vfxmodal.testing import NodeHarness


def test_a_png_sequence_reads_as_a_clip_in_scene_linear(staged):
    clip = NodeHarness("read", params={"path": "plate.####.png", "fps": 60}, folder=staged).evaluate()
    assert isinstance(clip, Clip)
    raw = cv2.imread(str(staged / "plate.1004.png"))[:, :, ::-1] / 255.0
    rgba = clip.rgba(1004)
    # sRGB 0.5 is 0.214 linear: compare against the IEC 61966-2-1 formula, to float32 rounding
    want = np.where(raw <= 0.04045, raw / 12.92, ((raw + 0.055) / 1.055) ** 2.4)
    assert np.abs(rgba[:, :, :3] - want).max() < 1e-5 and (rgba[:, :, 3] == 1).all()


def test_linear_leaves_the_values_alone(staged):
    clip = NodeHarness("read", params={"path": "plate.####.png", "fps": 60, "colorspace": "linear"}, folder=staged)
    raw = cv2.imread(str(staged / "plate.1001.png"))[:, :, ::-1] / 255.0
    assert np.abs(clip.evaluate().rgba(1001)[:, :, :3] - raw).max() < 1e-6


def test_a_missing_plate_and_a_bad_rate_are_reported_before_reading(staged):
    with pytest.raises(ParameterError, match="no files on disk match"):
        NodeHarness("read", params={"path": "nothing.####.png", "fps": 60}, folder=staged).evaluate()
    with pytest.raises(ParameterError, match="fps: expected > 0"):
        NodeHarness("read", params={"path": "plate.####.png", "fps": -24}, folder=staged)


def test_an_exr_plate_is_read_as_stored_without_a_round_trip(tmp_path):
    from vfxmodal.io.exr import write_exr

    values = np.array([0.18, -0.05, 2.5, 1.0], np.float32)
    for f in range(1001, 1004):
        rgb = np.tile(values, (4, 1)).astype(np.float32)  # 4x4, one value per column
        write_exr(str(tmp_path / f"p.{f}.exr"), {c: rgb for c in "RGB"}, {}, "zip")
    for colorspace in ("auto", "linear"):
        clip = NodeHarness("read", params={"path": "p.####.exr", "fps": 24, "colorspace": colorspace}, folder=tmp_path)
        rgba = clip.evaluate().rgba(1002)
        # 0.18 stays 0.18 (it came out 0.461 before), negatives and values above 1 survive
        assert np.array_equal(rgba[0, :, 0], values), rgba[0, :, 0]
