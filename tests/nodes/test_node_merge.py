"""merge: A over B, premultiplied, through a mask and a mix."""

import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.testing import NodeHarness
from vfxmodal.values import Image


def _img(r, a, layer=None):
    rgba = np.zeros((4, 5, 4), np.float32)
    rgba[..., 0], rgba[..., 3] = r, a
    return Image(rgba, {"holes.A": np.full((4, 5), layer, np.float32)} if layer is not None else {})


def test_a_over_b_with_mix():
    out = NodeHarness("merge", inputs={"a": _img(0.25, 0.5), "b": _img(1.0, 1.0, 0.0)}, params={"mix": 0.5}).evaluate()
    # fg = A·0.5 = (0.125, α 0.25); out = fg + B·(1 − 0.25) = 0.125 + 0.75
    assert out.rgba[..., 0] == pytest.approx(0.875) and out.rgba[..., 3] == pytest.approx(1.0)
    assert "holes.A" in out.layers  # data layers come from B


def test_mix_outside_0_1_is_refused():
    with pytest.raises(ParameterError, match="mix: expected <= 1, got 2"):
        NodeHarness("merge", inputs={"a": _img(1, 1), "b": _img(1, 1)}, params={"mix": 2})
