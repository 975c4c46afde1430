import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.math.curves import Curve
from vfxmodal.math.synthesis import forward_warp, inpaint


def test_curve_interpolations_and_extrapolation():
    c = Curve.parse(
        {"keys": [[0, 0.0, "linear"], [10, 10.0, "constant"], [20, 0.0, "smooth"], [30, 10.0]], "extrapolate": "linear"}
    )
    assert c(5) == pytest.approx(5.0)  # linear
    assert c(15) == pytest.approx(10.0)  # constant holds until the next key
    assert c(20) == pytest.approx(0.0) and c(30) == pytest.approx(10.0)  # smooth passes through its keys
    assert 0 < c(25) < 10
    assert c(-5) == pytest.approx(c(0) - 5 * (10 - 0) / 10)  # linear extrapolation with the end slope
    held = Curve.parse({"keys": [[0, 1.0], [4, 3.0]]})
    assert held(-10) == 1.0 and held(100) == 3.0  # hold by default
    cyc = Curve.parse({"keys": [[0, 0.0], [4, 4.0]], "extrapolate": "cycle"})
    assert cyc(6) == pytest.approx(2.0)
    bez = Curve.parse({"keys": [[0, 0.0, "bezier", 0.0], [10, 1.0, "bezier", 0.0]]})
    assert bez(5) == pytest.approx(0.5) and bez(1) < 0.1  # ease in with flat tangents
    vec = Curve.parse({"keys": [[0, [0, 0]], [10, [10, -20]]]})
    assert np.allclose(vec(5), [5, -10])
    for bad in ({"keys": []}, {"keys": [[0, 1, "cubic"]]}, {"keys": [[0, 1], [0, 2]]}, {"frames": 1}):
        with pytest.raises(ParameterError):
            Curve.parse(bad)


def test_a_moving_foreground_occludes_the_static_background_and_leaves_marked_holes():
    h, w = 40, 60
    img = np.zeros((h, w, 4), np.float32)
    img[..., 0] = 0.2  # background: dim red
    img[..., 3] = 1
    img[10:30, 10:30, 1] = 1.0  # foreground square: green
    d = np.zeros((h, w, 2), np.float32)
    d[10:30, 10:30, 0] = 5.0  # the square moves 5 px right
    out, fwd, holes = forward_warp(img, d)
    assert (out[12:28, 31:35, 1] > 0.99).all()  # the square now covers background columns 30-34
    assert np.allclose(fwd[12:28, 31:35, 0], 5.0)
    assert holes[10:30, 10:15].all() and holes.sum() == 20 * 5  # what it uncovered, nothing else
    assert (out[holes] == 0).all()
    assert np.allclose(out[:, 40:, 0], 0.2)  # still background untouched
    filled = inpaint(out, holes, "telea")
    assert not (filled[holes][:, 3] == 0).any()
    assert np.abs(filled[12:28, 11:14, 0] - 0.2).max() < 0.1  # filled from the surrounding background


def test_sub_pixel_warp_of_a_smooth_image():
    h, w = 64, 96
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.dstack([np.sin(x / 6.0) * np.cos(y / 7.0)] * 4).astype(np.float32)
    d = np.zeros((h, w, 2), np.float32)
    d[..., 0], d[..., 1] = 0.3, -0.4
    out, _, holes = forward_warp(img, d)
    truth = np.sin((x - 0.3) / 6.0) * np.cos((y + 0.4) / 7.0)
    inner = (slice(4, -4), slice(4, -4))
    assert not holes[inner].any()
    assert np.abs(out[..., 0] - truth)[inner].max() < 0.01
