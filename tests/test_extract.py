"""End to end on synthetic plates with known modes (noise + lossy MPEG-4)."""

import numpy as np
import pytest

from vfxmodal import Plate, extract_modes
from vfxmodal.modes import mac
from vfxmodal.synthetic import bar_scene, write_sequence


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
    # the two well-excited modes (tip amplitude ≥ 0.6 px) match their true shapes
    for rec, true in list(zip(match(scene, modes), scene.shapes, strict=True))[:2]:
        assert mac(rec.shape[on_bar], true[on_bar]) >= 0.95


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


def test_unresolvable_damping_is_flagged(bar):
    """2 % damping at 2.5 Hz is a 0.1 Hz wide peak; a 5 s clip resolves 0.2 Hz: say so."""
    scene, path = bar
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, freqs=[2.5]).modeset.modes
    assert not modes[0].damping_resolved
    assert isinstance(modes[0].damping, float) and modes[0].damping >= scene.dampings[0]


def test_memory_limit_takes_the_streaming_second_pass(tmp_path):
    """A volume over the limit is decimated for peak picking; shapes still come at full resolution."""
    scene = bar_scene(width=256, height=144, frames=120, modes=[(4.0, 0.02, 0.8)], seed=9)
    path = write_sequence(tmp_path, scene)
    plate = Plate(path, fps=scene.fps)
    one = extract_modes(plate, mask=scene.mask, count=1, sigma=0)
    limit = 0.2 * one.bank.volume.nbytes
    two = extract_modes(plate, mask=scene.mask, count=1, sigma=0, memory_limit=limit)
    assert two.bank.volume.nbytes <= limit and two.bank.grid != two.bank.shape_grid
    assert two.modeset.shape == (144, 256)
    assert two.modeset.modes[0].frequency == pytest.approx(one.modeset.modes[0].frequency, rel=0.005)
    on = scene.mask > 0.5
    assert mac(two.modeset.modes[0].shape[on], one.modeset.modes[0].shape[on]) > 0.999


def test_dis_method_finds_the_same_modes(bar):
    scene, path = bar
    modes = extract_modes(Plate(path, fps=scene.fps), mask=scene.mask, count=3, method="dis").modeset.modes
    half_bin = 0.5 * scene.fps / scene.frames
    for f_true in scene.frequencies:
        assert min(abs(m.frequency - f_true) for m in modes) < max(0.005 * f_true, half_bin)
