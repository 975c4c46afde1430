"""Temporal spectra of displacement fields: the mode bank of paper §4.1.

Every frequency ω of the temporal Fourier transform of the (filtered) displacement field is a
candidate complex mode shape φ'(ω); the power spectrum is the mean |φ'|² inside the mask.

Conventions. Signals are windowed (:func:`window`) after removing their temporal mean, and spectra are
scaled so that a sinusoidal displacement of amplitude *a* px has |φ'| = *a* at its frequency:
``power`` is then a mean squared amplitude in px² and ``sqrt(power)`` reads as pixels.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.fft

from vfxmodal.math.pyramid import CORES

#: fraction of the clip tapered by the analysis window (half at each end)
TAPER = 0.1


def window(frames: int) -> np.ndarray:
    """The analysis window, float64 of shape (frames,): a Tukey window tapering 5 % at each end.

    A Hann window would suppress the start of the clip, where a struck object rings hardest;
    the short taper keeps that energy while its smooth ends still stop slow drift from leaking
    across the spectrum.
    """
    import scipy.signal  # imported on use: half a second of every command's start-up otherwise

    return scipy.signal.windows.tukey(frames, TAPER, sym=False)


def frequency_axis(frames: int, fps: float) -> np.ndarray:
    """Frequencies in Hz of the one-sided spectrum of ``frames`` samples at ``fps``."""
    return np.fft.rfftfreq(frames, d=1.0 / fps)


#: bytes of one block of the volume transformed at a time; its FFT temporaries are a few times this
#: (64 MB blocks took the full 64 Hz fork's spectra 440 MB over the volume; 16 MB ones 170 MB, and the
#: detection spectrum runs 15 % faster, the blocks staying nearer the cache)
BLOCK_BYTES = 16 * 2**20


def block_pixels(frames: int, most: int) -> int:
    """Pixels per block so that a (frames, 2, pixels) float32 block stays within BLOCK_BYTES: on a
    12,418-frame clip the temporaries of a fixed 8192-pixel block were 1.6 GB."""
    return max(16, min(most, BLOCK_BYTES // (frames * 2 * 4)))


def columns(volume, sel: np.ndarray) -> np.ndarray:
    """Pixels ``sel`` (increasing indices) of a (T, C, N) volume, an array or a
    :class:`~vfxmodal.io.volume.DiskVolume`, as a new C-ordered float32 array (T, C, len(sel)).

    Consecutive pixels are read as a slice: numpy's index array on the last axis lays the pixel
    axis outermost in memory, and the sums over time that follow ran 30x slower on it (the full
    64 Hz fork's spectra: 3.4 s of their 9 s).
    """
    if len(sel) and int(sel[-1]) - int(sel[0]) + 1 == len(sel):
        block = volume[:, :, int(sel[0]) : int(sel[-1]) + 1]
    else:
        block = volume[:, :, sel]
    return np.array(block, np.float32, order="C")


def power_spectrum(volume: np.ndarray, weights: np.ndarray, *, pixel_block: int = 8192) -> np.ndarray:
    """Mask-weighted mean power spectrum of a displacement volume.

    Parameters
    ----------
    volume : ndarray of float32, shape (T, C, N)
        T frames of C displacement components (x, y) at N pixels, px.
    weights : ndarray, shape (N,)
        Mask weight of each pixel (0 outside the object).
    pixel_block : int
        Pixels transformed at a time (bounds the temporaries to ~T × C × pixel_block × 8 bytes).

    Returns
    -------
    power : ndarray of float64, shape (T // 2 + 1,)
        Σ_n w_n Σ_c |Φ_cn(f)|² / Σ_n w_n: the mean squared amplitude in px² at each frequency.
    """
    t = volume.shape[0]
    step = block_pixels(t, pixel_block)
    win = window(t).astype(np.float32)[:, None, None]
    scale = (2.0 / float(win.sum())) ** 2
    idx = np.flatnonzero(weights > 0)
    out = np.zeros(t // 2 + 1)
    for start in range(0, len(idx), step):
        sel = idx[start : start + step]
        block = columns(volume, sel)
        block -= block.mean(axis=0, keepdims=True)
        block *= win
        spec = scipy.fft.rfft(block, axis=0, workers=CORES)
        out += (spec.real**2 + spec.imag**2).sum(axis=1) @ weights[sel].astype(np.float64)
    return out * scale / max(float(weights[idx].sum()), 1e-30)


def dft_matrix(freqs: np.ndarray, frames: int, fps: float, start: int = 0) -> np.ndarray:
    """Windowed DFT rows at arbitrary frequencies, scaled to amplitude (see module notes).

    Returns complex128 of shape (K, n) for frames ``start .. start + n`` of a ``frames``-long clip,
    where n = frames − start.
    """
    t = np.arange(start, frames)
    win = window(frames)
    scale = 2.0 / win.sum()
    return scale * win[t][None, :] * np.exp(-2j * np.pi * np.outer(freqs, t) / fps)


#: bytes of consecutive frames read at a time by the streaming sums (:func:`dft_at`, modal coordinates)
FRAME_BLOCK_BYTES = 32 * 2**20


def frame_blocks(volume, max_bytes: int | None = None):
    """Consecutive frames of a (T, ...) volume (an array or a :class:`~vfxmodal.io.volume.DiskVolume`),
    as ``(start, block)`` with ``block`` float32 of shape (n, P), P the values per frame."""
    t = volume.shape[0]
    per = max(1, int(np.prod(volume.shape[1:])))
    n = max(1, (max_bytes or FRAME_BLOCK_BYTES) // (4 * per))
    for start in range(0, t, n):
        block = np.asarray(volume[start : start + n], np.float32)
        yield start, block.reshape(len(block), per)


def dft_at(volume, freqs: np.ndarray, fps: float) -> np.ndarray:
    """Spectra of every series at the given frequencies (mean removed), in one pass over the frames.

    Parameters
    ----------
    volume : ndarray or DiskVolume of float32, shape (T, ...)
    freqs : ndarray, shape (K,)
        Frequencies in Hz (need not be FFT bins).
    fps : float

    Returns
    -------
    phi : ndarray of complex64, shape (K, ...)
        The trailing shape of ``volume``.
    """
    t = volume.shape[0]
    freqs = np.asarray(freqs, float)
    k = len(freqs)
    per = int(np.prod(volume.shape[1:]))
    sums = np.zeros((2 * k, per), np.float64)
    mean = np.zeros(per, np.float64)
    for start, block in frame_blocks(volume):
        e = dft_matrix(freqs, t, fps, start)[:, : len(block)]
        sums += np.concatenate([e.real, e.imag]).astype(np.float32) @ block
        mean += block.sum(axis=0, dtype=np.float64)
    e = dft_matrix(freqs, t, fps).sum(axis=1)  # response of the window to a constant
    phi = sums[:k] + 1j * sums[k:] - np.outer(e, mean / t)
    return phi.astype(np.complex64).reshape(k, *volume.shape[1:])


def halves_at(volume, freq: float, fps: float) -> np.ndarray:
    """Spectra of every series at ``freq`` over the clip's first and second halves, each windowed as a
    clip of its own (mean removed), in one pass over the frames.

    Returns
    -------
    ndarray of complex64, shape (2, ...)
        The trailing shape of ``volume``: the first half's spectrum, then the second's.
    """
    t = volume.shape[0]
    half = t // 2
    per = int(np.prod(volume.shape[1:]))
    sums = np.zeros((2, per), np.complex128)
    means = np.zeros((2, per), np.float64)
    rows = [dft_matrix(np.array([freq]), half, fps)[0], dft_matrix(np.array([freq]), t - half, fps)[0]]
    for start, block in frame_blocks(volume):
        for h, (a, b) in enumerate(((0, half), (half, t))):
            lo, hi = max(a, start), min(b, start + len(block))
            if lo >= hi:
                continue
            part = block[lo - start : hi - start]
            e = rows[h][lo - a : hi - a]
            sums[h] += e.real.astype(np.float32) @ part + 1j * (e.imag.astype(np.float32) @ part)
            means[h] += part.sum(axis=0, dtype=np.float64)
    for h, n in enumerate((half, t - half)):
        sums[h] -= rows[h].sum() * means[h] / n
    return sums.astype(np.complex64).reshape(2, *volume.shape[1:])


#: multitaper settings of the detection spectrum: time-half-bandwidth NW (bins) and taper count
TAPER_NW = 2.0
TAPER_COUNT = 3
#: frequency bins per block of the per-pixel noise floor (at least; blocks are F/32 on long clips)
FLOOR_BLOCK = 16


def _floor_blocks(frames: int) -> np.ndarray:
    """Edges (bins) of the blocks in which a pixel's noise floor is the median of its spectrum."""
    f = frames // 2 + 1
    size = max(FLOOR_BLOCK, f // 32)
    return np.linspace(0, f, max(1, f // size) + 1).astype(int)


def _floor_weights(frames: int, bins: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each bin, the two floor blocks around it and the weight of the second (log interpolation
    between block centres)."""
    edges = _floor_blocks(frames)
    centres = (edges[:-1] + edges[1:] - 1) / 2
    pos = np.interp(bins, centres, np.arange(len(centres)))
    i0 = np.floor(pos).astype(int)
    return i0, np.minimum(i0 + 1, len(centres) - 1), (pos - i0).astype(np.float32)


def _interpolate_floor(medians: np.ndarray, frames: int, bins: np.ndarray) -> np.ndarray:
    """Per-pixel floor (len(bins), n) from block medians (B, n)."""
    i0, i1, a = _floor_weights(frames, bins)
    lm = np.log(np.maximum(medians, np.float32(1e-30)))
    return np.exp((1 - a[:, None]) * lm[i0] + a[:, None] * lm[i1])


def floor_at(medians: np.ndarray, frames: int, k: int) -> np.ndarray:
    """Each pixel's noise floor (n,) at bin ``k`` from the block medians (B, n) of
    :func:`detection_spectrum` (multitaper power of unit-energy tapers, px²)."""
    k = min(max(k, 0), frames // 2)
    return _interpolate_floor(medians, frames, np.array([k]))[0]


def noise_floor(bank, frequency: float) -> np.ndarray:
    """Each pixel's noise power at ``frequency`` in the units of :func:`dft_at` (px², both components)
    of a :class:`~vfxmodal.values.ModeBank`.

    The multitaper floor (unit-energy tapers) is scaled by 4·Σw²/(Σw)², the ratio of the analysis
    window's noise gain to its amplitude calibration.
    """
    row = floor_at(bank.floor, bank.frame_count, int(round(frequency / bank.resolution)))
    win = window(bank.frame_count)
    return row * np.float32(4 * (win**2).sum() / win.sum() ** 2)


#: longest stretch of frames the detection spectrum transforms at once: a longer clip averages
#: half-overlapping segments of this length (Welch), so that a lightly damped mode driven at random
#: stands as one smooth peak instead of a ragged crown of noise maxima across its resonance
DETECTION_SEGMENT = 4096


#: blocks on each side over which a long clip's floor takes the lowest median
FLOOR_REACH = 2


def _lower_envelope(medians: np.ndarray) -> np.ndarray:
    """Each block's floor as the lowest median within ±FLOOR_REACH blocks (B, n).

    A long clip resolves a damped mode into many bins: a 230 Hz mode with 1 % damping is 4.6 Hz wide,
    and its resonance fills the 15.6 Hz block it sits in, whose median then stands on the resonance
    itself (a mode 30 times the noise read 7.9 dB). The neighbouring blocks see its skirts only."""
    out = medians.copy()
    for shift in range(1, FLOOR_REACH + 1):
        out[shift:] = np.minimum(out[shift:], medians[:-shift])
        out[:-shift] = np.minimum(out[:-shift], medians[shift:])
    return out


def segments(frames: int, length: int = DETECTION_SEGMENT) -> list[int]:
    """Starts of the half-overlapping segments of ``length`` frames that cover ``frames`` (one when the
    clip is no longer)."""
    if frames <= length:
        return [0]
    starts = list(range(0, frames - length + 1, length // 2))
    if starts[-1] + length < frames:
        starts.append(frames - length)
    return starts


#: power ratio (3 dB) by which a peak of a pixel's own spectrum stands over its surroundings on both
#: sides for that pixel to count in the detection statistic near it (:func:`peak_ratios`)
PIXEL_PROMINENCE = 2.0


@numba.njit(nogil=True, cache=True, inline="always")
def _dips(column, i, step):
    """Whether ``column`` falls to 1/PIXEL_PROMINENCE of its value at ``i``, walking from ``i`` by
    ``step``, before it rises over that value or ends."""
    top = column[i]
    k = i + step
    while 0 <= k < len(column):
        if column[k] > top:
            return False
        if column[k] <= top / PIXEL_PROMINENCE:
            return True
        k += step
    return False


@numba.njit(nogil=True, cache=True)
def _peak_ratios(rows, out):
    """``out`` = ``rows`` (M, F: a pixel's spectrum a row) within a bin of each local maximum that
    stands PIXEL_PROMINENCE over its surroundings on both sides (scipy's prominence: the lowest value
    between it and the nearest higher value, or the spectrum's end), else min(rows, 1)."""
    m, f = rows.shape
    for p in range(m):
        column = rows[p]
        for i in range(f):
            out[p, i] = min(column[i], 1.0)
        for i in range(1, f - 1):
            if (
                column[i] > column[i - 1]
                and column[i] >= column[i + 1]
                and _dips(column, i, -1)
                and _dips(column, i, 1)
            ):
                for j in range(i - 1, i + 2):
                    out[p, j] = column[j]
    return out


def peak_ratios(ratio: np.ndarray) -> np.ndarray:
    """Each pixel's power-to-floor ratio where its own spectrum peaks, 1 or less elsewhere.

    Parameters
    ----------
    ratio : ndarray of float32, shape (F, M)
        Power over floor of M pixels at F frequencies.

    Returns
    -------
    ndarray of float32, shape (F, M)
        ``ratio`` within a bin of each local maximum of a pixel's spectrum that stands
        :data:`PIXEL_PROMINENCE` (3 dB) over its surroundings on both sides; elsewhere
        min(ratio, 1). Two peaks a few bins apart on different pixels then stay two: the stronger
        one's multitaper skirt no longer stands, on its own pixels, over the weaker one's peak, and
        a mode a few cycles into the clip no longer sits on the skirt of the drift at DC.
    """
    rows = np.ascontiguousarray(np.asarray(ratio, np.float32).T)  # a pixel's spectrum contiguous
    return _peak_ratios(rows, np.empty_like(rows)).T


def detection_spectrum(volume, weights: np.ndarray, *, pixel_block: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Localised signal-to-noise spectrum: how far the pixels that move most at each frequency rise
    above their own noise floor.

    Each pixel's power is a multitaper estimate (Thomson; ``TAPER_COUNT`` DPSS tapers of half
    bandwidth ``TAPER_NW`` bins: sidelobes below −40 dB, so a strong mode does not leak onto its
    neighbours' frequencies, and 12 degrees of freedom per bin, so a randomly kicked mode's peak does not
    wander or split), divided by that pixel's noise floor (the median of its spectrum over blocks of
    ≥ 16 bins, interpolated), counted only within a bin of the peaks of that pixel's own spectrum
    (:func:`peak_ratios`; 1 or less elsewhere), so that one line's multitaper skirt on its own pixels
    does not bury a weaker line a few bins away on others. A clip longer than
    :data:`DETECTION_SEGMENT` frames averages the estimate over half-overlapping segments of that length
    and the statistic is interpolated onto the clip's own frequency axis. At each frequency the
    statistic is the mean ratio over the ``k`` highest pixels of the mask (k = max(16, n/500)): a mode
    that moves 2 % of the frame stands as high as one that moves all of it, and a weak mode 20 dB under
    a strong one elsewhere in the image is not hidden by it, which a mean over the mask cannot give.

    Parameters
    ----------
    volume : ndarray or DiskVolume of float32, shape (T, C, N)
    weights : ndarray, shape (N,)
        Pixels with weight > 0 take part.

    Returns
    -------
    snr : ndarray of float64, shape (T // 2 + 1,)
        Ratio (linear) of the k most moving pixels' power to their floors.
    floor_medians : ndarray of float32, shape (B, N)
        Per-pixel block medians of the multitaper power (px²), for later reference (the blocks
        cover the same fractions of the band whatever the segment length).
    """
    import scipy.signal

    t, _, n = volume.shape
    starts = segments(t)
    seg = min(t, DETECTION_SEGMENT)
    f = seg // 2 + 1
    step = block_pixels(t, pixel_block)
    tapers = scipy.signal.windows.dpss(seg, TAPER_NW, TAPER_COUNT).astype(np.float32)
    edges = _floor_blocks(seg)
    idx = np.flatnonzero(weights > 0)
    k = max(1, min(len(idx), max(16, len(idx) // 500)))
    top = np.zeros((f, 0), np.float32)
    medians = np.zeros((len(edges) - 1, n), np.float32)
    for start in range(0, len(idx), step):
        sel = idx[start : start + step]
        block = columns(volume, sel)
        power = np.zeros((f, len(sel)), np.float32)
        for s in starts:
            part = block[s : s + seg]  # a view: its mean is removed in place
            part -= part.mean(axis=0, keepdims=True)
            for taper in tapers:
                spec = scipy.fft.rfft(part * taper[:, None, None], axis=0, workers=CORES)
                power += (spec.real**2 + spec.imag**2).sum(axis=1)
        power /= len(tapers) * len(starts)
        med = np.stack([np.median(power[a:b], axis=0) for a, b in zip(edges[:-1], edges[1:], strict=True)])
        if seg < t:
            med = _lower_envelope(med)
        medians[:, sel] = med
        ratio = peak_ratios(power / _interpolate_floor(med, seg, np.arange(f)))
        both = np.concatenate([top, ratio], axis=1)
        top = np.partition(both, both.shape[1] - k, axis=1)[:, -k:] if both.shape[1] > k else both
    snr = top.mean(axis=1).astype(np.float64)
    if seg < t:
        snr = np.interp(np.arange(t // 2 + 1) / t, np.arange(f) / seg, snr)
    return snr, medians
