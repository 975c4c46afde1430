"""warp: the rest frame moved by the simulated displacement; holes where nothing landed."""

import numpy as np

from vfxmodal.graph.kinds import Clip, Trajectory
from vfxmodal.io.modefile import Mode, ModeSet
from vfxmodal.testing import NodeHarness


def test_a_one_pixel_mode_moves_the_plate_one_pixel(staged):
    shape = np.zeros((270, 480, 2), np.complex64)
    shape[:, :, 0] = 1.0  # 1 px right per unit coordinate, everywhere
    modes = ModeSet([Mode(2.0, 0.0, shape)], fps=60)
    state = Trajectory([1001], np.array([[[2.0, 0.0]]]), np.array([2 * np.pi * 2.0]))  # q = 2
    clip = Clip(str(staged / "plate.####.png"), 60, 0, "linear")
    img = NodeHarness("warp", inputs={"image": clip, "modes": modes, "state": state}, frames=(1001, 1001)).evaluate()
    rest = clip.rgba(1001)
    assert np.abs(img.rgba[5:-5, 7:-5] - rest[5:-5, 5:-7]).max() < 1e-5  # shifted by exactly 2 px
    assert np.allclose(img.layers["displacement.x"][5:-5, 7:-5], 2.0)
    assert (img.layers["holes.A"][:, :2] == 1).all() and (img.layers["holes.A"][:, 3:] == 0).all()
