"""Synthesis kernels: D(t) several states per pass, the packed-key splat, the frame window of a render."""

import numpy as np
import pytest

from vfxmodal.math.synthesis import BLOCK, LANES, ModalBasis, Motion, forward_warp, inpaint, splat
from vfxmodal.math.synthetic import smooth_modes
from vfxmodal.values import Trajectory


@pytest.mark.parametrize("k", [1, 3, 34])
def test_d_of_several_states_per_pass_is_exact_and_the_same_whatever_its_batch(k):
    rng = np.random.default_rng(k)
    modeset = smooth_modes(k, (90, 161), rng, twist=0.7)  # 161: the last block is partly outside the frame
    basis = ModalBasis(modeset)
    qs = (rng.standard_normal((11, k)) + 1j * rng.standard_normal((11, k))) * 0.5
    together = basis.displacements(qs)  # 8 + 3 states in two passes
    truth = np.einsum("khwc,nk->nhwc", modeset.stacked().astype(np.complex128), qs).real
    scale = np.abs(truth).max()
    # float32 sums of 2K terms: measured 0.6, 1.1 and 2.3e-7 of the largest |D| for 1, 3 and 34 modes
    assert np.abs(together - truth).max() <= 4e-7 * scale
    for i, q in enumerate(qs):  # alone, or with other states: bit for bit (chunked renders = serial)
        assert np.array_equal(basis.displacement(q), together[i])
    assert np.array_equal(basis.displacements(qs[3:9]), together[3:9])


def test_pixels_no_mode_moves_are_not_stored_and_stay_exactly_still():
    rng = np.random.default_rng(5)
    h, w = 120, 200
    y, x = np.mgrid[0:h, 0:w]
    obj = (x > 120) & (y < 30)  # an object in one corner: 10 % of the frame, a quarter of its rows
    modeset = smooth_modes(5, (h, w), rng, twist=0.7, where=obj)
    basis = ModalBasis(modeset)
    touched = np.unique(np.flatnonzero(np.repeat(obj.ravel(), 2)) // BLOCK)  # blocks of 2048 values
    assert np.array_equal(basis.block_index, touched) and len(touched) <= 7  # of 24
    d = basis.displacement(rng.standard_normal(5) + 1j * rng.standard_normal(5))
    assert (d[~obj] == 0).all() and (d[obj] != 0).mean() > 0.99


def _splat_reference(d: np.ndarray, still: float = 1e-3):
    """The rule in plain Python: every moving source covers the four targets around its landing
    point, the larger |D| wins, ties go to the later source in raster order."""
    h, w = d.shape[:2]
    mag = np.sqrt((d.astype(np.float32) ** 2).sum(-1, dtype=np.float32)).astype(np.float32)
    best = np.full((h, w), -1.0, np.float32)
    fwd = np.zeros((h, w, 2), np.float32)
    landed = np.zeros((h, w), bool)
    for sy in range(h):
        for sx in range(w):
            if mag[sy, sx] < still:
                continue
            x0, y0 = int(np.floor(sx + d[sy, sx, 0])), int(np.floor(sy + d[sy, sx, 1]))
            for ty in range(max(y0, 0), min(y0 + 2, h)):
                for tx in range(max(x0, 0), min(x0 + 2, w)):
                    if mag[sy, sx] >= best[ty, tx]:
                        best[ty, tx], fwd[ty, tx], landed[ty, tx] = mag[sy, sx], d[sy, sx], True
    return fwd, (mag >= still) & ~landed


def test_the_splat_keeps_the_depth_order_and_breaks_ties_by_raster_order():
    rng = np.random.default_rng(2)
    h, w = 37, 53
    d = rng.uniform(-3, 3, (h, w, 2)).astype(np.float32)
    d[10:20, 10:30] = [1.5, -1.0]  # a patch moving as one: equal |D|, so raster order decides
    d[25:30] = [[-1.0, 1.5]]  # the same |D| as the patch, elsewhere, in the lower band
    d[:, :4] = 0  # still pixels keep their place at the lowest priority
    fwd, holes = splat(d)
    ref_fwd, ref_holes = _splat_reference(d)
    assert np.array_equal(fwd, ref_fwd) and np.array_equal(holes, ref_holes)
    assert holes.any() and not holes.all()


def test_a_render_window_computes_each_frame_once_eight_to_a_pass():
    rng = np.random.default_rng(3)
    modeset = smooth_modes(4, (40, 60), rng, twist=0.7)
    basis = ModalBasis(modeset)
    frames = list(range(1001, 1031))
    state = rng.standard_normal((30, 4, 2))
    traj = Trajectory(frames, state, np.full(4, 2 * np.pi))
    passes = []
    inner = basis.displacements
    basis.displacements = lambda qs: passes.append(len(qs)) or inner(qs)
    motion = Motion(basis, traj)
    for f in frames:  # what a warp asks for, in a render's order
        for g in (f, f + 1, f - 1):
            if g in frames:
                assert np.array_equal(motion.at(g), inner(traj.q(g)[None])[0])
    assert sum(passes) == 30 and len(passes) == -(-30 // LANES)
    # a chunk rendered on its own gives the same fields
    other = Motion(ModalBasis(modeset), traj)
    assert np.array_equal(other.at(1017), motion.at(1017))
    with pytest.raises(ValueError, match="frame 999 was not simulated"):
        motion.at(999)


def test_forward_warp_reads_the_source_at_float64_positions():
    """A 0.3 px shift of sharp detail on a 2000 px wide frame reads the detail 0.3 px back, far
    right too (float32 positions there are up to 6e-5 px off: 8e-5 in this detail)."""
    w = 2000
    x = np.arange(w)
    detail = np.sin(2.0 * x)  # slope up to 2 per px
    image = np.tile(detail.astype(np.float32), (4, 1))[:, :, None]
    d = np.zeros((4, w, 2), np.float32)
    d[..., 0] = 0.3
    out, fwd, holes = forward_warp(image, d)
    src = x[2:-2] - np.float64(np.float32(0.3))
    x0 = np.floor(src).astype(int)
    truth = (1 - (src - x0)) * image[0, x0, 0] + (src - x0) * image[0, x0 + 1, 0]
    assert not holes[:, 2:-2].any()
    assert np.abs(out[:, 2:-2, 0] - truth).max() < 1e-6  # measured 5.9e-8; float32 positions: 8.2e-5


@pytest.mark.parametrize("method", ["telea", "ns"])
@pytest.mark.parametrize("radius", [1.0, 3.0, 7.5])
def test_inpainting_around_the_holes_fills_them_as_the_whole_frame_would(method, radius):
    """The fill works on the holes' bounding box plus a margin; OpenCV on the whole frame is the truth
    (a box without the margin differed by 4e-5; with it: 0)."""
    import cv2

    rng = np.random.default_rng(int(radius * 10))
    h, w = 120, 200
    y, x = np.mgrid[0:h, 0:w]
    img = np.dstack([0.5 + 0.4 * np.sin(x / 7.0 + c) * np.cos(y / 9.0) for c in range(4)]).astype(np.float32)
    img += rng.normal(0, 0.02, img.shape).astype(np.float32)
    holes = np.zeros((h, w), bool)
    holes[50:66, 120:150] = True  # a disocclusion behind a moving edge
    holes[30, 60] = True
    out = inpaint(img, holes, method, radius)
    known = ~holes
    for c in range(4):
        plane = img[:, :, c]
        lo, hi = float(plane[known].min()), float(plane[known].max())
        enc = np.clip(np.rint((plane - lo) * 65535.0 / (hi - lo)), 0, 65535).astype(np.uint16)
        flag = cv2.INPAINT_TELEA if method == "telea" else cv2.INPAINT_NS
        whole = cv2.inpaint(enc, holes.astype(np.uint8), radius, flag).astype(np.float32) / (65535.0 / (hi - lo)) + lo
        assert np.array_equal(out[:, :, c][holes], whole[holes])
        assert np.array_equal(out[:, :, c][known], plane[known])
