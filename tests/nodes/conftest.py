"""The mode bank of the struck bar, computed once for the node tests that need one."""

import cv2
import numpy as np
import pytest

from vfxmodal.graph.kinds import Clip, FlowSpec
from vfxmodal.testing import NodeHarness


@pytest.fixture(scope="session")
def banked(bar, tmp_path_factory):
    """(scene, flow spec, cache folder, harness, bank) of the struck bar with its mask."""
    scene, path = bar
    mask = tmp_path_factory.mktemp("mask") / "mask.png"
    cv2.imwrite(str(mask), (scene.mask > 0.5).astype(np.uint8) * 255)
    spec = FlowSpec(Clip(path, scene.fps, 0, "srgb"), "phase", 0.03, None, str(mask), None)
    cache = tmp_path_factory.mktemp("cache")
    h = NodeHarness("mode_bank", inputs={"flow": spec}, cache_dir=cache)
    return scene, spec, cache, h, h.evaluate()
