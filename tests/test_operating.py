"""Operating shapes: a coherent line whose pixels do not move in phase (a running machine, a travelling
wave) is reported as ``kind: operating``, with its complex shape, beside the standing modes.

Ground truth: a synthetic cantilever kicked at random beside a block whirling on an ellipse (y 90°
behind x) at 11.3 Hz, H.264 at CRF 23; and the real compressor beside a 32 Hz fork (1000 fps).
"""

import csv
import json

import cv2
import numpy as np
import pytest

from vfxmodal import Plate, extract_modes
from vfxmodal.app.cli import main
from vfxmodal.io.modefile import read_modes
from vfxmodal.io.synthetic_plates import write_video
from vfxmodal.math.peaks import MIN_REPEAT_MAC, ShapeTest, folded, repeat_mac
from vfxmodal.math.shapes import mac
from vfxmodal.math.spectra import halves_at, window
from vfxmodal.math.synthetic import coverage, grown, machine_scene


def test_halves_at_is_each_halfs_own_windowed_spectrum():
    rng = np.random.default_rng(3)
    vol = rng.standard_normal((101, 2, 7)).astype(np.float32)
    got = halves_at(vol, 7.3, 50.0)
    for h, (a, b) in enumerate(((0, 50), (50, 101))):
        seg = vol[a:b].astype(np.float64)
        seg = seg - seg.mean(axis=0)
        win = window(b - a)
        e = 2 / win.sum() * win * np.exp(-2j * np.pi * 7.3 * np.arange(b - a) / 50.0)
        np.testing.assert_allclose(got[h], np.einsum("t,tcn->cn", e, seg), rtol=2e-4, atol=2e-5)


def test_a_steady_whirl_repeats_between_halves_and_noise_does_not():
    """The repeat test on its own: a line of fixed complex shape over the two halves gives MAC 1;
    independent noise in each half gives what chance gives over 200 coefficients (measured 0.01)."""
    rng = np.random.default_rng(4)
    shape = rng.standard_normal((2, 100)) + 1j * rng.standard_normal((2, 100))
    test = ShapeTest(0.1, 1.0, 100, np.ones(100, np.float32), shape.astype(np.complex64))
    line = np.stack([shape, 0.7 * np.exp(0.4j) * shape])  # the second half weaker, another phase
    assert repeat_mac(line, test) == pytest.approx(1.0, abs=1e-9)
    noise = rng.standard_normal((2, 2, 100)) + 1j * rng.standard_normal((2, 2, 100))
    assert repeat_mac(noise, test) < 0.1 < MIN_REPEAT_MAC
    assert folded(45.2, 60.0) == pytest.approx(14.8) and folded(11.3, 60.0) == 11.3 and folded(56.5, 60.0) == 3.5


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    scene = machine_scene()
    folder = tmp_path_factory.mktemp("machine")
    mask = np.max(np.stack([grown(c, 6) for c in coverage(scene)]), axis=0)
    cv2.imwrite(str(folder / "mask.png"), (mask * 255).astype(np.uint8))
    return scene, write_video(folder / "machine.mp4", scene, "h264-crf23"), folder


def test_a_running_machine_is_an_operating_shape_beside_the_beams_mode(machine, capsys):
    """As a user runs it (a mask round both objects, default settings): the beam's mode and the
    machine's operating shape, nothing else; the machine's harmonics, folded back by the frame rate,
    are named as such. Measured: 11.2997 Hz (−0.003 %), MPC 0.05, MAC 0.936 with the truth, 97.8 % of
    its energy on the block, y 90.1° behind x, |x|/|y| 1.316 (truth 1.333); the beam 2.684 Hz
    (kicked fundamentals read low, issue 20), MAC 0.956."""
    scene, video, folder = machine
    out, report = folder / "modes.exr", folder / "report"
    code = main(
        ["modes", video, "--fps", "60", "--mask", str(folder / "mask.png"), "-o", str(out), "--json"]
        + ["--report", str(report)]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert [m["kind"] for m in summary["modes"]] == ["mode", "operating"]
    modes = read_modes(out).modes
    beam, running = modes
    assert [beam.kind, running.kind] == ["mode", "operating"]  # the mode file says so too
    assert abs(beam.frequency - 2.7) / 2.7 < 0.01 and mac(beam.shape, scene.shapes[0].astype(np.complex64)) >= 0.94
    assert abs(running.frequency - 11.3) / 11.3 < 0.0005 and running.mpc < 0.2
    truth = scene.operating_shapes[0]
    assert mac(running.shape, truth) >= 0.91
    e = (np.abs(running.shape) ** 2).sum(-1)
    block = coverage(scene)[1] > 0
    assert e[block].sum() / e.sum() >= 0.96
    inside = running.shape[coverage(scene)[1] > 0.99]
    inside = inside[np.abs(inside).sum(-1) > 0]
    lag = np.degrees(np.median(np.angle(inside[:, 1] * np.conj(inside[:, 0]))))
    assert abs(lag - scene.machines[0].phase) < 5, lag
    ratio = np.median(np.abs(inside[:, 0])) / np.median(np.abs(inside[:, 1]))
    assert abs(ratio - 0.6 / 0.45) < 0.05, ratio
    assert "operating shape 1: 11.3" in captured.err and "a running machine or a travelling wave" in captured.err
    assert "(a harmonic, folded back by the frame rate)" in captured.err
    with open(report / "candidates.csv") as f:
        verdicts = {row["verdict"] for row in csv.DictReader(f)}
    assert {"mode", "operating"} <= verdicts


def test_an_operating_shape_asked_for_by_frequency_says_so(machine):
    """--freqs takes what is asked without tests, and still says what it is."""
    scene, video, _ = machine
    modes = extract_modes(Plate(video, fps=scene.fps), freqs=[2.7, 11.3]).modeset.modes
    assert [m.kind for m in modes] == ["mode", "operating"]


def test_the_compressor_beside_the_fork_is_an_operating_shape(real_dir):
    """Default settings on the real compressor with its control fork (1000 fps, the whole clip at half
    size): the fork a standing mode on its tines, the compressor's 33.86 Hz line (41 dB over the floor,
    dropped as 'not in phase' before) an operating shape on the machine, and its half-order line
    at 16.94 Hz (SOURCES.md's intensity check sees it on the machine too) on the machine; nothing
    else: the sum and difference of the two lines (65.80 and 2.25 Hz, where both move) are theirs.
    Measured at half size: 31.979 Hz, 100.0 % of its energy on the fork's strip; 33.864 Hz, MPC 0.29,
    99.2 % right of the fork; 16.944 Hz, 95.8 % there."""
    plate = Plate(real_dir / "compressor_with_fork_1000fps.mp4", fps=1000, downscale=2)
    modes = extract_modes(plate).modeset.modes
    assert len(modes) == 3, [m.frequency for m in modes]
    half, fork, running = sorted(modes, key=lambda m: m.frequency)
    assert abs(fork.frequency - 31.97) / 31.97 < 0.003 and fork.kind == "mode"
    assert abs(running.frequency - 33.86) / 33.86 < 0.001 and running.kind == "operating"
    assert abs(half.frequency - 16.94) / 16.94 < 0.003
    for m, cols, share in ((fork, np.s_[:, 30:88], 0.99), (running, np.s_[:, 100:], 0.97), (half, np.s_[:, 100:], 0.9)):
        e = (np.abs(m.shape) ** 2).sum(-1)
        assert e[cols].sum() / e.sum() >= share, (m.frequency, e[cols].sum() / e.sum())


def test_a_lines_harmonic_folded_back_and_its_alternate_frame_beat_are_that_line_seen_again():
    """On the same pixels and well under it: a harmonic above Nyquist where it folds back, and the
    copy at fps/2 − f that a lossy encoder's alternate frames put there; a line elsewhere, or as
    strong, is its own."""
    from vfxmodal.math.peaks import Peak, shadow_of

    gain = np.ones(50, np.float32)
    line_shape = np.zeros((2, 50), np.complex64)
    line_shape[0, :25] = 1.0
    other = np.zeros((2, 50), np.complex64)
    other[1, :25] = 1j * np.linspace(1, 2, 25)  # another shape (MAC 0), on the same pixels

    def test(shape):
        return ShapeTest(0.1, 1.0, 25, gain * (np.abs(shape).sum(0) > 0), shape)

    line = (Peak(11.3, 0, 1.0, kind="operating"), test(line_shape))
    res = 60.0 / 360
    for f, why in (
        (14.8, "4× the 11.3 Hz operating shape on the same pixels (a harmonic, folded back"),
        (18.7, "beating with the encoder's alternate frames (fps/2 − 11.3 Hz"),
    ):
        assert why in shadow_of(Peak(f, 0, 1e-3), test(other), [line], res, fps=60.0)
        assert shadow_of(Peak(f, 0, 0.5), test(other), [line], res, fps=60.0) is None  # 3 dB under: its own
    elsewhere = np.zeros((2, 50), np.complex64)
    elsewhere[1, 25:] = 1.0
    assert shadow_of(Peak(18.7, 0, 1e-3), test(elsewhere), [line], res, fps=60.0) is None
    assert shadow_of(Peak(14.8, 0, 1e-3), test(other), [line], res) is None  # no frame rate: no folding


def test_a_lines_keyframe_sidebands_and_two_lines_products_are_those_lines_seen_again():
    """On the same pixels and well under them: a copy of a line (or of its harmonic) at ± the
    keyframes' rate, and the sum and difference of two lines (the real 64 Hz fork at 500 fps, a
    keyframe every 250 frames: 62.07 beside 64.09 Hz; the compressor's 33.87 Hz beside the fork's
    31.92: 65.80 and 2.25 Hz, where both move); elsewhere, on one of two lines only, as strong,
    without keyframes, or the sum of two overtones of one string, a line is its own."""
    from vfxmodal.math.peaks import Peak, keyframe_rate, shadow_of

    n = 60
    on = np.zeros((2, n), np.complex64)
    on[0, :30] = 1.0
    other = np.zeros((2, n), np.complex64)
    other[1, :30] = 1j * np.linspace(1, 2, 30)  # another shape (MAC 0), on the same pixels
    elsewhere = np.zeros((2, n), np.complex64)
    elsewhere[1, 30:] = 1.0

    def test(shape):
        return ShapeTest(0.99, 0.5, 30, (np.abs(shape).sum(0) > 0).astype(np.float32), shape)

    res = 500 / 1728
    fork = (Peak(64.09, 0, 1.0), test(on))
    for f in (62.07, 66.09, 126.18):
        assert "modulated by the encoder's keyframes" in shadow_of(
            Peak(f, 0, 1e-4), test(other), [fork], res, fps=500.0, keyframes=2.0
        )
        assert shadow_of(Peak(f, 0, 1e-4), test(other), [fork], res, fps=500.0) is None  # no keyframes
        assert shadow_of(Peak(f, 0, 1e-4), test(elsewhere), [fork], res, fps=500.0, keyframes=2.0) is None
    assert "2× the 64.09 Hz" in shadow_of(Peak(126.18, 0, 1e-4), test(other), [fork], res, fps=500.0, keyframes=2.0)
    # 9 dB under a line is within the alternate frames' 10 dB margin: its own; 2× needs 15 dB
    assert shadow_of(Peak(62.07, 0, 0.126), test(other), [fork], res, fps=500.0, keyframes=2.0) is None
    assert shadow_of(Peak(126.18, 0, 0.05), test(other), [fork], res, fps=500.0, keyframes=2.0) is None
    assert shadow_of(Peak(61.2, 0, 1e-4), test(other), [fork], res, fps=500.0, keyframes=2.0) is None  # 3 bins off

    res = 1000 / 3336
    lines = [(Peak(31.924, 0, 0.069), test(on)), (Peak(33.873, 0, 0.0036, kind="operating"), test(on))]
    for f, name in ((65.797, "sum"), (2.248, "difference")):
        why = shadow_of(Peak(f, 0, 4e-5), test(other), lines, res, fps=1000.0)
        assert f"the {name} of the 31.92 and 33.87 Hz lines" in why, why
        assert shadow_of(Peak(f, 0, 4e-5), test(elsewhere), lines, res, fps=1000.0) is None
        apart = [lines[0], (lines[1][0], test(elsewhere))]  # the two lines on different pixels
        assert shadow_of(Peak(f, 0, 4e-5), test(other), apart, res, fps=1000.0) is None
        assert shadow_of(Peak(f, 0, 2e-3), test(other), lines, res, fps=1000.0) is None  # 2.6 dB under
    assert shadow_of(Peak(2.6, 0, 4e-5), test(other), lines, res, fps=1000.0) is None  # 2.2 bins off
    # a string's overtones: its third (5.617 Hz) is the sum of its first two, on the same pixels,
    # 8.8 dB under the weaker, and a mode of its own (the harmonic rule judges it: 3× needs 10 dB)
    string = [(Peak(1.857, 0, 0.09), test(on)), (Peak(3.775, 0, 0.36), test(on))]
    assert shadow_of(Peak(5.617, 0, 0.012), test(other), string, 120 / 720, fps=120.0) is None

    i_frames = np.where(np.arange(1728) % 250 == 0, 1, 3)
    assert keyframe_rate(i_frames, 500.0) == 2.0
    assert keyframe_rate(i_frames[:750], 500.0) is None  # 3 keyframes: under three cycles, no line
    assert keyframe_rate(None, 500.0) is None


def test_motion_that_follows_the_encoders_frame_types_is_told_from_a_mode():
    """cadence_share: an encoder's I BBB P BBB … cadence puts motion at fps/4 that follows each
    frame's place after the last reference frame; a mode 2.4 % from fps/4 (the 64 Hz fork at
    250 fps lies 2.4 % over it) does not follow it, nor does anything where no frame is a B frame;
    the chance level is the places' number over the band's bins."""
    from vfxmodal.math.peaks import CADENCE_OVER_CHANCE, CADENCE_SHARE, cadence_share

    rng = np.random.default_rng(3)
    fps, t = 60.0, 480
    types = np.array([1 if i == 0 else 2 if i % 4 == 0 else 3 for i in range(t)])
    pos = np.array([i % 4 for i in range(t)])
    artefact = np.array([0.0, 0.3, -0.1, 0.2])[pos] * (1 + 0.3 * np.sin(np.arange(t) / 50))
    artefact += 0.05 * rng.standard_normal(t)
    time = np.arange(t) / fps
    f = 0.976 * fps / 4
    mode = np.exp(-0.01 * 2 * np.pi * f * time) * np.sin(2 * np.pi * f * time) + 0.05 * rng.standard_normal(t)
    half = 0.1 * fps / 4
    follows, chance = cadence_share(artefact, types, fps, fps / 4, half)
    resonance, _ = cadence_share(mode, types, fps, f, half)
    assert follows >= 0.8 and resonance < 0.1, (follows, resonance)  # measured 0.89 and 0.07
    assert resonance < max(CADENCE_SHARE, CADENCE_OVER_CHANCE * chance) < follows
    assert abs(chance - 3 / (2.5 * half / (fps / t))) < 1e-9  # 3 places over 30 bins
    assert cadence_share(artefact, np.full(t, 2), fps, fps / 4, half)[0] == 0.0
