"""modes: a mode file as a modal basis; a damaged or meaningless one is refused at validation."""

import numpy as np

from vfxmodal.io.modefile import Mode, ModeSet, write_modes
from vfxmodal.testing import NodeHarness


def test_the_mode_file_loads(staged):
    modes = NodeHarness("modes", params={"path": "modes.exr"}, folder=staged).evaluate()
    assert [round(m.frequency, 6) for m in modes.modes] == [2.5, 6.5] and modes.shape == (270, 480)


def test_negative_damping_in_a_file_is_refused(tmp_path):
    shape = np.ones((4, 4, 2), np.complex64)
    write_modes(tmp_path / "m.exr", ModeSet([Mode(3.0, -0.1, shape)], fps=60))
    problems = NodeHarness("modes", params={"path": "m.exr"}, folder=tmp_path).problems()
    assert len(problems) == 1 and "damping must be a ratio >= 0, got -0.1" in problems[0]
