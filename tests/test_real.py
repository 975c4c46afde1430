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


def border_density(shape, edges="tblr", width=8):
    """Energy density of a shape in the outer ``width`` px of the given edges, over its frame average."""
    e = (np.abs(shape) ** 2).sum(-1)
    band = np.zeros(e.shape, bool)
    for side in edges:
        band[{"t": np.s_[:width], "b": np.s_[-width:], "l": np.s_[:, :width], "r": np.s_[:, -width:]}[side]] = True
    return float(e[band].mean() / e.mean())


def test_64hz_fork_within_0_3_percent_with_tines_in_antiphase(real_dir):
    plate = Plate(real_dir / "tuningfork_64hz_1000fps.mp4", fps=1000, frame_range="1-1000", roi=TINES_ROI)
    modes = extract_modes(plate, fmin=20, count=3).modeset.modes
    fund = min(modes, key=lambda m: abs(m.frequency - 64.03))
    assert abs(fund.frequency - 64.03) / 64.03 < 0.0005  # measured 64.038 Hz (0.01 %)
    # the 128 and 192 Hz harmonics and the tines' 436 Hz line repeat the fundamental's shape: not modes
    assert len(modes) == 1
    assert border_density(fund.shape) < 0.7  # measured 0.62
    assert fund.power == max(m.power for m in modes)  # the fundamental dominates
    left, right = tine_motion(fund.shape)
    assert left * right < 0 and min(abs(left), abs(right)) > 0.2  # opposite and both moving


def test_32hz_fork(real_dir):
    plate = Plate(real_dir / "tuningfork_32hz_1000fps.mp4", fps=1000, frame_range="1-1000", roi=TINES_ROI)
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


def test_guitar_strings_found_with_default_settings(real_dir):
    """No mask, no frequency list: the E, A and D strings are the modes between 60 and 200 Hz (the E
    string's 162 Hz harmonic is not), and each sits on its own string, away from the frame's edges."""
    plate = Plate(real_dir / "guitar.mp4", fps=600)
    modes = extract_modes(plate, fmin=60, fmax=200).modeset.modes
    assert [m.frequency for m in modes] == pytest.approx([81.0, 108.5, 143.2], abs=1.0)  # measured 81.0/108.1/142.8
    e, a, d = modes
    e_rows, a_rows, d_rows = (38, 52), (54, 64), (70, 80)
    # between bridge and sound hole (measured: E 0.54 vs A 0.17 and D 0; A 0.022 vs E 0 and D 0.0027)
    assert string_energy(e.shape, e_rows) > 2 * max(string_energy(e.shape, a_rows), string_energy(e.shape, d_rows))
    assert string_energy(a.shape, a_rows) > 2 * max(string_energy(a.shape, e_rows), string_energy(a.shape, d_rows))
    for m in modes:
        assert m.mpc > 0.95
        # top, bottom and bridge side: the strings leave the frame on the right, where they do move
        assert border_density(m.shape, "tbl") < 0.05, (m.frequency, border_density(m.shape, "tbl"))  # measured ≤ 0.0004
    # on each string's own line between bridge and sound hole the motion is across the string, and on
    # that string: energy across / along (measured 582, 427, 1161; 0.28 and 0.95 before) and own string
    # / the others (measured 9053, 109, 3308)
    normal = np.array([-0.165, 0.986])  # the strings run 9.5° down to the right
    for m, (r0, r1) in zip(modes, (e_rows, a_rows, d_rows), strict=True):
        energy = (np.abs(m.shape) ** 2).sum(-1)
        cols = np.arange(140, 190)
        line = r0 + np.argmax(energy[r0:r1, 140:190], axis=0)  # the string's own row in each column
        v = np.concatenate([m.shape[line + d, cols] for d in (-1, 0, 1)])
        across = (np.abs(v @ normal) ** 2).sum()
        along = (np.abs(v @ np.array([-normal[1], normal[0]])) ** 2).sum()
        assert across >= 50 * along, (m.frequency, across / along)
        others = [string_energy(m.shape, r) for r in (e_rows, a_rows, d_rows) if r != (r0, r1)]
        assert string_energy(m.shape, (r0, r1)) >= 20 * max(others), m.frequency


def test_guitar_ranges_take_the_strongest_peak_in_each(real_dir):
    plate = Plate(real_dir / "guitar.mp4", fps=600)
    modes = extract_modes(plate, freqs=[(76, 86), (103, 114), (137, 149)]).modeset.modes
    assert [m.frequency for m in modes] == pytest.approx([81.0, 108.5, 143.2], abs=1.0)


def test_drum_membrane_with_default_settings(real_dir):
    plate = Plate(real_dir / "drum.mp4", fps=1900)
    modes = extract_modes(plate).modeset.modes
    assert min(abs(m.frequency - 77.0) for m in modes) < 1.2  # measured 76.0 Hz (SOURCES: 77.0 at 4.2 Hz bins)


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


@pytest.fixture(scope="module")
def fork_cache(tmp_path_factory):
    """One analysis cache for the fork_pluck scene's tests (the README's walk renders the same shot)."""
    return tmp_path_factory.mktemp("fork_cache")


def test_fork_pluck_scene_renders_the_real_fork_with_tines_in_antiphase(real_dir, tmp_path, fork_cache):
    """scenes/fork_pluck.yaml end to end on the real clip: the left tine is pulled left, the right moves right."""
    import OpenEXR

    from vfxmodal.graph.render_loop import render
    from vfxmodal.graph.shot import load_shot

    scene = Path(__file__).resolve().parents[1] / "scenes" / "fork_pluck.yaml"
    graph = load_shot(scene, variables={"FOOTAGE": str(real_dir), "OUT": str(tmp_path)}, cache_dir=fork_cache)
    result = render(graph, frames=list(range(1001, 1012)))
    assert not result.failed and len(result.written) == 11
    ch = OpenEXR.File(str(tmp_path / "fork_pluck.1011.exr"), separate_channels=True).channels()
    u = ch["displacement.x"].pixels
    left, right = u[60:300, 298:318].mean(), u[60:300, 348:372].mean()
    assert left < -1.0 and right > 1.0, (left, right)  # 4 px pull on the left tine, the right answers
    # no ghost: where the pulled tines left their place at rest, the comp shows the backdrop, not the
    # filmed tine (the share of the tine's darkness there: measured 0.8 %, p90 4 %; 14 %, p90 43 % when
    # the live plate lay under the element)
    plate = Plate(real_dir / "tuningfork_64hz_1000fps.mp4", fps=1000)
    rest, live = plate.read_linear_rgb(1).mean(-1), plate.read_linear_rgb(11)
    at_rest = OpenEXR.File(str(tmp_path / "fork_pluck.1001.exr"), separate_channels=True).channels()["matte.A"].pixels
    tines = np.zeros(rest.shape, bool)
    tines[:, 250:400] = rest[:, 250:400] < np.median(rest) - 0.08
    left_behind = tines & (at_rest > 0.5) & (ch["matte.A"].pixels < 0.01)
    backdrop, tine = np.median(rest[:, 250:400][~tines[:, 250:400]]), np.median(rest[tines])
    comp = np.dstack([ch[c].pixels for c in "RGB"]).astype(np.float32)
    ghost = (backdrop - comp.mean(-1)[left_behind]) / (backdrop - tine)
    assert left_behind.sum() > 200 and ghost.mean() < 0.03 and np.percentile(ghost, 90) < 0.08, ghost.mean()
    # and beyond the object's reach the comp is the live plate (within half-float rounding)
    import cv2

    reach = cv2.dilate(((at_rest > 0) | (ch["matte.A"].pixels > 0)).astype(np.uint8), np.ones((15, 15), np.uint8))
    assert np.abs(comp - live)[reach == 0].max() < 2 / 255


def test_the_whole_64hz_fork_frame_at_500fps_has_one_mode_on_the_tines(real_dir):
    """The whole frame, all 1728 frames: beside the 128 Hz harmonic a broad bump (124.6 Hz, ξ 0.03,
    its fitted frequency wandering ±0.56 Hz, shapes scattered off the fork) must not pass as a mode."""
    plate = Plate(real_dir / "tuningfork_64hz_500fps.mp4", fps=500)
    modes = extract_modes(plate, fmin=20, count=3).modeset.modes
    assert len(modes) == 1
    assert abs(modes[0].frequency - 64.03) / 64.03 < 0.0005  # measured 64.04 Hz
    e = (np.abs(modes[0].shape) ** 2).sum(-1)
    x, y, w, h = (int(v) for v in TINES_ROI.split(","))
    assert e[y : y + h, x : x + w].sum() / e.sum() > 0.99  # on the tines (measured 0.998; 0.67 smoothed over σ)
    # a 4 px pull on the top of the left tine moves nothing beyond the tines: the share of the frame more
    # than 20 px from them that moves by over 0.05 px (measured 1.50 %; 57 % on the 32 Hz fork before)
    rest = next(plate.iter_luma())
    tines = np.zeros(rest.shape, bool)
    tines[:, 250:400] = rest[:, 250:400] < np.median(rest) - 0.08  # the tines are darker than the backdrop
    import cv2

    near = cv2.dilate(tines.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (41, 41))) > 0
    mag = np.sqrt(e)
    moved = mag * 4 / mag[60:100, 295:320].max() > 0.05
    print(f"moving beyond the tines: {100 * moved[~near].sum() / moved.size:.2f} % of the frame")
    assert moved[~near].sum() <= 0.025 * moved.size
    left, right = tine_motion(modes[0].shape[y : y + h, x : x + w])
    assert left * right < 0  # in antiphase


def test_the_fork_s_matte_holds_no_flickering_background(real_dir):
    """The whole 64 Hz fork frame at 250 fps, no mask: the matte is the fork. Its flat blue backdrop
    has blocks that brighten and darken with the encoder's rate control at the fork's frequency,
    significantly, but a region that flat (rms gradient under two code values a pixel) cannot show
    a motion; before the texture test the matte held ten such specks, 1041 px more than 20 px from
    the tines (measured 0 now)."""
    import cv2

    plate = Plate(real_dir / "tuningfork_64hz_250fps.mp4", fps=250)
    modes = extract_modes(plate, fmin=20, count=3).modeset
    assert [round(m.frequency, 1) for m in modes.modes] == [64.0]
    rest = next(plate.iter_luma())
    tines = np.zeros(rest.shape, bool)
    tines[:, 250:400] = rest[:, 250:400] < np.median(rest) - 0.08  # the tines are darker than the backdrop
    near = cv2.dilate(tines.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (41, 41))) > 0
    matte = modes.objects > 0
    assert (matte & ~near).sum() == 0
    assert (matte & tines).sum() >= 0.8 * tines.sum()  # and it still covers the tines (measured 0.85)


def test_the_readmes_blocks_run_as_written_in_order(real_dir, tmp_path, fork_cache):
    """Every shell block of the README after the install, in one shell, as a new user pastes them
    (the install blocks are the venv this suite runs in; the viewer serves until stopped and the
    scale-out block needs a cluster). The shot block ends in a preview of the frames it rendered."""
    import os
    import re
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    blocks = re.findall(r"```sh\n(.*?)```", (root / "README.md").read_text(), re.S)
    install = [b for b in blocks if "python3 -m venv" in b]
    assert install and ". .venv/bin/activate" in install[0]  # the blocks after it run bare `vfxmodal`
    later = [b for b in blocks if b not in install]
    assert all(".venv/bin/" not in b for b in later)
    assert all("pip install -e " in line for b in later for line in b.splitlines() if "pip install" in line)
    runnable = [b for b in later if "vfxmodal view" not in b and "--scheduler" not in b]
    assert len(runnable) >= 2 and any("vfxmodal preview" in b for b in runnable)
    # the checkout beside the real clips, as ../shared/data/real is beside the project's
    (tmp_path / "shared" / "data").mkdir(parents=True)
    (tmp_path / "shared" / "data" / "real").symlink_to(real_dir)
    work = tmp_path / "work"
    work.mkdir()
    (work / "scenes").symlink_to(root / "scenes")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}", VFXMODAL_CACHE=str(fork_cache))
    script = "set -euo pipefail\n" + "\n".join(runnable)
    res = subprocess.run(["bash", "-c", script], cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (work / "fork_modes.exr").exists() and (work / "fork_modes.matte.png").exists()
    assert len(list((work / "renders").glob("fork_pluck.*.exr"))) == 24
    assert (work / "renders" / "fork_pluck.mp4").stat().st_size > 10_000 and (
        work / "renders" / "fork_motion.png"
    ).exists()


def test_fork_continue_scene_rings_on_past_the_analysed_frames_as_the_real_tines_do(real_dir, tmp_path, fork_cache):
    """scenes/fork_continue.yaml: measured on plate frames 1-1000 alone, the tines continued over the
    next 32 frames (two cycles) are the real frames' on the tines' box, without a seam at the last
    analysed frame."""
    import OpenEXR

    from vfxmodal.graph.render_loop import render
    from vfxmodal.graph.shot import load_shot
    from vfxmodal.math.colour import linear_to_srgb

    scene = Path(__file__).resolve().parents[1] / "scenes" / "fork_continue.yaml"
    frames = list(range(1993, 2033))  # 8 analysed frames, then 32 continued (plate frames 1001-1032)
    graph = load_shot(scene, variables={"FOOTAGE": str(real_dir), "OUT": str(tmp_path)}, cache_dir=fork_cache)
    assert not render(graph, frames=frames).failed
    plate = Plate(real_dir / "tuningfork_64hz_1000fps.mp4", fps=1000, frame_range="993-1032")
    filmed = np.stack([f for f in plate.iter_luma()])
    luma = np.array([0.2126, 0.7152, 0.0722], np.float32)
    rendered = []
    for f in frames:
        ch = OpenEXR.File(str(tmp_path / f"fork_continue.{f}.exr"), separate_channels=True).channels()
        rendered.append(
            np.clip(linear_to_srgb(np.dstack([ch[c].pixels for c in "RGB"]).astype(np.float32)), 0, 1) @ luma
        )
    rendered = np.stack(rendered)
    y0, y1, x0, x1 = 40, 220, 240, 400  # the tines' box
    psnr = 10 * np.log10(1 / ((rendered - filmed)[8:, y0:y1, x0:x1] ** 2).mean(axis=(1, 2)))
    tine, real = _tine_centre(rendered[:, 80, 262:342]), _tine_centre(filmed[:, 80, 262:342])
    corr = float(np.corrcoef(tine[8:], real[8:])[0, 1])
    wave = np.exp(-2j * np.pi * 64.03 * np.arange(32) / 1000)  # the tines' 64 Hz motion over the 32 frames
    amp = [2 * abs(np.mean((x[8:] - x[8:].mean()) * wave)) for x in (tine, real)]
    print(
        f"continued: PSNR worst {psnr.min():.1f} dB, median {np.median(psnr):.1f} dB; the left tine's 64 Hz "
        f"amplitude {amp[0]:.3f} px (filmed {amp[1]:.3f}), correlation {corr:.3f}"
    )
    # measured (2026-12-22): worst 35.7 dB, median 38.0 dB; amplitude 1.037 px, filmed 1.116 (0.93: near
    # its top the tine's shape is 7-9 % low against its middle, issue 19), correlation 0.991
    assert psnr.min() > 34.5 and np.median(psnr) > 37
    assert 0.9 < amp[0] / amp[1] < 1.1 and corr > 0.98
    steps = np.abs(np.diff(tine))
    assert steps[7] < 1.5 * max(steps[:7].max(), steps[8:15].max())  # no seam between 2000 and 2001


def test_the_cranes_slow_sway_is_pointed_to_not_passed_over_in_silence(real_dir, tmp_path, capsys):
    """A crane swaying at about 0.2 Hz for two cycles (24 fps, 215 frames, bins of 0.112 Hz): too few
    cycles to tell from drift, so no mode, but the error and the report say where the motion is and
    how to take it, and taking it so gives 0.246 ± 0.032 Hz (PBMM's band for it: 0.2–0.25 Hz)."""
    from vfxmodal.app.cli import main

    crane = str(real_dir / "crane_crop.mp4")
    report = tmp_path / "report"
    code = main(["modes", crane, "--fps", "24", "-o", str(tmp_path / "m.exr"), "--report", str(report)])
    err = capsys.readouterr().err
    assert code == 2
    hint = "slow motion under 3 cycles in the clip (below 0.335 Hz) rises 12.5 dB over the floor"
    assert hint in [line for line in err.splitlines() if "error:" in line][0]
    assert "--freqs 0.0558-0.335" in err and hint in (report / "candidates.csv").read_text()
    (mode,) = extract_modes(Plate(crane, fps=24), freqs=[(0.0558, 0.335)]).modeset.modes
    assert 0.204 - 0.112 < mode.frequency < 0.25 + 0.112 and mode.frequency_error < 0.05


def _tine_centre(rows: np.ndarray) -> np.ndarray:
    """x of a dark tine in each row (F, W) of luma: the centroid of its darkness under the backdrop."""
    dark = np.clip(np.median(rows, axis=1, keepdims=True) - rows - 0.05, 0, None)
    return (dark * np.arange(rows.shape[1])).sum(1) / dark.sum(1)


def test_fork_magnify_scene_magnifies_the_filmed_tines_ten_times(real_dir, tmp_path, fork_cache):
    """scenes/fork_magnify.yaml on the real clip: at gain 1 the render is the filmed plate on the tines;
    at gain 10 a tine, located in the rendered frames themselves, swings ten times as far as in the
    filmed frames."""
    import OpenEXR

    from vfxmodal.graph.render_loop import render
    from vfxmodal.graph.shot import load_shot
    from vfxmodal.math.colour import linear_to_srgb

    scene = Path(__file__).resolve().parents[1] / "scenes" / "fork_magnify.yaml"
    frames = list(range(1001, 1033))  # two cycles of 64 Hz at 1000 fps
    plate = Plate(real_dir / "tuningfork_64hz_1000fps.mp4", fps=1000, frame_range="1-32")
    filmed = np.stack([f for f in plate.iter_luma()])
    y0, y1, x0, x1 = 40, 220, 240, 400  # the tines' box
    luma = np.array([0.2126, 0.7152, 0.0722], np.float32)
    swings = {}
    for gain in (1, 10):
        out = tmp_path / f"g{gain}"
        graph = load_shot(
            scene,
            variables={"FOOTAGE": str(real_dir), "OUT": str(out)},
            sets=[f"motion.gain={gain}"],
            cache_dir=fork_cache,
        )
        assert not render(graph, frames=frames).failed
        rendered = []
        for f in frames:
            ch = OpenEXR.File(str(out / f"fork_magnify.{f}.exr"), separate_channels=True).channels()
            rgb = np.dstack([ch[c].pixels for c in "RGB"]).astype(np.float32)
            rendered.append(np.clip(linear_to_srgb(rgb), 0, 1) @ luma)
        rendered = np.stack(rendered)
        if gain == 1:
            mse = ((rendered - filmed)[:, y0:y1, x0:x1] ** 2).mean(axis=(1, 2))
            psnr = 10 * np.log10(1 / mse)
            print(f"x1 against the filmed plate on the tines: worst {psnr.min():.1f}, median {np.median(psnr):.1f} dB")
            # measured on the colour frames: worst 36.5 dB, median 40.0 dB (2026-12-22; 31.0 and 35.6 dB
            # before the modal filter compared the plate with the shapes as the flow measures them)
            assert psnr.min() > 35.5 and np.median(psnr) > 39, psnr
        swings[gain] = np.ptp(_tine_centre(rendered[:, 80, 262:342]))  # the left tine, near its top
    film = np.ptp(_tine_centre(filmed[:, 80, 262:342]))
    print(f"the left tine swings {film:.2f} px as filmed, {swings[1]:.2f} px at x1, {swings[10]:.2f} px at x10")
    # measured 2.22 px filmed, 2.29 at x1, 23.2 at x10 (2026-12-22): the render at x10 moves the tine
    # 10.1 times its x1 motion, and at x1 the tine's top moves 3 % more than filmed (29 % more, 2.87 px,
    # when the modal filter compared the plate's displacements with the shapes through the contrast
    # filter alone, which leaves out how the flow reads a dark tine's moving edges over its bands'
    # width: the coordinate read 1.4 times too large)
    assert 9.6 < swings[10] / swings[1] < 10.6
    assert 0.95 < swings[1] / film < 1.12
