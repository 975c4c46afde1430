"""End to end on synthetic plates with known modes (noise + lossy MPEG-4)."""

import numpy as np
import pytest

from vfxmodal import Plate, extract_modes
from vfxmodal.io.synthetic_plates import write_sequence
from vfxmodal.io.volume import DiskVolume
from vfxmodal.math.shapes import mac
from vfxmodal.math.synthetic import _bar_alpha, bar_scene, coverage


def match(scene, modes):
    """For each true mode, the recovered mode nearest in frequency."""
    return [min(modes, key=lambda m: abs(m.frequency - f)) for f in scene.frequencies]


def test_frequencies_and_shapes_of_a_struck_bar(bar):
    scene, path = bar
    analysis = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, count=3)
    modes = analysis.modeset.modes
    assert len(modes) == 3
    half_bin = 0.5 * scene.fps / scene.frames
    on_bar = scene.mask > 0.5
    for f_true, rec in zip(scene.frequencies, match(scene, modes), strict=True):
        assert abs(rec.frequency - f_true) < max(0.005 * f_true, half_bin), (rec.frequency, f_true)
        # unit normalisation: max |φ| inside the mask is 1 px per unit modal coordinate
        assert np.sqrt((np.abs(rec.shape[on_bar]) ** 2).sum(-1)).max() == pytest.approx(1.0, rel=1e-4)
    # the two well-excited modes (tip amplitude ≥ 0.6 px) match their true shapes (measured 0.992, 0.981)
    for rec, true in list(zip(match(scene, modes), scene.shapes, strict=True))[:2]:
        assert mac(rec.shape[on_bar], true[on_bar]) >= 0.975


def test_two_objects_give_modes_on_the_right_object(two_bars):
    scene, path = two_bars
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, count=2).modeset.modes
    for f_true, owner in zip(scene.frequencies, scene.owner, strict=True):
        rec = min(modes, key=lambda m: abs(m.frequency - f_true))
        assert abs(rec.frequency - f_true) < max(0.005 * f_true, 0.5 * scene.fps / scene.frames)
        energy = (np.abs(rec.shape) ** 2).sum(-1)
        regions = [np.abs(np.arange(scene.height) - b.y)[:, None] < 0.2 * scene.height for b in scene.bars]
        share = energy[regions[owner].repeat(scene.width, 1)].sum() / sum(
            energy[r.repeat(scene.width, 1)].sum() for r in regions
        )
        assert share > 0.9, (f_true, share)


def test_damping_of_a_long_decay(tmp_path):
    """Damping from the half-power width when the clip resolves the peak: within 10 % of ξ.

    Lossless frames: MPEG-4's 12-frame GOP modulates a small plate enough to widen peaks by ~30 %.
    """
    scene = bar_scene(width=192, height=108, frames=900, modes=[(3.0, 0.03, 0.8), (8.0, 0.02, 0.6)], seed=5)
    path = write_sequence(tmp_path, scene)
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, count=2).modeset.modes
    for rec, xi in zip(match(scene, modes), scene.dampings, strict=True):
        assert rec.damping_resolved
        assert rec.damping == pytest.approx(xi, rel=0.1)


def test_damping_of_a_short_struck_clip_comes_from_its_decay(bar):
    """2 % damping at 2.5 Hz is a 0.1 Hz wide peak that a 5 s clip (0.2 Hz bins) cannot resolve, but the
    free decay is plain in the time domain: the envelope fit measures it, with an honest error."""
    scene, path = bar
    (mode,) = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, freqs=[2.5]).modeset.modes
    assert mode.damping_resolved
    assert abs(mode.damping - scene.dampings[0]) < 2.5 * mode.damping_error  # measured 0.0233 ± 0.0030
    assert mode.damping == pytest.approx(scene.dampings[0], rel=0.25)


def test_a_volume_over_the_memory_limit_is_kept_on_disk_with_the_same_result(tmp_path):
    """Over the limit the volume goes to a file (one pass over the plate, memory bounded by a block),
    and every mode (frequency, damping, shape) is the one the in-memory volume gives, bit for bit."""
    scene = bar_scene(width=256, height=144, frames=120, modes=[(4.0, 0.02, 0.8)], seed=9)
    path = write_sequence(tmp_path, scene)
    plate = Plate(path, fps=scene.fps)
    one = extract_modes(plate, mask=scene.mask, count=1, sigma=0)
    assert isinstance(one.bank.volume, np.ndarray)
    two = extract_modes(plate, mask=scene.mask, count=1, sigma=0, memory_limit=0.2 * one.bank.volume.nbytes)
    assert isinstance(two.bank.volume, DiskVolume) and two.bank.volume.shape == one.bank.volume.shape
    assert np.array_equal(np.asarray(two.bank.volume), one.bank.volume)
    (a,), (b,) = one.modeset.modes, two.modeset.modes
    assert (a.frequency, a.damping) == (b.frequency, b.damping) and np.array_equal(a.shape, b.shape)
    assert abs(a.frequency - 4.0) < 0.5 * scene.fps / scene.frames


def test_dis_method_finds_the_same_modes(bar):
    scene, path = bar
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, count=3, method="dis").modeset.modes
    half_bin = 0.5 * scene.fps / scene.frames
    for f_true in scene.frequencies:
        assert min(abs(m.frequency - f_true) for m in modes) < max(0.005 * f_true, half_bin)


def _bar_masks(scene):
    yy, xx = np.mgrid[0 : scene.height, 0 : scene.width].astype(float)
    return [_bar_alpha(xx, yy, bar) > 0.5 for bar in scene.bars]


# measured on these plates (error %, bins; MAC on the bar; share of energy on the pixels the own bar covers
# / on pixels no bar covers), the shapes at full resolution (vfxmodal.math.object_shapes):
#   kicked bar  2.2 Hz −1.05 %, −0.21 bin, 0.994 | 6.1 Hz −0.47 %, 0.943 | 10.8 Hz +0.26 %, 0.897 | own 1, off 0
#   two bars    1.9 Hz −0.53 %, −0.10 bin, 0.987 | 5.3 Hz −0.95 %, 0.963 | 2.6 Hz −0.53 %, 0.848 | own 1, off 0
# (the shapes smoothed over σ before: 0.992 0.931 0.889 | 0.997 0.963 0.885)
KICKED_MAC = {2.2: 0.99, 6.1: 0.93, 10.8: 0.885, 1.9: 0.98, 5.3: 0.955, 2.6: 0.835}


@pytest.mark.parametrize("plate", ["kicked_bar", "kicked_two_bars"])
def test_kicked_objects_under_h264_every_mode_and_nothing_else(plate, request):
    """Ambient random kicks, textured background, H.264: every true mode found with default settings and
    no other; frequencies within 0.5 % / 0.2 bin or, where the kicks make that impossible, within
    2.5 reported standard errors (each under 2 %); shapes on their own bar and nowhere else."""
    scene, path = request.getfixturevalue(plate)
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask).modeset.modes
    assert len(modes) == len(scene.frequencies), [m.frequency for m in modes]
    bars = _bar_masks(scene)
    covered = [c > 0 for c in coverage(scene)]  # every pixel a bar covers, its anti-aliased edge too
    off = ~np.any(covered, axis=0)
    bin_hz = scene.fps / scene.frames
    for f_true, true, owner in zip(scene.frequencies, scene.shapes, scene.owner, strict=True):
        rec = min(modes, key=lambda m: abs(m.frequency - f_true))
        err = abs(rec.frequency - f_true)
        assert rec.frequency_error < 0.02 * f_true  # measured: at most 1.84 % (2.2 Hz, kicked)
        assert err <= max(0.005 * f_true, 0.2 * bin_hz, 2.5 * rec.frequency_error), (f_true, rec.frequency)
        assert err < 0.012 * f_true  # measured: at most 1.05 %
        assert rec.mpc > 0.95
        own = bars[owner]
        assert mac(rec.shape[own], true[own]) >= KICKED_MAC[f_true], (f_true, mac(rec.shape[own], true[own]))
        energy = (np.abs(rec.shape) ** 2).sum(-1)
        assert energy[covered[owner]].sum() >= 0.999 * energy.sum()
        assert energy[off].sum() <= 0.001 * energy.sum()


def test_a_weak_mode_20_db_under_its_neighbour_is_found(kicked_two_bars):
    scene, path = kicked_two_bars
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask).modeset.modes
    weak = min(modes, key=lambda m: abs(m.frequency - 2.6))
    strong = max(modes, key=lambda m: m.power)
    assert abs(weak.frequency - 2.6) < 0.02 and 10 * np.log10(strong.power / weak.power) > 20  # measured 21 dB


def test_count_one_gives_the_strongest_mode(kicked_bar):
    scene, path = kicked_bar
    (mode,) = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, count=1).modeset.modes
    assert abs(mode.frequency - 2.2) < 0.03  # the fundamental, not the most prominent peak


def test_ranges_take_the_strongest_peak_inside_each(bar):
    scene, path = bar
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, freqs=[(1.5, 4.0), (9.0, 13.0)]).modeset.modes
    assert [round(m.frequency, 1) for m in modes] == [2.5, 11.0]


def test_a_still_plate_has_no_modes(tmp_path):
    """Sensor noise over a textured still frame is not a mode of anything: one clear error, no mode file."""
    import cv2

    from vfxmodal.errors import SelectionError
    from vfxmodal.math.synthetic import band_limited_texture

    rng = np.random.default_rng(0)
    tex = 0.5 + 0.15 * band_limited_texture((108, 192), rng)
    for i in range(120):
        frame = np.clip(tex + 0.004 * rng.standard_normal(tex.shape), 0, 1)
        cv2.imwrite(str(tmp_path / f"s.{1001 + i:04d}.png"), (frame * 255).astype(np.uint8))
    with pytest.raises(SelectionError, match="no mode found"):
        extract_modes(Plate(str(tmp_path / "s.####.png"), fps=60))
