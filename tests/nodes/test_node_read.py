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
