"""Real footage from ../shared/data/real (capture rates and known frequencies in its SOURCES.md).

Clips are trimmed to 1000 frames and cropped to the forks' tines to keep the suite short; the
full-length runs are in benchmarks/.
"""

from pathlib import Path

import numpy as np
import pytest

from vfxmodal import Plate, extract_modes

TINES_ROI = "250,20,150,380"  # both tines of the forks, in plate pixels


def tine_motion(shape):
    """Mean x displacement of the left and right tine (ROI coordinates) of a fork mode."""
    return shape[40:340, 45:70, 0].real.mean(), shape[40:340, 95:125, 0].real.mean()


def test_64hz_fork_within_0_3_percent_with_tines_in_antiphase(real_dir):
    plate = Plate(real_dir / "tuningfork_64hz_1000fps.mp4", fps=1000, frames="1-1000", roi=TINES_ROI)
    modes = extract_modes(plate, fmin=20, count=3).modeset.modes
    fund = min(modes, key=lambda m: abs(m.frequency - 64.03))
    assert abs(fund.frequency - 64.03) / 64.03 < 0.003
    assert fund.power == max(m.power for m in modes)  # the fundamental dominates
    left, right = tine_motion(fund.shape)
    assert left * right < 0 and min(abs(left), abs(right)) > 0.2  # opposite and both moving


def test_32hz_fork(real_dir):
    plate = Plate(real_dir / "tuningfork_32hz_1000fps.mp4", fps=1000, frames="1-1000", roi=TINES_ROI)
    modes = extract_modes(plate, fmin=20, count=3).modeset.modes
    fund = max(modes, key=lambda m: m.power)
    assert abs(fund.frequency - 31.97) / 31.97 < 0.003
    left, right = tine_motion(fund.shape)
    assert left * right < 0


def test_aliased_128hz_fork_at_250fps(real_dir):
    """128 Hz filmed at 250 fps is above Nyquist and must appear at 250 − 128 = 122 Hz."""
    plate = Plate(real_dir / "tuningfork_128hz_250fps.mp4", fps=250, roi=TINES_ROI)
    fund = max(extract_modes(plate, fmin=20, count=3).modeset.modes, key=lambda m: m.power)
    assert abs(fund.frequency - 122.08) / 122.08 < 0.005


def string_energy(shape, rows, cols=(140, 190)):
    return float((np.abs(shape[rows[0] : rows[1], cols[0] : cols[1]]) ** 2).sum(-1).mean())


def test_guitar_strings_each_mode_on_its_string(real_dir):
    """Low E (72–92 Hz) and A (100–120 Hz): each mode's shape is concentrated on its own string."""
    mask = np.zeros((192, 432), np.float32)
    mask[30:90, 140:300] = 1  # the strings between bridge and sound hole
    plate = Plate(real_dir / "guitar.mp4", fps=600)
    modes = extract_modes(plate, mask=mask, freqs=[(72, 92), (100, 120)]).modeset.modes
    e = max((m for m in modes if 72 <= m.frequency <= 92), key=lambda m: m.power)
    a = max((m for m in modes if 100 <= m.frequency <= 120), key=lambda m: m.power)
    assert e.frequency == pytest.approx(81.0, abs=1.0) and a.frequency == pytest.approx(108.5, abs=1.0)
    e_rows, a_rows = (38, 52), (54, 64)
    assert string_energy(e.shape, e_rows) > 1.5 * string_energy(e.shape, a_rows)
    assert string_energy(a.shape, a_rows) > 1.5 * string_energy(a.shape, e_rows)


def test_fork_pluck_scene_renders_the_real_fork_with_tines_in_antiphase(real_dir, tmp_path):
    """scenes/fork_pluck.yaml end to end on the real clip: the left tine is pulled left, the right moves right."""
    import OpenEXR

    from vfxmodal.farm import render
    from vfxmodal.shot import load_shot

    scene = Path(__file__).resolve().parents[1] / "scenes" / "fork_pluck.yaml"
    graph = load_shot(scene, variables={"FOOTAGE": str(real_dir), "OUT": str(tmp_path)}, cache_dir=tmp_path / "c")
    result = render(graph, frames=list(range(1001, 1012)))
    assert not result.failed and len(result.written) == 11
    u = OpenEXR.File(str(tmp_path / "fork_pluck.1011.exr"), separate_channels=True).channels()["forward.u"].pixels
    left, right = u[60:300, 298:318].mean(), u[60:300, 348:372].mean()
    assert left < -1.0 and right > 1.0, (left, right)  # 4 px pull on the left tine, the right answers
