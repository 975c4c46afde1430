import numpy as np
import pyrtools as pt
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.math.pyramid import SteerablePyramid


@pytest.mark.parametrize("shape", [(96, 128), (64, 200)])
def test_bands_match_pyrtools(shape):
    """Every band equals pyrtools' SteerablePyramidFreq(is_complex=True) to float32 precision."""
    rng = np.random.default_rng(0)
    img = rng.standard_normal(shape)
    ref = pt.pyramids.SteerablePyramidFreq(img, height=3, order=3, is_complex=True)
    ours = SteerablePyramid(shape, levels=3, orientations=4).build(img.astype(np.float32))
    for s in range(3):
        assert ours[s].shape == (4, shape[0] >> s, shape[1] >> s)
        for k in range(4):
            want = ref.pyr_coeffs[(s, k)]
            err = np.abs(ours[s][k] - want).max() / np.abs(want).max()
            assert err < 1e-4, (s, k, err)


def test_band_phase_tracks_a_shift():
    """A plane wave shifted by d px changes the band's phase by ω·d (the principle of the flow)."""
    h, w = 64, 64
    x = np.arange(w)[None, :].repeat(h, 0)
    omega = 2 * np.pi * 16 / w  # π/2 rad/px: the centre of level 0
    pyr = SteerablePyramid((h, w), 1)
    a = pyr.build(np.cos(omega * x).astype(np.float32))[0][0]
    b = pyr.build(np.cos(omega * (x - 0.25)).astype(np.float32))[0][0]
    dphi = np.angle(b * np.conj(a))
    assert np.allclose(dphi, -omega * 0.25, atol=1e-4)


def test_rejects_sizes_it_cannot_halve():
    with pytest.raises(ParameterError, match="divisible"):
        SteerablePyramid((90, 128), levels=3)
