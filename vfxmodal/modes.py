"""Mode selection (paper §4.2–4.3): peaks of the power spectrum become modes.

Peaks are picked automatically (prominence in dB, a count and a minimum separation inside
[fmin, fmax]) or from explicit frequencies and ranges; each is refined to sub-bin precision,
its damping is read from the peak's half-power width, and its shape is rotated to its dominant
real axis and normalised.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import scipy.signal

from .errors import ParameterError, SelectionError

#: half-power (−3 dB) full width of the rectangular window's main lobe, in bins
RECT_HALF_POWER_BINS = 0.886


@dataclass
class Peak:
    """A selected spectral peak.

    Attributes
    ----------
    frequency : float
        Refined peak frequency, Hz.
    bin : int
        Index of the strongest FFT bin.
    power : float
        Spectrum value at that bin (mean squared amplitude in the mask, px²).
    prominence_db : float
        How far the peak stands above its surroundings, dB.
    """

    frequency: float
    bin: int
    power: float
    prominence_db: float


def parse_frequency_list(text: str) -> list[float | tuple[float, float]]:
    """Parse ``"64,128"`` or ``"60-70,120"`` into frequencies (Hz) and (low, high) ranges."""
    items: list[float | tuple[float, float]] = []
    for raw in str(text).split(","):
        part = raw.strip()
        if not part:
            continue
        m = re.fullmatch(r"([0-9.]+)\s*-\s*([0-9.]+)", part)
        try:
            if m:
                lo, hi = float(m.group(1)), float(m.group(2))
                if not 0 <= lo < hi:
                    raise ValueError
                items.append((lo, hi))
            else:
                f = float(part)
                if not f > 0:
                    raise ValueError
                items.append(f)
        except ValueError:
            raise ParameterError(
                f"freqs: expected frequencies in Hz or ranges like 60-70, separated by commas; got {part!r}"
            ) from None
    if not items:
        raise ParameterError(f"freqs: no frequency given in {text!r}")
    return items


def refine_frequency(freqs: np.ndarray, power: np.ndarray, k: int) -> float:
    """Sub-bin peak frequency by a parabola through the log power at bins k−1, k, k+1."""
    if k <= 0 or k >= len(power) - 1:
        return float(freqs[k])
    a, b, c = np.log(np.maximum(power[k - 1 : k + 2], 1e-300))
    den = a - 2 * b + c
    delta = 0.5 * (a - c) / den if den < 0 else 0.0
    return float(freqs[k] + np.clip(delta, -0.5, 0.5) * (freqs[1] - freqs[0]))


def find_peaks(
    freqs: np.ndarray,
    power: np.ndarray,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = 5,
    min_prominence_db: float = 6.0,
    min_separation: float | None = None,
) -> list[Peak]:
    """Automatic peak picking on a power spectrum.

    Parameters
    ----------
    freqs, power : ndarray, shape (F,)
        Frequency axis (Hz, uniform from 0) and power spectrum.
    fmin, fmax : float, optional
        Band to search (default: from 3 bins above DC to Nyquist).
    count : int
        Keep at most this many peaks, the most prominent first.
    min_prominence_db : float
        A peak must rise this many dB above the higher of its two surrounding valleys.
    min_separation : float, optional
        Minimum distance between peaks, Hz (default 3 bins).

    Returns
    -------
    peaks : list of Peak, in ascending frequency
    """
    df = float(freqs[1] - freqs[0])
    lo = max(3, int(np.ceil((fmin or 0.0) / df)))
    hi = min(len(freqs) - 1, int(np.floor((fmax if fmax is not None else freqs[-1]) / df)))
    if hi - lo < 2:
        raise SelectionError(
            f"the band {fmin or 0:g}-{fmax if fmax is not None else freqs[-1]:g} Hz holds fewer than 3 frequency "
            f"bins (resolution {df:.4g} Hz); widen it or use a longer clip"
        )
    db = 10 * np.log10(np.maximum(power, 1e-300))
    seg = db[lo : hi + 1]
    distance = max(1, int(round((min_separation or 3 * df) / df)))
    idx, props = scipy.signal.find_peaks(seg, prominence=min_prominence_db, distance=distance)
    order = np.argsort(props["prominences"])[::-1][:count]
    peaks = [
        Peak(
            refine_frequency(freqs, power, lo + idx[i]),
            int(lo + idx[i]),
            float(power[lo + idx[i]]),
            float(props["prominences"][i]),
        )
        for i in order
    ]
    return sorted(peaks, key=lambda p: p.frequency)


def peaks_for(
    freqs: np.ndarray,
    power: np.ndarray,
    requests: list[float | tuple[float, float]],
    min_prominence_db: float = 6.0,
    min_separation: float | None = None,
) -> list[Peak]:
    """Peaks for explicit requests: the strongest bin near each frequency, every peak in each range.

    A single frequency F takes the maximum within ±max(2 bins, 1 % of F); a range takes every
    peak inside it that passes the prominence test.
    """
    df = float(freqs[1] - freqs[0])
    db = 10 * np.log10(np.maximum(power, 1e-300))
    out: list[Peak] = []
    for req in requests:
        if isinstance(req, tuple):
            out += find_peaks(
                freqs,
                power,
                req[0],
                req[1],
                count=len(freqs),
                min_prominence_db=min_prominence_db,
                min_separation=min_separation,
            )
            continue
        half = max(2 * df, 0.01 * req)
        lo, hi = max(1, int(np.floor((req - half) / df))), min(len(freqs) - 1, int(np.ceil((req + half) / df)))
        k = lo + int(np.argmax(power[lo : hi + 1]))
        around = db[max(1, k - 10) : k + 11]
        out.append(Peak(refine_frequency(freqs, power, k), k, float(power[k]), float(db[k] - np.median(around))))
    unique = {p.bin: p for p in out}
    return sorted(unique.values(), key=lambda p: p.frequency)


def half_power_damping(freqs: np.ndarray, power: np.ndarray, frequency: float, resolution: float) -> tuple[float, bool]:
    """Damping ratio from the half-power width of a peak (Lorentzian |H|², paper Eq. 8).

    Parameters
    ----------
    freqs, power : ndarray
        A finely sampled spectrum around the peak, computed with a rectangular window.
    frequency : float
        Peak frequency, Hz.
    resolution : float
        The clip's frequency resolution fps/T, Hz.

    Returns
    -------
    damping : float
        ξ = Γ / (2f), Γ the half-power full width with the window's own width removed in
        quadrature. When the peak is no wider than twice the window's width, the damping cannot
        be measured from this clip and the returned value is the upper bound Γ_window / (2f).
    resolved : bool
    """
    k = int(np.argmax(power))
    half = power[k] / 2
    left = k
    while left > 0 and power[left] > half:
        left -= 1
    right = k
    while right < len(power) - 1 and power[right] > half:
        right += 1

    def cross(i0: int, i1: int) -> float:  # linear interpolation of the half-power crossing
        p0, p1 = power[i0], power[i1]
        return float(freqs[i0] + (half - p0) * (freqs[i1] - freqs[i0]) / (p1 - p0)) if p1 != p0 else float(freqs[i0])

    measured = cross(right - 1, right) - cross(left + 1, left) if 0 < left and right < len(power) - 1 else np.inf
    own = RECT_HALF_POWER_BINS * resolution
    if not np.isfinite(measured) or measured < 2 * own:
        return float(own / (2 * frequency)), False
    return float(np.sqrt(measured**2 - own**2) / (2 * frequency)), True


def rotate_to_real(shape: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Rotate a complex mode shape so its dominant axis in the complex plane is real (paper §4.3).

    θ = −½·arg Σ φ² over the mask (both components); the sign is then fixed so that the
    largest-magnitude coefficient has a positive real part.

    Parameters
    ----------
    shape : ndarray of complex, shape (H, W, 2)
    mask : ndarray, shape (H, W), optional
    """
    sel = shape if mask is None else shape[mask > 0.5]
    theta = -0.5 * np.angle(np.sum(sel.astype(np.complex128) ** 2))
    out = shape * np.complex64(np.exp(1j * theta))
    sel = out if mask is None else out[mask > 0.5]
    if sel.size and sel.reshape(-1)[np.argmax(np.abs(sel))].real < 0:
        out = -out
    return out.astype(np.complex64)


def normalize_shape(shape: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Scale a shape so that max |φ| inside the mask is 1 px; returns (shape, the scale applied)."""
    mag = np.sqrt((np.abs(shape) ** 2).sum(axis=-1))
    peak = float((mag if mask is None else mag[mask > 0.5]).max(initial=0.0))
    if peak <= 0:
        return shape, 1.0
    return (shape / np.float32(peak)).astype(np.complex64), 1.0 / peak


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |aᴴb|² / (|a|²|b|²) between two (complex) shapes, in [0, 1]."""
    a = a.reshape(-1).astype(np.complex128)
    b = b.reshape(-1).astype(np.complex128)
    return float(np.abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))
