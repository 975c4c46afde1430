import numpy as np
import pytest
import scipy.ndimage as ndi

from vfxmodal.math.flow import ContrastFilter, DisFlow, PhaseFlow, RegionFlow, gaussian_blur, make_flow, upsample
from vfxmodal.math.synthetic import band_limited_texture, bar_scene

LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)


def fourier_shift(img, ux, uy):
    fy = np.fft.fftfreq(img.shape[0])[:, None]
    fx = np.fft.fftfreq(img.shape[1])[None, :]
    return np.real(np.fft.ifft2(np.fft.fft2(img) * np.exp(-2j * np.pi * (fx * ux + fy * uy)))).astype(np.float32)


@pytest.mark.parametrize("ux,uy", [(0.3, 0.0), (0.0, -0.45), (0.7, 0.6)])
def test_phase_flow_recovers_a_translation(ux, uy):
    rng = np.random.default_rng(3)
    tex = (0.5 + 0.15 * band_limited_texture((200, 304), rng)).astype(np.float32)
    u = PhaseFlow(tex).displacement(fourier_shift(tex, ux, uy))[:, 30:-30, 30:-30]
    assert abs(u[0].mean() - ux) < 0.01 and abs(u[1].mean() - uy) < 0.01  # 1 % of a pixel
    assert u.std(axis=(1, 2)).max() < 0.02


def test_phase_flow_unwraps_motion_beyond_the_finest_wavelength():
    """3 px is past half a wavelength of the finest band; coarse-to-fine unwrapping keeps it right."""
    rng = np.random.default_rng(4)
    tex = (0.5 + 0.15 * band_limited_texture((200, 304), rng)).astype(np.float32)
    u = PhaseFlow(tex).displacement(fourier_shift(tex, 3.0, -2.0))[:, 40:-40, 40:-40]
    assert abs(np.median(u[0]) - 3.0) < 0.1 and abs(np.median(u[1]) + 2.0) < 0.1


@pytest.fixture(scope="module")
def ringing_bar():
    scene = bar_scene(frames=30, modes=[(2.5, 0.02, 0.7), (6.5, 0.015, 0.25)])
    frames = [scene.render_u8(t).astype(np.float32) / 255 @ LUMA for t in range(scene.frames)]
    core = ndi.binary_erosion(scene.mask > 0.5, iterations=10)
    core[:, : int(scene.bars[0].x0) + 10] = False  # away from the clamp's edge
    return scene, frames, core


@pytest.mark.parametrize("method", ["phase", "dis"])
def test_flow_error_on_a_textured_moving_object(ringing_bar, method):
    """RMS flow error under 0.05 px on the textured object for sub-pixel motion with sensor noise."""
    scene, frames, core = ringing_bar
    flow = PhaseFlow(frames[0]) if method == "phase" else DisFlow(frames[0])
    textured = core & (flow.confidence > np.median(flow.confidence[core]) * 0.25)
    worst = 0.0
    for t in (4, 9, 15, 22, 29):
        truth = scene.displacement(t)
        assert np.abs(truth).max() <= 1.0
        err = flow.displacement(frames[t]) - truth
        worst = max(worst, float(np.sqrt((err[:, textured] ** 2).sum(0).mean())))
    assert worst < 0.05, worst


def test_fast_blur_matches_a_direct_gaussian():
    rng = np.random.default_rng(5)
    img = ndi.gaussian_filter(rng.standard_normal((360, 640)), 3).astype(np.float32)
    img[100:200, 300:400] += 1.0
    sigma = 40.0
    direct = ndi.gaussian_filter(img, sigma, mode="reflect", truncate=4)
    fast = upsample(gaussian_blur(img, sigma), img.shape)
    inner = (slice(60, -60), slice(60, -60))
    assert np.abs(fast - direct)[inner].max() < 0.01 * np.abs(direct[inner]).max()


def test_contrast_filter_fills_low_contrast_pixels_from_confident_ones():
    weight = np.zeros((64, 64), np.float32)
    weight[:, :32] = 1.0
    weight[:, 32:] = 1e-4
    u = np.zeros((2, 64, 64), np.float32)
    u[0, :, :32] = 0.5  # confident, moving
    u[0, :, 32:] = 5.0  # noisy garbage where there is no contrast
    out = upsample(ContrastFilter(weight, 4.0).apply(u)[0], (64, 64))
    assert abs(out[32, 40] - 0.5) < 0.05


@pytest.mark.parametrize("method,close", [("phase", 0.005), ("dis", 0.02)])
def test_a_masked_flow_measured_on_the_object_region_equals_the_whole_frame_on_the_object(method, close):
    """With a mask only the object's bounding box (plus a margin) is measured: half of this frame.
    On the object the motion is the whole frame's within a few thousandths of a pixel (measured RMS
    0.0036 px phase, 0.013 px DIS, for 0.7 px of motion), and no further from the truth."""
    scene = bar_scene(width=640, height=360, frames=16, modes=[(2.5, 0.02, 0.7), (6.5, 0.015, 0.25)])
    frames = [scene.render_u8(t).astype(np.float32) / 255 @ LUMA for t in (0, 5, 11)]
    whole = make_flow(method, frames[0])
    region = make_flow(method, frames[0], mask=scene.mask)
    assert isinstance(region, RegionFlow)
    rows, cols = region.region
    assert (rows.stop - rows.start) * (cols.stop - cols.start) < 0.55 * scene.mask.size
    on = ndi.binary_erosion(scene.mask > 0.5, iterations=3)

    def rms(x):
        return float(np.sqrt((x[:, on] ** 2).sum(0).mean()))

    for t, f in zip((5, 11), frames[1:], strict=True):
        a, b = whole.displacement(f), region.displacement(f)
        assert not b[:, : rows.start].any()  # nothing measured above the region
        assert rms(a - b) < close
        truth = scene.displacement(t)
        assert rms(b - truth) < rms(a - truth) + close / 2


def test_the_level_kernels_arctan2_is_within_float32_rounding_of_the_angle():
    """The flow's own arctan2 (vectorised where numpy's is scalar) against the exact angle, over every
    octant, the axes and zero: within 2.7e-7 rad measured (numpy's float32 arctan2: 2.5e-7)."""
    from vfxmodal.math.flow import _atan2

    rng = np.random.default_rng(11)
    y = rng.standard_normal(200_000).astype(np.float32) * np.float32(10) ** rng.integers(-6, 6, 200_000)
    x = rng.standard_normal(200_000).astype(np.float32) * np.float32(10) ** rng.integers(-6, 6, 200_000)
    y[:8], x[:8] = [0, 0, 1, -1, 0, 0, 1, -1], [1, -1, 0, 0, 0, 1e-30, 1, -1]
    got = np.array([_atan2(a, b) for a, b in zip(y[:64], x[:64], strict=True)], np.float32)
    exact = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    err = np.abs(got - exact[:64])
    assert np.minimum(err, 2 * np.pi - err).max() < 3e-7
    # the compiled loop the kernel runs (the vectorised form) gives the same bound over all values
    import numba

    @numba.njit
    def many(y, x, out):
        for i in range(y.size):
            out[i] = _atan2(y[i], x[i])

    out = np.empty_like(y)
    many(y, x, out)
    err = np.abs(out - exact)
    assert np.minimum(err, 2 * np.pi - err).max() < 3e-7
    assert out[4] == 0  # a zero band reads as no phase change


def test_the_levels_upsampling_is_opencvs_warp_bit_for_bit():
    """flow._upsample2 gives what cv2.warpAffine (scale 1/2, linear, reflected border) gave, exactly."""
    import cv2

    from vfxmodal.math.flow import _upsample2

    rng = np.random.default_rng(5)
    planes = rng.standard_normal((3, 37, 52)).astype(np.float32)
    m = np.array([[0.5, 0, 0], [0, 0.5, 0]], np.float64)
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    want = np.stack([cv2.warpAffine(p, m, (104, 74), flags=flags, borderMode=cv2.BORDER_REFLECT) for p in planes])
    assert np.array_equal(_upsample2(planes), want)
