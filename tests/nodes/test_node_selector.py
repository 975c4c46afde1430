"""selector: peaks of the bank become modes, at the bar's frequencies; settings checked at validation."""

import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.testing import NodeHarness
from vfxmodal.values import ModeSet


def test_the_three_bar_modes_are_picked(banked):
    scene, *_, bank = banked
    modes = NodeHarness("selector", inputs={"bank": bank}, params={"count": 3}).evaluate()
    assert isinstance(modes, ModeSet) and len(modes.modes) == 3
    half_bin = 0.5 * scene.fps / scene.frames
    for f_true, f in zip(scene.frequencies, modes.frequencies, strict=True):
        assert abs(f - f_true) < max(0.005 * f_true, half_bin), (f, f_true)


def test_selection_beyond_nyquist_or_inverted_is_refused(banked):
    *_, bank = banked
    assert NodeHarness("selector", inputs={"bank": bank}, params={"fmax": 40}).problems() == [
        "node.fmax: 40 Hz is outside 0-30 Hz (the Nyquist limit at 60 fps)"
    ]
    assert NodeHarness("selector", inputs={"bank": bank}, params={"fmin": 9, "fmax": 4}).problems() == [
        "node.fmin: fmin (9 Hz) must be below fmax (4 Hz)"
    ]
    problems = NodeHarness("selector", inputs={"bank": bank}, params={"freqs": "2.5,31"}).problems()
    assert problems and problems[0].startswith("node.freqs: 31 Hz is above the Nyquist limit 30 Hz")
    with pytest.raises(ParameterError, match="count: expected >= 1, got 0"):
        NodeHarness("selector", inputs={"bank": bank}, params={"count": 0})
