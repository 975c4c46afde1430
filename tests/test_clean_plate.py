"""The comp around a warped element: under it the filmed object is removed (issue 19's ghost)."""

import cv2
import numpy as np

from vfxmodal.math import synthetic
from vfxmodal.math.synthesis import clean_plate, element, inpaint, over_clean, splat


def _scene():
    # one textured bar ringing 2 px at its tip in the live plate, over a textured background
    scene = synthetic.bar_scene(frames=60, modes=[(2.5, 0.02, 2.0)])

    def rgba(t):
        rgb = scene.render(t)
        return np.dstack([rgb, np.ones(rgb.shape[:2], np.float32)])

    return scene, rgba


def test_the_filmed_object_never_shows_where_the_element_left_it():
    """A 4 px pull on the bar: the footprint it uncovers holds background, the same on every frame.

    The share of the bar's colour in that footprint (0: the true background, 1: the bar) is measured
    6.4 % on every frame (Telea across a 35 px bar on a textured background); the live plate under the
    element gave 32-49 %, changing from frame to frame with the filmed bar (a flickering line).
    """
    scene, rgba = _scene()
    rest, matte = rgba(0), scene.mask.astype(np.float32)
    shape = scene.shapes[0]
    d = np.ascontiguousarray(shape * (4 / np.abs(shape).max()), np.float32)
    fwd, holes = splat(d)
    clean, weight = clean_plate(rest, matte)
    bar = scene.mask > 0
    towards_bar = np.array(scene.bars[0].color) * 0.5 - scene._bg_rgb  # the bar's mean colour over the background
    comps, shares = [], []
    for t in (10, 30, 47):
        live = rgba(t)
        out, planes = element(rest, d, fwd, holes, matte, live=over_clean(live, clean, weight), background="plate")
        assert np.array_equal(out[weight == 0], live[weight == 0])  # beyond the object's reach: the live plate
        left = bar & (planes[9] < 0.01)  # the bar's footprint at rest that the pulled element does not cover
        assert left.sum() > 300
        excess = out[..., :3][left] - scene._bg_rgb[left]
        share = (excess * towards_bar[left]).sum(-1) / (towards_bar[left] ** 2).sum(-1)
        shares.append(share.mean())
        comps.append(out[left])
        # before: the live plate under the element, then Telea in the holes (from the moved bar's colours)
        old, _ = element(rest, d, fwd, holes, matte, live=live, background="plate")
        old = inpaint(old, holes, "telea", 3.0)[..., :3][left]
        old_share = ((old - scene._bg_rgb[left]) * towards_bar[left]).sum(-1) / (towards_bar[left] ** 2).sum(-1)
        assert old_share.mean() > 0.3  # measured 0.32-0.49: the filmed bar shows through
    assert max(shares) < 0.09, shares  # measured 0.064
    assert np.abs(comps[0] - comps[1]).max() == 0 and np.abs(comps[0] - comps[2]).max() == 0  # no flicker


def test_the_clean_plate_ramps_back_to_the_live_plate_beside_the_object():
    scene, rgba = _scene()
    rest, matte = rgba(0), scene.mask.astype(np.float32)
    clean, weight = clean_plate(rest, matte)
    bar = scene.mask > 0
    assert (weight[bar] == 1).all() and weight.max() == 1
    rows = np.nonzero(bar[:, 200])[0]
    below = weight[rows[-1] + 1 :, 200]
    # 1 as far as the filmed bar may reach (4 px), then a 2 px ramp down to the live plate
    assert (below[:4] == 1).all() and 0 < below[4] < 1 and (below[7:] == 0).all(), below[:9]
    # beside the object, past its 2 px anti-aliased edge, the rest frame's own background, still
    grown = cv2.dilate(bar.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))) > 0
    beside = ~grown & (weight > 0)
    assert beside.sum() > 2000 and np.array_equal(clean[beside], rest[beside])
    empty, none = clean_plate(rest, np.zeros_like(matte))
    assert empty is rest and not none.any()
