import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.modes import (
    find_peaks,
    half_power_damping,
    mac,
    normalize_shape,
    parse_frequency_list,
    rotate_to_real,
)
from vfxmodal.spectra import SpectralAccumulator, dft_at, frequency_axis, power_spectrum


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


def test_streaming_accumulator_equals_the_in_memory_dft():
    rng = np.random.default_rng(0)
    vol = rng.standard_normal((333, 50)).astype(np.float32)
    freqs = np.array([3.3, 17.0, 41.25])
    whole = dft_at(vol, freqs, 100.0)
    acc = SpectralAccumulator(freqs, 333, 100.0, 50, chunk=7)
    for row in vol:
        acc.add(row)
    assert np.allclose(acc.result(), whole, atol=1e-4)


def lorentzian(f, f0, xi):
    w, w0 = 2 * np.pi * f, 2 * np.pi * f0
    return 1.0 / ((w0**2 - w**2) ** 2 + (2 * xi * w0 * w) ** 2)


def test_peak_picking_finds_modes_above_a_sloped_background():
    f = np.linspace(0, 50, 1001)
    power = 1e-7 / (1 + f) + 1e-6 * (lorentzian(f, 7.3, 0.02) / lorentzian(7.3, 7.3, 0.02))
    power += 3e-7 * (lorentzian(f, 21.0, 0.01) / lorentzian(21.0, 21.0, 0.01))
    peaks = find_peaks(f, power, fmin=1, count=5)
    assert [round(p.frequency, 1) for p in peaks] == [7.3, 21.0]
    assert [p.frequency for p in find_peaks(f, power, fmin=10, count=5)] == pytest.approx([21.0], abs=0.05)


def test_half_power_damping_of_a_lorentzian():
    f = np.linspace(9, 11, 4001)
    xi, resolved = half_power_damping(f, lorentzian(f, 10.0, 0.02), 10.0, resolution=0.01)
    assert resolved and xi == pytest.approx(0.02, rel=0.02)
    # a peak no wider than the window's own width cannot be measured: an upper bound, flagged
    xi, resolved = half_power_damping(f, lorentzian(f, 10.0, 0.0005), 10.0, resolution=0.1)
    assert not resolved and xi >= 0.0005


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
