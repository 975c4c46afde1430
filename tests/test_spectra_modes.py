import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.io.volume import DiskVolume
from vfxmodal.math import spectra
from vfxmodal.math.modal_fit import fit_mode
from vfxmodal.math.peaks import parse_frequency_list
from vfxmodal.math.shapes import mac, normalize_shape, phase_collinearity, rotate_to_real
from vfxmodal.math.simulate import simulate
from vfxmodal.math.spectra import detection_spectrum, dft_at, dft_matrix, frequency_axis, power_spectrum


def test_sinusoid_amplitude_reads_in_pixels():
    """A 0.3 px sinusoid at an arbitrary frequency reads |φ| = 0.3 px and power 0.09 px² at its peak."""
    fps, t = 100.0, 400
    f0 = 12.37
    n = np.arange(t)
    vol = np.zeros((t, 2, 3), np.float32)
    vol[:, 1, :] = 0.3 * np.cos(2 * np.pi * f0 * n / fps + 0.4)[:, None] + 5.0  # offset: mean removal
    phi = dft_at(vol.reshape(t, -1), np.array([f0]), fps).reshape(2, 3)
    assert np.allclose(np.abs(phi[1]), 0.3, rtol=0.01)
    assert np.abs(phi[0]).max() < 1e-4
    vol[:, 1, :] = 0.3 * np.cos(2 * np.pi * 12.5 * n / fps + 0.4)[:, None]  # on a bin: no scalloping
    power = power_spectrum(vol, np.ones(3))
    k = int(np.argmax(power))
    assert frequency_axis(t, fps)[k] == pytest.approx(12.5)
    assert power[k] == pytest.approx(0.09, rel=0.01)


def test_dft_at_streams_frames_and_reads_a_disk_volume_alike(monkeypatch):
    """dft_at sums block by block over the frames: the same spectra whatever the block size, from an
    array or from a DiskVolume, and equal to the direct windowed DFT."""
    rng = np.random.default_rng(0)
    vol = rng.standard_normal((333, 2, 25)).astype(np.float32)
    freqs = np.array([3.3, 17.0, 41.25])
    whole = dft_at(vol, freqs, 100.0)
    assert whole.shape == (3, 2, 25)
    x = vol.reshape(333, -1).astype(np.float64)
    direct = dft_matrix(freqs, 333, 100.0) @ (x - x.mean(axis=0))
    assert np.allclose(whole.reshape(3, -1), direct, atol=1e-5)
    disk = DiskVolume.create(vol.shape)
    for i in range(0, 333, 100):
        disk[i : i + 100] = vol[i : i + 100]
    monkeypatch.setattr(spectra, "FRAME_BLOCK_BYTES", 7 * 50 * 4)  # 7 frames a block
    assert np.allclose(dft_at(disk, freqs, 100.0), whole, atol=1e-5)


def test_detection_spectrum_finds_a_weak_mode_beside_a_strong_one_elsewhere():
    """A mode 20 dB under a strong one, on its own 2 % of the pixels, stands out of the detection spectrum
    as far as the strong one does, though it is invisible in the mask's mean power."""
    rng = np.random.default_rng(3)
    t, n, fps = 600, 5000, 60.0
    k = np.arange(t)[:, None]
    vol = 0.02 * rng.standard_normal((t, 2, n)).astype(np.float32)
    vol[:, 1, :100] += 1.0 * np.sin(2 * np.pi * 1.9 * k / fps)
    vol[:, 1, 100:200] += 0.1 * np.sin(2 * np.pi * 2.6 * k / fps + 1.0)  # 20 dB weaker
    f = frequency_axis(t, fps)
    snr, _ = detection_spectrum(vol, np.ones(n))
    db = 10 * np.log10(snr)
    strong, weak = db[np.argmin(abs(f - 1.9))], db[np.argmin(abs(f - 2.6))]
    floor = np.median(db)
    assert strong - floor > 30 and weak - floor > 20, (strong, weak, floor)  # measured: 32.6 and 22.7 dB
    mean = power_spectrum(vol, np.ones(n))
    assert mean[np.argmin(abs(f - 2.6))] < 0.013 * mean[np.argmin(abs(f - 1.9))]  # measured: 0.0117 (−19.3 dB)


def test_phase_collinearity_tells_a_standing_mode_from_noise():
    rng = np.random.default_rng(0)
    real = rng.standard_normal((2, 500))
    assert phase_collinearity(real * np.exp(0.7j)) == pytest.approx(1.0)
    assert phase_collinearity(real * np.exp(0.7j) + 0.05 * rng.standard_normal((2, 500))) > 0.99
    noise = rng.standard_normal((2, 500)) + 1j * rng.standard_normal((2, 500))
    assert phase_collinearity(noise) < 0.05


def test_modal_fit_of_a_free_decay_reads_frequency_and_damping():
    """A struck mode (one impulse, then free decay) with sensor noise: the pole fit gives the frequency
    to 0.05 % and the damping to 5 % from the envelope, far below the 0.2 Hz bin of the 5 s clip."""
    fps, t = 60.0, 300
    forces = np.zeros((t, 1))
    forces[0] = fps
    q = simulate(np.array([3.07]), np.array([0.02]), forces, 1 / fps)[:, 0, 0]
    q += 0.01 * q.std() * np.random.default_rng(1).standard_normal(t)
    fit = fit_mode(q, fps, 3.0, 0.6)
    assert fit.method == "free decay" and fit.damping_resolved
    assert fit.frequency == pytest.approx(3.07, rel=5e-4)  # measured: 1e-4
    assert fit.damping == pytest.approx(0.02, rel=0.05)  # measured: 1.5 %
    assert fit.frequency_error < 0.01


def test_a_few_cycle_free_decay_reads_its_frequency_without_the_pull_of_dc():
    """Three to five cycles of a struck mode in the clip: the band its pole is read in stays clear of
    DC, where the mode's own negative-frequency image and drift pulled it low (with the band fit_band
    gives, 3.6 cycles of 0.455 Hz read 2 % low, −3.1 to −0.5 % over 20 phases)."""
    from vfxmodal.math.object_shapes import fit_band

    fps = 60.0
    rng = np.random.default_rng(0)
    for f0, t in ((0.455, 469), (0.6278, 332), (0.9118, 264)):
        time = np.arange(t) / fps
        errors = []
        for _ in range(20):
            q = np.exp(-0.013 * 2 * np.pi * f0 * time) * np.cos(2 * np.pi * f0 * time + rng.uniform(0, 2 * np.pi))
            q += 0.01 * rng.standard_normal(t)
            fit = fit_mode(q, fps, f0, fit_band(np.array([f0]), 0, fps / t))
            errors.append(fit.frequency / f0 - 1)
        assert np.max(np.abs(errors)) < 0.005, (f0, errors)  # measured: at most 0.26, 0.34, 0.25 %
        assert abs(np.median(errors)) < 0.001, (f0, np.median(errors))  # measured: −0.03, −0.02, −0.03 %


def test_modal_fit_under_random_kicks_is_honest_about_its_uncertainty():
    """Kicked at random, a mode's frequency is only known to its statistical limit: over 20 clips the
    error stays within 2.5 reported standard errors, and the damping of a 10 s clip is never claimed
    resolved below the truth."""
    fps, t, f0, zeta = 60.0, 600, 2.6, 0.01
    worst = 0.0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        forces = 0.05 * rng.standard_normal((t, 1)) + (rng.random((t, 1)) < 1 / fps) * rng.standard_normal((t, 1)) * fps
        q = simulate(np.array([f0]), np.array([zeta]), forces, 1 / fps)[:, 0, 0]
        fit = fit_mode(q, fps, f0 * 1.02, 0.5)
        worst = max(worst, abs(fit.frequency - f0) / fit.frequency_error)
        assert fit.frequency_error < 0.03 * f0  # measured: at most 2.3 %
        if not fit.damping_resolved:
            assert fit.damping >= zeta  # an upper bound is an upper bound
    assert worst < 2.6, worst  # measured: 2.36


def test_rotation_recovers_a_real_shape_and_normalises():
    rng = np.random.default_rng(1)
    real = rng.standard_normal((20, 30, 2)).astype(np.float32)
    noisy = (real + 0.01 * rng.standard_normal(real.shape)) * np.exp(1j * 2.1)
    rot = rotate_to_real(noisy.astype(np.complex64))
    assert np.abs(rot.imag).max() < 0.05 * np.abs(rot.real).max()
    assert mac(rot.real, real) > 0.999
    norm, _ = normalize_shape(rot)
    assert np.sqrt((np.abs(norm) ** 2).sum(-1)).max() == pytest.approx(1.0, rel=1e-5)


def test_frequency_list_parsing():
    assert parse_frequency_list("64, 128") == [64.0, 128.0]
    assert parse_frequency_list("60-70,120") == [(60.0, 70.0), 120.0]
    for bad in ("abc", "70-60", "-3", ""):
        with pytest.raises(ParameterError, match="freqs"):
            parse_frequency_list(bad)


def test_a_long_clip_shows_a_randomly_kicked_resolved_mode_as_one_peak():
    """16,384 frames at 1000 fps resolve a 230 Hz mode with 1 % damping into ~60 bins; kicked at
    random its periodogram is ragged across them. Averaged over 4096-frame segments the detection
    spectrum has one candidate on the resonance, near its frequency."""
    from scipy.signal import lfilter

    from vfxmodal.math.peaks import candidate_peaks

    rng = np.random.default_rng(7)
    t, n, fps, f0, zeta = 16384, 400, 1000.0, 230.0, 0.01
    w = 2 * np.pi * f0 / fps
    r = np.exp(-zeta * w)
    kicks = (rng.random(t) < 2.0 / fps) * rng.standard_normal(t)
    q = lfilter([1.0], [1.0, -2 * r * np.cos(w), r * r], kicks)
    q /= np.abs(q).max()
    vol = 0.01 * rng.standard_normal((t, 2, n)).astype(np.float32)
    vol[:, 1, :40] += (0.3 * q)[:, None].astype(np.float32)
    snr, floor = detection_spectrum(vol, np.ones(n))
    freqs = frequency_axis(t, fps)
    power = power_spectrum(vol, np.ones(n))
    near = [p for p in candidate_peaks(freqs, snr, power, 200.0, 260.0) if abs(p.frequency - f0) < 10]
    # measured: one candidate, 229.25 Hz, 20.8 dB over the floor (the whole-clip spectrum with block
    # medians read 7.9 dB at best there: no candidate at all)
    assert len(near) == 1 and abs(near[0].frequency - f0) < 1.0 and near[0].snr_db > 17
    assert floor.shape == (32, n)


def test_a_peak_beside_the_bins_kept_from_dc_is_a_candidate():
    """A fundamental of four cycles per clip sits at bin 4, next to the three bins kept from DC: its
    prominence is measured over the whole spectrum (the band only says where a peak may lie), so it
    is a candidate; before, cut at bin 3, it had no side to stand above (the benchmark's seed 1026:
    0.54 Hz at 1 px, never reported)."""
    from vfxmodal.math.peaks import candidate_peaks

    freqs = np.arange(64) * 0.13
    db = np.full(64, 2.0)
    db[:3] = [14.0, 12.0, 12.0]  # the slow drift near DC
    db[3:7] = [25.5, 25.6, 25.4, 22.0]  # the mode, its multitaper plateau reaching the band's edge
    snr = 10 ** (db / 10)
    power = snr * 1e-4
    peaks = candidate_peaks(freqs, snr, power)
    assert [p.bin for p in peaks] == [4], [p.bin for p in peaks]
    assert peaks[0].prominence_db > 10
    # a band that starts above it still does not report it
    assert candidate_peaks(freqs, snr, power, fmin=0.8) == []


def test_a_pixel_counts_only_near_the_peaks_of_its_own_spectrum():
    """peak_ratios keeps a pixel's ratio within a bin of each peak of its own spectrum that stands
    3 dB over both sides — exactly scipy's prominence, checked column by column on random spectra —
    and clips it to 1 elsewhere."""
    import scipy.signal

    from vfxmodal.math.spectra import peak_ratios

    rng = np.random.default_rng(11)
    f, m = 300, 40
    ratio = rng.chisquare(6, (f, m)).astype(np.float32) / 6 * 3  # noise near a ratio of 3
    ratio[:8] *= np.linspace(60, 4, 8)[:, None].astype(np.float32)  # drift falling from DC
    ratio[100:105] *= np.array([3, 20, 40, 20, 3], np.float32)[:, None]  # a line
    out = peak_ratios(ratio)
    for p in range(m):
        idx, _ = scipy.signal.find_peaks(10 * np.log10(ratio[:, p]), prominence=10 * np.log10(2.0))
        near = np.zeros(f, bool)
        for i in idx:
            near[max(0, i - 1) : i + 2] = True
        assert np.array_equal(out[:, p], np.where(near, ratio[:, p], np.minimum(ratio[:, p], 1))), p
    assert np.all(out[102] == ratio[102])  # the line, on every pixel


def test_two_lines_a_few_bins_apart_on_different_pixels_are_two_candidates():
    """A strong line and one 30 dB weaker 4.2 bins from it, each on its own pixels: on the strong
    pixels the multitaper's main lobe (±2 bins) and skirt fill the gap between the two, so the
    statistic over the highest pixels fell from one to the other with no dip (the scene family's
    seed 202147: a 0.94 Hz beam beside a 1.41 Hz machine, 1.5 dB of prominence). Counted only near
    their own peaks, the pixels give two candidates, each within the multitaper's half bandwidth
    (2 bins, where the shape test looks) of its line."""
    from vfxmodal.math.peaks import candidate_peaks

    rng = np.random.default_rng(5)
    t, n, fps = 600, 4000, 60.0
    k = np.arange(t)[:, None]
    vol = 0.01 * rng.standard_normal((t, 2, n)).astype(np.float32)
    vol[:, 1, :200] += 1.0 * np.sin(2 * np.pi * 2.0 * k / fps)
    vol[:, 0, 200:300] += 0.03 * np.sin(2 * np.pi * 2.42 * k / fps + 0.7)
    snr, _ = detection_spectrum(vol, np.ones(n))
    freqs = frequency_axis(t, fps)
    found = sorted(p.frequency for p in candidate_peaks(freqs, snr, power_spectrum(vol, np.ones(n)), 0.5, 5.0))
    assert len(found) == 2 and abs(found[0] - 2.0) <= 0.2 and abs(found[1] - 2.42) <= 0.2, found
    # measured: 1.9 and 2.4 Hz, the weaker 23.3 dB over the floor with 19.0 dB of prominence; every
    # pixel counted everywhere, one candidate (1.9 Hz)


def test_pixel_blocks_are_new_c_ordered_copies_of_the_volumes_columns():
    """spectra.columns reads consecutive pixels as a slice and any others by index, from an array or a
    DiskVolume: the same values, C-ordered (the sums over time ran 30x slower on numpy's own layout),
    and a copy (the spectra subtract the mean in place)."""
    rng = np.random.default_rng(2)
    vol = rng.standard_normal((40, 2, 30)).astype(np.float32)
    orig = vol.copy()
    disk = DiskVolume.create(vol.shape)
    disk[0:40] = vol
    for sel in (np.arange(30), np.arange(5, 17), np.array([1, 2, 7, 29])):
        for source in (vol, disk):
            block = spectra.columns(source, sel)
            assert block.flags["C_CONTIGUOUS"] and block.dtype == np.float32
            assert np.array_equal(block, orig[:, :, sel])
            block += 1
    assert np.array_equal(vol, orig) and np.array_equal(np.asarray(disk[0:40]), orig)  # neither source changed
