"""flow: the measurement settings, checked against the plate before the analysis runs."""

import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.graph.kinds import Clip, FlowSpec
from vfxmodal.testing import NodeHarness


def test_flow_passes_its_settings_on(bar):
    clip = Clip(bar[1], 60, 0, "srgb")
    spec = NodeHarness("flow", inputs={"plate": clip}, params={"method": "dis", "sigma": 0.05}).evaluate()
    assert isinstance(spec, FlowSpec) and spec.method == "dis" and spec.sigma == 0.05 and spec.clip is clip


def test_flow_refuses_what_cannot_be_analysed(staged):
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "srgb")
    h = NodeHarness("flow", inputs={"plate": clip}, params={"plate_frames": "1001-1100"})
    assert h.problems() == ["node.plate_frames: 1001-1100 is outside the plate's frames 1001-1010"]
    h = NodeHarness("flow", inputs={"plate": clip})
    assert h.problems() == ["node.plate_frames: 10 frames; modal analysis needs at least 16"]
    with pytest.raises(ParameterError, match="sigma: expected <= 0.5"):
        NodeHarness("flow", inputs={"plate": clip}, params={"sigma": 3})
