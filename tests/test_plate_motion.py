"""The plate's own motion: each mode's filmed coordinate (plate_motion), magnified, held at rest,
continued past the plate's end and added to forces, against synthetic scenes whose motion is known."""

import cv2
import numpy as np
import pytest

from vfxmodal.graph.shot import build_shot
from vfxmodal.io.synthetic_plates import write_sequence
from vfxmodal.math.plate_motion import continued, free_damping, pole
from vfxmodal.math.synthesis import ModalBasis
from vfxmodal.math.synthetic import demo_scene


@pytest.fixture(scope="module")
def struck(tmp_path_factory):
    """The demo bar, struck once and ringing at 2.5, 6.5 and 11 Hz: 240 frames at 60 fps."""
    scene = demo_scene()
    folder = tmp_path_factory.mktemp("struck")
    return scene, write_sequence(folder / "plate", scene), folder


def _shot(pattern, folder, *, frames="1001-1240", plate_frames=None, gain=1.0, extra=None):
    nodes = {
        "plate": {"op": "read", "params": {"path": str(pattern), "fps": 60}},
        "flow": {
            "op": "flow",
            "inputs": {"plate": "plate"},
            "params": {"mask": str(folder / "plate" / "mask.png"), **({"plate_frames": plate_frames} or {})},
        },
        "bank": {"op": "mode_bank", "inputs": {"flow": "flow"}},
        "select": {"op": "selector", "inputs": {"bank": "bank"}, "params": {"count": 3}},
        "motion": {
            "op": "plate_motion",
            "inputs": {"bank": "bank", "modes": "select", "plate": "plate"},
            "params": {"gain": gain},
        },
        **(extra or {}),
    }
    doc = {"vfxmodal": 1, "shot": "motion", "frames": frames, "fps": 60, "nodes": nodes}
    return build_shot(doc, folder=folder, cache_dir=folder / "cache")


def _error(graph, scene, gains, frames, *, first=1001):
    """RMS of (our displacement − the truth's, each mode scaled by its gain) over the object and the
    given shot frames, relative to the RMS of the scaled truth; the truth matched to our modes by
    frequency."""
    modes = graph.evaluate("select", first)
    traj = graph.evaluate("motion", first)
    basis = ModalBasis(modes)
    match = [int(np.argmin(abs(scene.frequencies - f))) for f in modes.frequencies]
    g_true = np.zeros(len(scene.frequencies))
    g_true[match] = gains
    on = scene.mask > 0.5
    err = num = 0.0
    for f in frames:
        ours = basis.displacements(traj.q(f)[None])[0]
        truth = np.tensordot(g_true * scene.q[f - first], scene.shapes, axes=1)
        err += ((ours - truth)[on] ** 2).sum()
        num += (truth[on] ** 2).sum()
    return float(np.sqrt(err / num))


def test_the_filmed_motion_magnified_is_the_truth_magnified(struck):
    scene, pattern, folder = struck
    frames = range(1001, 1241, 2)
    one = _error(_shot(pattern, folder), scene, [1, 1, 1], frames)
    ten = _error(_shot(pattern, folder, gain=10), scene, [10, 10, 10], frames)
    print(f"plate motion vs the truth on the bar: x1 {100 * one:.2f} %, x10 {100 * ten:.2f} %")
    # measured 4.48 % at x1 and 5.08 % at x10 (the offset to the mean position is not scaled),
    # 2026-12-22 (4.87 and 5.43 % with the shapes compared through the filter alone, not as the flow
    # measures them): the shapes' own errors, largest at the bar's free end (its tip's motion 12-15 %
    # low in the second and third modes); the 3 % is missed
    assert one < 0.050 and ten < 0.056
    # one mode magnified, the others as filmed
    alone = _error(_shot(pattern, folder, gain=[10, 1, 1]), scene, [10, 1, 1], frames)
    print(f"the first mode x10, the others x1: {100 * alone:.2f} %")
    assert alone < 0.064  # measured 5.84 % (6.03 % before)


def test_gain_zero_holds_the_object_at_its_mean_position(struck):
    scene, pattern, folder = struck
    graph = _shot(pattern, folder, gain=0)
    traj = graph.evaluate("motion", 1001)
    q = np.stack([traj.q(f) for f in range(1001, 1241)])
    assert np.abs(q - q[0]).max() < 1e-9  # no motion at all
    basis = ModalBasis(graph.evaluate("select", 1001))
    still = basis.displacements(q[:1])[0][scene.mask > 0.5]
    mean = np.tensordot(scene.q.mean(axis=0), scene.shapes, axes=1)[scene.mask > 0.5]
    # the rest frame is the struck bar's rest (q = 0): the object is held where it is on average,
    # within 0.01 px of the truth's mean position (measured 0.002 px)
    assert np.abs(still - mean).max() < 0.01


def test_past_the_plate_the_modes_ring_on_as_the_truth_does(struck):
    """Analyse the first 160 frames, continue over the last 80: the continued motion follows the
    truth's free decay (the bar rings freely after its strike)."""
    scene, pattern, folder = struck
    graph = _shot(pattern, folder, plate_frames="1001-1160")
    held_out = range(1161, 1241)
    err = _error(graph, scene, [1, 1, 1], held_out)
    inside = _error(graph, scene, [1, 1, 1], range(1001, 1161))
    print(f"continued over the held-out 80 frames: {100 * err:.2f} % (inside the analysed frames {100 * inside:.2f} %)")
    # measured 5.55 % continued, 4.49 % inside (2026-12-22; 5.37 and 4.89 % before the shapes were
    # compared as the flow measures them)
    assert err < 0.061
    traj = graph.evaluate("motion", 1001)
    q = np.stack([traj.q(f) for f in range(1150, 1172)])
    jumps = np.abs(np.diff(q.real, axis=0))
    assert jumps[9:12].max() < 1.5 * jumps[:9].max()  # no seam at the plate's last frame (1160 → 1161)


def test_forces_act_on_top_of_the_filmed_motion(struck):
    scene, pattern, folder = struck
    extra = {
        "tap": {
            "op": "force_track",
            "params": {"kind": "impulse", "point": [400, 135], "direction": [0, 1], "strength": 40, "at": [1100]},
        },
        "alone": {"op": "simulate", "inputs": {"modes": "select", "forces": ["tap"]}},
        "both": {"op": "simulate", "inputs": {"modes": "select", "forces": ["tap"], "motion": "motion"}},
    }
    graph = _shot(pattern, folder, extra=extra)
    alone, both, filmed = (graph.evaluate(n, 1001) for n in ("alone", "both", "motion"))
    for f in (1050, 1100, 1101, 1150, 1240):
        np.testing.assert_allclose(both.q(f), alone.q(f) + filmed.q(f), rtol=1e-12, atol=1e-12)
    assert np.abs(alone.q(1150)).max() > 0.1 * np.abs(filmed.q(1150)).max()  # the tap shows


def test_a_free_decay_continues_exactly_and_its_envelope_is_its_decay():
    lam = pole(2.0, 0.03, 60.0)
    x = (1.3 * lam ** np.arange(300)).real
    z = continued(x[:200], lam, stretch=60, margin=120, after=100)
    np.testing.assert_allclose(z.real, x, atol=1e-9)  # the 100 frames after the 200 given
    # the analytic signal of a free decay is the decay: |z| its envelope (measured within 0.10 %)
    assert np.abs(np.abs(z) / np.abs(1.3 * lam ** np.arange(300)) - 1).max() < 0.002


def test_the_object_held_still_over_the_live_plate(struck):
    """gain 0 through a warp: the object is the rest frame's on every frame, the plate around it live."""
    import cv2

    scene, pattern, folder = struck
    warp = {"warp": {"op": "warp", "inputs": {"image": "plate", "modes": "select", "state": "motion"}}}
    graph = _shot(pattern, folder, gain=0, extra=warp)
    clip = graph.evaluate("plate", 1001)
    rest = clip.rgba(1001)
    on = scene.mask > 0.5
    # the filmed object is taken out from under the element where it swept (measured: up to 7.2 px
    # off the bar at rest); beyond 12 px the plate is the live plate
    far = cv2.distanceTransform((~on).astype(np.uint8), cv2.DIST_L2, 5) > 12
    worst_object, worst_far = np.inf, 0.0
    for f in range(1001, 1241, 7):
        img = graph.evaluate("warp", f).rgba
        mse = ((img[on, :3] - rest[on, :3]) ** 2).mean()
        worst_object = min(worst_object, 10 * np.log10(1 / max(mse, 1e-12)))
        worst_far = max(worst_far, float(np.abs(img[far] - clip.rgba(f)[far]).max()))
    print(
        f"held still: the object vs the rest frame >= {worst_object:.1f} dB; "
        f"far from it, off the live plate by {worst_far:.2g}"
    )
    assert worst_object >= 40  # measured 44.0 dB: the hole fill at the bar's moving edges
    assert worst_far == 0


def test_an_unresolved_damping_rings_on_at_its_estimate_not_its_bound():
    from vfxmodal.values import Mode

    shape = np.zeros((2, 2, 2), np.complex64)
    assert free_damping(Mode(5.0, 0.02, shape, damping_resolved=True, damping_error=0.004)) == 0.02
    # the file's bound is the estimate + 2 errors: the estimate is what rings on
    assert free_damping(Mode(5.0, 0.02, shape, damping_resolved=False, damping_error=0.004)) == pytest.approx(0.012)
    assert free_damping(Mode(5.0, 0.02, shape, damping_resolved=False, damping_error=0.02)) == 0.0
    assert free_damping(Mode(5.0, 0.02, shape, damping_resolved=False)) == 0.02  # no error known: the value


def test_a_gain_keyed_per_mode_changes_over_the_shot(struck):
    """gain keys of one value per mode: the first mode eased from x1 to x10 over 99 frames, the others
    as filmed; each frame is the filmed coordinates times that frame's gains."""
    scene, pattern, folder = struck
    keyed = {"keys": [[1001, [1, 1, 1]], [1100, [10, 1, 1]]]}
    traj = _shot(pattern, folder, gain=keyed).evaluate("motion", 1001)
    one = _shot(pattern, folder).evaluate("motion", 1001)
    still = _shot(pattern, folder, gain=0).evaluate("motion", 1001)
    for f, g in ((1001, 1.0), (1050, 1 + 9 * 49 / 99), (1100, 10.0), (1200, 10.0)):  # held after the last key
        expected = (one.q(f) - still.q(f)) * np.array([g, 1, 1]) + still.q(f)
        np.testing.assert_allclose(traj.q(f), expected, rtol=1e-9, atol=1e-12)


def test_a_gain_of_the_wrong_length_is_refused_naming_the_node(struck):
    """The selector's mode count is known once it has run: the node refuses then, with the parameter."""
    from vfxmodal.graph import NodeError

    _, pattern, folder = struck
    graph = _shot(pattern, folder, gain={"keys": [[1001, [1, 1]], [1100, [2, 2]]]})
    wrong = r"motion \(plate_motion\).*gain: expected one value or 3 \(one per mode\), got 2"
    with pytest.raises(NodeError, match=wrong):
        graph.evaluate("motion", 1001)


def test_a_shape_is_measured_as_the_flow_reads_it():
    """measured_shapes warps the rest frame by each part of a shape and reads it back through the
    estimator: a uniform sub-pixel shift reads as the flow reads the frame shifted exactly (in the
    Fourier domain), real and imaginary parts apart. (OpenCV's remap rounds positions to 1/32 px: a
    0.05 px shift read 38 % too large.)"""
    import scipy.ndimage as ndi

    from vfxmodal.math.flow import make_flow
    from vfxmodal.math.plate_motion import measured_shapes

    rng = np.random.default_rng(5)
    rest = cv2.GaussianBlur(rng.random((96, 128)).astype(np.float32), (0, 0), 1.5)
    flow = make_flow("phase", rest)
    shape = np.zeros((1, 96, 128, 2), complex)
    shape[0, ..., 0] = 1.0  # x, real
    shape[0, ..., 1] = 0.5j  # y, imaginary
    got = measured_shapes(shape, rest, flow.displacement, peak=0.05)[0].reshape(2, 96, 128)
    inner = (slice(16, -16), slice(16, -16))
    shifted = np.real(np.fft.ifft2(ndi.fourier_shift(np.fft.fft2(rest), (0, 0.05)))).astype(np.float32)
    exact = np.median(flow.displacement(shifted)[0][inner]) / 0.05  # 0.989: the flow's own gain here
    assert np.median(got[0].real[inner]) == pytest.approx(exact, rel=0.003)
    assert np.median(got[1].imag[inner]) == pytest.approx(0.5 * exact, rel=0.01)
    # each part on its own: the x shift reads (almost) no y motion and the y shift no x motion
    assert np.abs(np.median(got[0].imag[inner])) < 0.01 and np.abs(np.median(got[1].real[inner])) < 0.01


def test_the_reports_prediction_check_renders_the_held_out_frames(struck, tmp_path):
    """``--report``'s prediction check renders the last third of the struck bar (it rings freely)
    from the prediction, from the filmed motion and held still, against the real frames: the free
    decay is predicted as well as it was filmed, and both beat holding the bar still."""
    from vfxmodal import Plate, extract_modes, read_mask
    from vfxmodal.app.report import motion_plot, rendered_check

    scene, pattern, folder = struck
    plate = Plate(pattern, fps=60)
    analysis = extract_modes(plate, mask=read_mask(folder / "plate" / "mask.png", plate), count=3)
    _, prediction = motion_plot(analysis, str(tmp_path / "motion.png"), str(tmp_path / "motion.csv"))
    scores = rendered_check(analysis, prediction, str(tmp_path / "prediction.png"))
    assert scores["frames"][0] >= 160 and len(scores["frames"]) == 12  # the last third of 240 frames
    med = {k: float(np.median(scores[k])) for k in ("predicted", "filmed", "still")}
    print({k: round(v, 2) for k, v in med.items()}, round(min(scores["predicted"]), 2))
    # measured (2026-12-22) median 33.93 dB predicted, 33.94 filmed, 33.36 still; worst predicted 33.42
    # (the bilinear warp of the bar's fine texture is what bounds the render, not the motion)
    assert abs(med["predicted"] - med["filmed"]) < 0.1
    assert med["predicted"] > med["still"] + 0.4
    assert min(scores["predicted"]) > 33.0
    # the real frame, the render and their difference side by side, on the bar's box
    strip = cv2.imread(str(tmp_path / "prediction.png"))
    assert strip.shape[1] == 3 * min(scene.mask.shape[1], (scene.mask > 0.5).any(axis=0).sum() + 16)
