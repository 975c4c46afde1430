"""Mode selection (paper §4.2–4.3): which spectral peaks are modes of something in the image.

Automatic picking works on the localised signal-to-noise spectrum of
:func:`vfxmodal.math.spectra.detection_spectrum` and then looks at each candidate's shape:

1. **Candidates** are local maxima of that spectrum that rise ``min_prominence_db`` above their
   surroundings and ``MIN_SNR_DB`` above the noise floor of the pixels that move most.
2. **Shape test.** A real mode moves some part of the image coherently: the pixels that rise
   significantly above their own floor at that frequency (``SIGNIFICANT`` × the floor) reach their
   extremes together, so their complex coefficients are collinear (:func:`~vfxmodal.math.shapes.phase_collinearity`
   ≥ ``MIN_MPC``). A line whose pixels are not in phase is an **operating shape** when its shape is
   the same in both halves of the clip (complex MAC ≥ ``MIN_REPEAT_MAC``): a running machine whirls
   or rocks at its speed, a travelling wave moves along the object; its shape is complex and is
   reported (``kind="operating"``) and rendered like a mode's. Noise is not in phase and changes
   from one half of the clip to the other.
3. **Shadows.** A candidate more than ``DYNAMIC_RANGE_DB`` below the strongest accepted mode, one
   whose shape repeats a stronger accepted mode's (MAC ≥ ``SHADOW_MAC``), or that sits at n× (n = 2–6)
   a stronger mode's frequency on the same pixels (folded back by the frame rate when n× lies above
   the Nyquist limit) and ≥ 5·(n − 1) dB under it, or at fps/2 − f on its pixels and ≥ 10 dB under
   it (a lossy encoder codes alternate frames differently, which modulates the motion it keeps at
   fps/2), or at n·f ± the keyframes' rate (n = 1–6) on its pixels and ≥ 10 + 5·(n − 1) dB under
   it (each keyframe resets what the encoder keeps of the motion), is that mode seen again (a peak split by random
   excitation, a harmonic of the flow's non-linearity), not a mode of its own; so is a line at the
   sum or difference of two stronger lines, on the pixels where both move and ≥ 5 dB under the
   weaker (the same non-linearity's second-order product of the two).
4. **The codec's cadence.** A lossy encoder codes its frames in a pattern (x264: a reference frame,
   then up to three B frames) and keeps the motion differently in each place of it, which puts motion
   on the pattern's spectral lines (fps/4 and fps/2 when it is regular). A candidate of a video whose
   motion follows each frame's place after the last reference frame (:func:`cadence_share`:
   R² ≥ ``CADENCE_SHARE`` and ``CADENCE_OVER_CHANCE`` times what as many regressors explain of an
   unrelated motion) is that cadence, not a mode.
5. **Ranking.** Accepted modes are ranked by power (the mean squared amplitude in the mask), so
   ``count=1`` gives the strongest mode.

Explicit frequencies take the strongest bin near each; explicit ranges take the strongest peak
inside each range; neither is tested: the user has said where the modes are.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from vfxmodal.errors import ParameterError, SelectionError
from vfxmodal.math.defaults import DEFAULT_PROMINENCE_DB
from vfxmodal.math.modal_fit import band_limited
from vfxmodal.math.shapes import mac, phase_collinearity

#: a candidate must rise this far above the noise floor of the pixels that move most (dB)
MIN_SNR_DB = 8.0
#: a pixel takes part in a candidate's shape tests when its power is this many times its floor
SIGNIFICANT = 4.0
#: fewest significant pixels that make a shape
MIN_PIXELS = 8
#: phase collinearity a mode's significant pixels must reach
MIN_MPC = 0.8
#: MAC with a stronger accepted mode above which a candidate is that mode again
SHADOW_MAC = 0.8
#: complex MAC between a line's shapes over the clip's two halves above which it is the same motion
#: throughout (the same bound as a mode seen again): an operating shape when its pixels are not in phase
MIN_REPEAT_MAC = SHADOW_MAC
#: a candidate this far (dB of mask power) below the strongest accepted mode is not reported: the flow's
#: non-linearity and a lossy codec's artefacts of a mode's motion sit 30–50 dB below it
DYNAMIC_RANGE_DB = 40.0
#: share of a candidate's energy on a stronger mode's pixels above which, at a multiple of that mode's
#: frequency, it is its harmonic
HARMONIC_OVERLAP = 0.5
#: dB by which a line's copy at fps/2 − f (a lossy encoder's alternate frames beating with it) lies
#: under the line at least (the 3rd harmonic's margin)
CADENCE_DB = 10.0
#: share of a candidate's motion near its frequency that follows the encoder's frame types
#: (:func:`cadence_share`) from which it is the codec's cadence, not a mode: on the scene family
#: (seeds 202130..202159 and 756513..756536) the lines at fps/4 of 8 of 10 plates 0.23-0.93, every true
#: mode 0.002-0.15
CADENCE_SHARE = 0.2
#: how many times the share a candidate's motion follows the frame types must be what as many
#: regressors explain of an unrelated motion (:func:`cadence_share`): an adaptive cadence that never
#: settles (the real guitar's) is broadband, and on a short clip its indicators explain 0.23 of a
#: string's 81 Hz mode by chance (0.24 expected)
CADENCE_OVER_CHANCE = 2.0
#: dB under the cadence's strongest line within which its other lines count (:func:`cadence_share`
#: only looks near them): a keyframe every 250 frames of a 4-frame pattern splits the real 64 Hz fork
#: at 250 fps's fps/4 line into 62.0 and 63.0 Hz and flanks them 10 dB lower at 61.0 and 64.0 Hz
CADENCE_LINE_DB = 10.0
#: dB per order by which a harmonic lies under its mode at least (2×: 5 dB, 3×: 10 dB, ... 6×: 25 dB), so
#: that a real mode near an integer multiple and not much weaker (a bar's 10.8 Hz beside 5 × 2.18) stays
HARMONIC_DB_PER_ORDER = 5.0


def _near_cadence_line(pos: np.ndarray, levels: list[int], fps: float, frequency: float, reach: float) -> bool:
    """Whether one of the cadence's own lines lies within ``reach`` Hz of ``frequency``: a local
    maximum of the place indicators' summed periodogram (Hann window, 4× zero padding) within
    :data:`CADENCE_LINE_DB` of its strongest. Elsewhere the frame types carry only what the encoder
    decided from the picture (x264 places its frames by the motion: a tap's onset moves them), which
    follows a mode's own transient and says nothing about the codec."""
    n = 4 * len(pos)
    window = np.hanning(len(pos))
    power = sum(np.abs(np.fft.rfft(((pos == j) - (pos == j).mean()) * window, n)) ** 2 for j in levels)
    freqs = np.fft.rfftfreq(n, 1.0 / fps)
    peak = np.zeros(len(power), bool)
    peak[1:-1] = (power[1:-1] >= power[:-2]) & (power[1:-1] >= power[2:])
    if len(power) > 1:
        peak[-1] = power[-1] >= power[-2]  # fps/2 itself
    strong = peak & (power >= float(power[1:].max()) * 10 ** (-CADENCE_LINE_DB / 10))
    return bool(np.any(strong & (np.abs(freqs - frequency) <= reach)))


def cadence_share(
    q: np.ndarray, types: np.ndarray, fps: float, frequency: float, half_band: float
) -> tuple[float, float]:
    """How much of a motion near ``frequency`` follows the encoder's frame types, and how much would
    by chance.

    Parameters
    ----------
    q : ndarray, shape (T,)
        The candidate's modal coordinate over the clip.
    types : ndarray of int, shape (T,)
        Each frame's picture type (:meth:`vfxmodal.io.plate.Plate.frame_types`; 3 is a B frame).
    fps, frequency, half_band : float
        Capture rate, the candidate's frequency and the half-width of the band it is read in (Hz).

    Returns
    -------
    (float, float)
        R² in [0, 1] of the band-limited coordinate regressed on each frame's place after the last
        reference (I or P) frame (one indicator per place, band-limited alike; 0 unless one of the
        cadence's lines lies within the band's reach, see :func:`_near_cadence_line`), and the R² that
        many regressors reach on a motion they have nothing to do with: their number over the bins
        in the band (half the raised-cosine edges counted). An encoder codes ``I B B B P B B B P …``
        and keeps the motion differently in each place, which puts motion on the cadence's lines
        (fps/4 and fps/2 with x264's defaults, split and flanked where a keyframe breaks the
        pattern); a mode's motion has nothing to do with which frame is which.
    """
    pos = np.zeros(len(types), int)
    for i in range(1, len(types)):
        pos[i] = pos[i - 1] + 1 if types[i] == 3 else 0
    levels = [j for j in range(1, int(pos.max()) + 1) if (pos == j).sum() >= 2] if len(pos) else []
    bins = max(2.5 * half_band / (fps / max(len(q), 1)), 1.0)
    chance = min(1.0, len(levels) / bins)
    if not levels or not _near_cadence_line(pos, levels, fps, frequency, 1.5 * half_band):
        return 0.0, chance
    qb = band_limited(np.asarray(q, float), fps, frequency, half_band).real
    total = float(qb @ qb)
    if total <= 0:
        return 0.0, chance
    x = np.stack([band_limited((pos == j).astype(float), fps, frequency, half_band).real for j in levels], axis=1)
    beta = np.linalg.lstsq(x, qb, rcond=None)[0]
    resid = qb - x @ beta
    return float(np.clip(1.0 - (resid @ resid) / total, 0.0, 1.0)), chance


@dataclass
class Peak:
    """A selected mode before its shape is written.

    Attributes
    ----------
    frequency : float
        Natural frequency, Hz (refined by :mod:`vfxmodal.math.modal_fit` when the shapes are read).
    bin : int
        Index of the FFT bin the peak was found at.
    power : float
        Mean squared amplitude inside the mask at that bin, px².
    snr_db : float
        How far the pixels that move most at this frequency rise above their noise floor, dB.
    prominence_db : float
        How far the peak stands above its surroundings in the detection spectrum, dB.
    mpc : float
        Modal phase collinearity of the significant pixels, in [0, 1] (NaN until measured).
    support : float
        Fraction of the mask's pixels that move significantly at this frequency.
    requested : bool
        Whether the user asked for this frequency or range (no tests applied).
    kind : {"mode", "operating"}
        A standing mode (its pixels in phase) or an operating shape (a coherent line whose pixels are
        not: a running machine, a travelling wave; see the module notes).
    repeat_mac : float
        Complex MAC of the line's shapes over the clip's two halves (NaN when not measured).
    frequency_error, damping, damping_error, damping_resolved
        The modal fit's results (see :func:`vfxmodal.math.modal_fit.fit_mode`).
    """

    frequency: float
    bin: int
    power: float
    snr_db: float = float("nan")
    prominence_db: float = float("nan")
    mpc: float = float("nan")
    support: float = float("nan")
    requested: bool = False
    kind: str = "mode"
    repeat_mac: float = float("nan")
    frequency_error: float = float("nan")
    damping: float = float("nan")
    damping_error: float = float("nan")
    damping_resolved: bool = False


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


def band_bins(freqs: np.ndarray, fmin: float | None, fmax: float | None) -> tuple[int, int]:
    """First and last bin searched in [fmin, fmax] (never the 3 bins nearest DC, where drift lives)."""
    df = float(freqs[1] - freqs[0])
    lo = max(3, int(np.ceil((fmin or 0.0) / df - 1e-9)))
    hi = min(len(freqs) - 1, int(np.floor((fmax if fmax is not None else freqs[-1]) / df + 1e-9)))
    if hi - lo < 2:
        raise SelectionError(
            f"the band {fmin or 0:g}-{fmax if fmax is not None else freqs[-1]:g} Hz holds fewer than 3 frequency "
            f"bins (resolution {df:.4g} Hz); widen it or use a longer clip"
        )
    return lo, hi


def candidate_peaks(
    freqs: np.ndarray,
    snr: np.ndarray,
    power: np.ndarray,
    fmin: float | None = None,
    fmax: float | None = None,
    min_prominence_db: float = DEFAULT_PROMINENCE_DB,
    min_separation: float | None = None,
) -> list[Peak]:
    """Local maxima of the detection spectrum that pass the prominence and SNR tests, strongest first.

    Parameters
    ----------
    freqs, snr, power : ndarray, shape (F,)
        Frequency axis (Hz, uniform from 0), detection spectrum (linear ratio) and mask power (px²).
    min_separation : float, optional
        Closest two candidates may be, Hz (default 3 bins; closer maxima within the multitaper's 4-bin
        bandwidth are one peak split by noise, and the shadow test merges them).
    """
    import scipy.signal  # imported on use (start-up of commands that never pick peaks)

    from vfxmodal.math.spectra import TAPER_NW

    lo, hi = band_bins(freqs, fmin, fmax)
    df = float(freqs[1] - freqs[0])
    db = 10 * np.log10(np.maximum(snr, 1e-30))
    distance = max(1, int(round((min_separation or (2 * TAPER_NW - 1) * df) / df)))
    # prominence is measured over the whole spectrum and the band only says where a peak may lie: cut
    # at the band's edge, a peak beside it (a fundamental of four cycles per clip, next to the bins
    # kept from DC) had no side to stand above and was never a candidate
    idx, props = scipy.signal.find_peaks(db, prominence=min_prominence_db, distance=distance)
    inside = (idx >= lo) & (idx <= hi)
    idx, prominences = idx[inside], props["prominences"][inside]
    # the multitaper maximum can sit up to 2 bins from the line: rank by the strongest bin around it
    near = [float(power[max(0, i - 2) : i + 3].max()) for i in idx]
    out = [
        Peak(float(freqs[i]), int(i), near[j], float(db[i]), float(p))
        for j, (i, p) in enumerate(zip(idx, prominences, strict=True))
        if db[i] >= MIN_SNR_DB
    ]
    return sorted(out, key=lambda p: -p.power)


def requested_peaks(
    freqs: np.ndarray, snr: np.ndarray, power: np.ndarray, requests: list[float | tuple[float, float]]
) -> list[Peak]:
    """Peaks for explicit requests, with no prominence or shape test.

    A frequency F takes the strongest bin (mask power) within ±max(2 bins, 1 % of F); a range takes the
    local maximum of the detection spectrum that rises highest above the noise floor inside it (its
    strongest bin if it has no interior maximum).
    """
    df = float(freqs[1] - freqs[0])
    db = 10 * np.log10(np.maximum(snr, 1e-30))
    out: list[Peak] = []
    for req in requests:
        if isinstance(req, tuple):
            lo = max(1, int(np.ceil(req[0] / df - 1e-9)))
            hi = min(len(freqs) - 1, int(np.floor(req[1] / df + 1e-9)))
            if hi < lo:
                raise SelectionError(
                    f"freqs: the range {req[0]:g}-{req[1]:g} Hz holds no frequency bin (resolution {df:.4g} Hz)"
                )
            seg = db[lo : hi + 1]
            inner = [i for i in range(1, len(seg) - 1) if seg[i] >= seg[i - 1] and seg[i] >= seg[i + 1]]
            k = lo + (max(inner, key=lambda i: seg[i]) if inner else int(np.argmax(seg)))
        else:
            half = max(2 * df, 0.01 * req)
            lo, hi = max(1, int(np.floor((req - half) / df))), min(len(freqs) - 1, int(np.ceil((req + half) / df)))
            k = lo + int(np.argmax(power[lo : hi + 1]))
        out.append(Peak(float(freqs[k]), k, float(power[k]), float(db[k]), requested=True))
    unique = {p.bin: p for p in out}
    return sorted(unique.values(), key=lambda p: p.frequency)


def wiener_gain(ratio: np.ndarray) -> np.ndarray:
    """Per-pixel gain 1 − SIGNIFICANT/ratio in [0, 1] for power/floor ``ratio``: pixels that do not rise
    significantly above their own noise carry nothing into a shape."""
    return np.clip(1.0 - SIGNIFICANT / np.maximum(ratio, 1e-30), 0.0, 1.0).astype(np.float32)


@dataclass
class ShapeTest:
    """What a candidate's shape on the analysis grid says about it (see :func:`shape_test`)."""

    mpc: float
    support: float
    pixels: int
    gain: np.ndarray  # (N,) Wiener gain 1 − floor/power, clipped to [0, 1]
    weighted: np.ndarray  # (2, N) shape × gain: the part of it that rises above the noise


def shape_test(phi: np.ndarray, floor: np.ndarray, weights: np.ndarray) -> ShapeTest:
    """Coherence of a candidate shape over the pixels that move significantly at its frequency.

    Parameters
    ----------
    phi : ndarray of complex, shape (2, N)
        The candidate's spectrum at every pixel (px, amplitude-scaled).
    floor : ndarray, shape (N,)
        Each pixel's noise power at that frequency in the same units (px²).
    weights : ndarray, shape (N,)
        Mask weight; pixels with 0 are ignored.
    """
    energy = (np.abs(phi) ** 2).sum(axis=0)
    ratio = energy / np.maximum(floor, 1e-30)
    inside = weights > 0
    sig = inside & (ratio >= SIGNIFICANT)
    gain = wiener_gain(ratio) * inside
    weighted = phi * gain[None].astype(np.float32)
    # collinearity of the pixels that move most (those the detection spectrum looked at)
    k = max(MIN_PIXELS, int(inside.sum()) // 500)
    top = np.flatnonzero(sig)
    top = top[np.argsort(ratio[top])[::-1][:k]]
    mpc = phase_collinearity(phi[:, top]) if len(top) >= MIN_PIXELS else 0.0
    return ShapeTest(mpc, float(sig.sum() / max(1, inside.sum())), int(sig.sum()), gain, weighted)


def is_mode(test: ShapeTest) -> bool:
    """Whether a candidate's shape is that of a mode (enough coherent pixels)."""
    return test.pixels >= MIN_PIXELS and test.mpc >= MIN_MPC


def repeat_mac(halves: np.ndarray, test: ShapeTest) -> float:
    """Complex MAC of a line's shapes over the clip's two halves, on the pixels that move significantly.

    Parameters
    ----------
    halves : ndarray of complex, shape (2, 2, N)
        The line's spectrum at every pixel over the first and over the second half of the clip
        (:func:`vfxmodal.math.spectra.halves_at`).
    test : ShapeTest
        The candidate's shape test (its significant pixels are those with a gain).
    """
    sig = test.gain > 0
    if int(sig.sum()) < MIN_PIXELS:
        return 0.0
    a, b = (halves[h][:, sig].astype(np.complex128).reshape(-1) for h in range(2))
    den = float(np.vdot(a, a).real * np.vdot(b, b).real)
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def folded(frequency: float, fps: float | None) -> float:
    """Where a frequency appears in a clip sampled at ``fps``: folded into [0, fps/2] (aliasing)."""
    if not fps:
        return frequency
    return abs(frequency - fps * round(frequency / fps))


def shadow_of(
    candidate: Peak,
    test: ShapeTest,
    accepted: list[tuple[Peak, ShapeTest]],
    resolution: float,
    *,
    fps: float | None = None,
    keyframes: float | None = None,
) -> str | None:
    """Why ``candidate`` is a stronger accepted mode seen again, or None when it is a mode of its own.

    With ``fps``, a harmonic above the Nyquist limit is looked for where it folds back into the clip
    (a line at 11.3 Hz filmed at 60 fps has its 4th harmonic at 60 − 45.2 = 14.8 Hz), and a copy of a
    line at fps/2 − f is the encoder's alternate frames beating with it (see the module notes). With
    ``keyframes`` (Hz: how often the encoder's keyframes recur, :func:`keyframe_rate`), a copy at
    n·f ± that rate is the line (or its harmonic) modulated by the keyframes."""
    e = (np.abs(test.weighted) ** 2).sum(axis=0)
    strongest = max((p.power for p, _ in accepted), default=0.0)
    if strongest > 0 and candidate.power < strongest * 10 ** (-DYNAMIC_RANGE_DB / 10):
        return f"{10 * np.log10(strongest / max(candidate.power, 1e-300)):.0f} dB below the strongest mode"
    for peak, other in accepted:
        # the same shape within the band a mode's fit uses is the same resonance, whichever of its
        # maxima is the stronger (a randomly driven, resolved mode's peak is ragged across its width)
        near = abs(candidate.frequency - peak.frequency) <= max(5 * resolution, 0.1 * peak.frequency)
        if peak.power < candidate.power and not near:
            continue
        m = mac(test.weighted, other.weighted)
        if m >= SHADOW_MAC:
            what = "mode" if peak.kind == "mode" else "operating shape"
            return f"its shape repeats the {peak.frequency:.4g} Hz {what}'s (MAC {m:.2f})"
        if peak.power < candidate.power:
            continue
        # share of the candidate's energy on the pixels where the stronger mode rises above its noise
        overlap = float(e[other.gain > 0].sum() / max(float(e.sum()), 1e-30))
        below = 10 * np.log10(peak.power / max(candidate.power, 1e-300))
        for n in range(2, 7):
            tol = max(1.5 * resolution, 0.01 * n * peak.frequency)
            # a non-linearity's n-th harmonic is weaker the higher n: ≥ 5·(n − 1) dB under its mode
            if (
                abs(candidate.frequency - folded(n * peak.frequency, fps)) <= tol
                and overlap >= HARMONIC_OVERLAP
                and below >= HARMONIC_DB_PER_ORDER * (n - 1)
            ):
                folds = folded(n * peak.frequency, fps) != n * peak.frequency
                seen = ", folded back by the frame rate" if folds else ""
                what = "mode" if peak.kind == "mode" else "operating shape"
                return f"{n}× the {peak.frequency:.4g} Hz {what} on the same pixels (a harmonic{seen})"
        # a lossy encoder codes alternate frames differently (P and B frames): the motion it keeps is
        # modulated at fps/2, which puts a weaker copy of a line at fps/2 − f on its pixels
        beat = fps / 2 - peak.frequency if fps else -1.0
        if (
            abs(candidate.frequency - beat) <= max(1.5 * resolution, 0.01 * peak.frequency)
            and overlap >= HARMONIC_OVERLAP
            and below >= CADENCE_DB
        ):
            what = "mode" if peak.kind == "mode" else "operating shape"
            return (
                f"the {peak.frequency:.4g} Hz {what} beating with the encoder's alternate frames "
                f"(fps/2 − {peak.frequency:.4g} Hz, on the same pixels)"
            )
        # each keyframe resets what the encoder keeps of the motion, which modulates it at the
        # keyframes' rate: a weaker copy of a line, or of its harmonic, beside it on its pixels (the
        # real 64 Hz fork at 500 fps, a keyframe every 250 frames: 62.0 Hz beside 64.04, 126.4 beside
        # its 128.1 Hz harmonic), under it by the alternate frames' margin and the harmonic's
        for n in range(1, 7) if keyframes and overlap >= HARMONIC_OVERLAP else ():
            line = folded(n * peak.frequency, fps)
            for side in (-1.0, 1.0):
                if abs(
                    candidate.frequency - (line + side * keyframes)
                ) <= 1.5 * resolution and below >= CADENCE_DB + HARMONIC_DB_PER_ORDER * (n - 1):
                    what = "mode" if peak.kind == "mode" else "operating shape"
                    of = f"{n}× " if n > 1 else ""
                    return (
                        f"{of}the {peak.frequency:.4g} Hz {what} modulated by the encoder's keyframes "
                        f"({line:.4g} {'+' if side > 0 else '−'} {keyframes:.3g} Hz, on the same pixels)"
                    )
    # two lines through one non-linearity (the flow's, the codec's) also give their sum and difference,
    # second-order products like a 2nd harmonic, where both move: the real compressor's 33.87 Hz
    # beside its control fork's 31.92 Hz put 65.80 Hz and 2.25 Hz (1.95 within a bin) on the pixels
    # both move (1.00 and 0.92 of their energy); true modes of the scene family a bin from a sum or
    # difference of two others lie on one of them only (0.00 and 0.11 of their energy where both
    # move). Two lines that are harmonics of one another (a string's overtones) have their sum and
    # difference at harmonics too, which the harmonic rule judges: a string's third overtone is its
    # first and second's sum (the fresh draw 722226: 5.69 = 1.86 + 3.78 Hz)
    stronger = [(p, t) for p, t in accepted if p.power >= candidate.power]
    for i, (a, ta) in enumerate(stronger):
        for b, tb in stronger[i + 1 :]:
            low, high = sorted((a.frequency, b.frequency))
            m = round(high / low) if low > 0 else 0
            if m >= 2 and abs(high - m * low) <= max(1.5 * resolution, 0.01 * m * low):
                continue
            below = 10 * np.log10(min(a.power, b.power) / max(candidate.power, 1e-300))
            overlap = float(e[(ta.gain > 0) & (tb.gain > 0)].sum() / max(float(e.sum()), 1e-30))
            if below < HARMONIC_DB_PER_ORDER or overlap < HARMONIC_OVERLAP:
                continue
            for sign, name in ((1.0, "sum"), (-1.0, "difference")):
                tone = folded(abs(a.frequency + sign * b.frequency), fps)
                if abs(candidate.frequency - tone) <= 1.5 * resolution:
                    return (
                        f"the {name} of the {a.frequency:.4g} and {b.frequency:.4g} Hz lines on their pixels "
                        f"(a second-order product of the two)"
                    )
    return None


def keyframe_rate(types: np.ndarray | None, fps: float) -> float | None:
    """How often (Hz) a stream's keyframes recur: ``fps`` over the median spacing of its I frames, or
    None with fewer than four: a modulation under three cycles in the clip is no line (as slow
    motion under three cycles is no mode), and its sidebands would lie within the multitaper's
    bandwidth of the line itself.

    Parameters
    ----------
    types : ndarray of int, shape (T,), or None
        Each frame's picture type (:meth:`vfxmodal.io.plate.Plate.frame_types`; 1 is an I frame).
    fps : float
        Capture rate, frames per second.
    """
    if types is None:
        return None
    keys = np.flatnonzero(np.asarray(types) == 1)
    if len(keys) < 4:
        return None
    return float(fps / np.median(np.diff(keys)))
