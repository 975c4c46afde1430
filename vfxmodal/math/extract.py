"""The analysis stages after the flow: a measured displacement volume → mode bank (spectra) →
selection → shapes.

Everything here reads the volume a block at a time (it may be a
:class:`~vfxmodal.io.volume.DiskVolume`) and the plate only through the object it is given (its
frames, rate and names); reading the plate, measuring the flow and keeping the volume is
:mod:`vfxmodal.analysis`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from vfxmodal.errors import ParameterError, SelectionError
from vfxmodal.math.defaults import DEFAULT_COUNT, DEFAULT_PROMINENCE_DB
from vfxmodal.math.flow import upsample
from vfxmodal.math.modal_fit import band_limited, fit_mode, modal_coordinates
from vfxmodal.math.object_shapes import fit_band, object_shapes
from vfxmodal.math.peaks import (
    CADENCE_OVER_CHANCE,
    CADENCE_SHARE,
    MIN_PIXELS,
    MIN_REPEAT_MAC,
    MIN_SNR_DB,
    Peak,
    ShapeTest,
    band_bins,
    cadence_share,
    candidate_peaks,
    is_mode,
    keyframe_rate,
    repeat_mac,
    requested_peaks,
    shadow_of,
    shape_test,
    wiener_gain,
)
from vfxmodal.math.shapes import normalize_shape, rotate_to_real
from vfxmodal.math.spectra import (
    DETECTION_SEGMENT,
    detection_spectrum,
    dft_at,
    frequency_axis,
    halves_at,
    noise_floor,
    power_spectrum,
)
from vfxmodal.values import Mode, ModeBank, ModeSet

log = logging.getLogger("vfxmodal")

#: half-power (−3 dB) full width of the rectangular window's main lobe, in bins: the damping bound of a
#: peak that cannot be fitted
RECT_HALF_POWER_BINS = 0.886

MIN_FRAMES = 16


def bank_of(
    plate,
    volume,
    mask: np.ndarray,
    *,
    masked: bool,
    confidence: np.ndarray,
    settings: dict,
    flow_options: dict,
    timings: dict,
) -> ModeBank:
    """The mode bank of a measured displacement volume: its power and detection spectra inside the mask.

    Parameters
    ----------
    plate : Plate
        The plate measured (kept in the bank; its ``fps`` is the capture rate).
    volume : ndarray or DiskVolume of float32, shape (T, 2, h·w)
        Filtered displacements on the filter's grid (h, w) = ``confidence.shape``, px.
    mask : ndarray of float32, shape (H, W)
        Object weight at analysis resolution (all ones without a mask).
    masked : bool
        Whether the user gave the mask.
    confidence : ndarray, shape (h, w)
        The contrast filter's confidence on its grid.
    settings, flow_options, timings : dict
        Recorded in the bank (timings gain ``spectrum``, s).
    """
    t0 = time.perf_counter()
    grid = confidence.shape
    weights = (cv2.resize(mask, (grid[1], grid[0]), interpolation=cv2.INTER_AREA) * confidence).reshape(-1)
    freqs = frequency_axis(plate.frame_count, plate.fps)
    power = power_spectrum(volume, weights)
    snr, floor = detection_spectrum(volume, weights)
    return ModeBank(
        plate,
        plate.fps,
        freqs,
        power,
        snr,
        floor,
        weights.astype(np.float32),
        mask,
        masked,
        volume,
        grid,
        settings,
        flow_options,
        {**timings, "spectrum": time.perf_counter() - t0},
    )


def head_bank(bank: ModeBank, frames: int) -> ModeBank:
    """The bank of its first ``frames`` frames alone: the same pixels and weights, the spectra of those
    frames (what an analysis of only that part of the clip would pick and fit from)."""
    volume = bank.volume[:frames]
    snr, floor = detection_spectrum(volume, bank.weights)
    return dataclasses.replace(
        bank,
        frequencies=frequency_axis(frames, bank.fps),
        power=power_spectrum(volume, bank.weights),
        snr=snr,
        floor=floor,
        volume=volume,
        timings={},
    )


def check_selection(
    fps: float,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = DEFAULT_COUNT,
    freqs: list[float | tuple[float, float]] | None = None,
) -> None:
    """Reject selection settings that cannot work at this frame rate, before any work starts."""
    nyq = fps / 2
    if freqs is not None and (fmin is not None or fmax is not None):
        raise ParameterError("give either freqs or an fmin/fmax band, not both", param="freqs")
    for name, v in (("fmin", fmin), ("fmax", fmax)):
        if v is not None and not 0 <= v <= nyq:
            raise ParameterError(
                f"{name}: {v:g} Hz is outside 0-{nyq:g} Hz (the Nyquist limit at {fps:g} fps)", param=name
            )
    if fmin is not None and fmax is not None and fmin >= fmax:
        raise ParameterError(f"fmin ({fmin:g} Hz) must be below fmax ({fmax:g} Hz)", param="fmin")
    if count < 1:
        raise ParameterError(f"count: expected at least 1, got {count}", param="count")
    for req in freqs or []:
        top = req[1] if isinstance(req, tuple) else req
        if top > nyq:
            raise SelectionError(
                f"freqs: {top:g} Hz is above the Nyquist limit {nyq:g} Hz at {fps:g} fps "
                "(a higher mode appears aliased below it; check the capture rate: --fps, or the read node's fps)",
                param="freqs",
            )


def select_peaks(
    bank: ModeBank,
    *,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = DEFAULT_COUNT,
    freqs: list[float | tuple[float, float]] | None = None,
    min_prominence_db: float = DEFAULT_PROMINENCE_DB,
    min_separation: float | None = None,
    dropped: list | None = None,
) -> list[Peak]:
    """Pick the modes and fit their frequency and damping (see :mod:`.peaks`, :mod:`.modal_fit`).

    Automatic picking in [fmin, fmax] keeps the ``count`` strongest candidates whose shapes are those
    of modes and that are not a stronger mode seen again; explicit frequencies and ranges are taken as
    asked. Returns peaks in ascending frequency; each candidate dropped is logged and, when
    ``dropped`` is a list, appended to it as (frequency Hz, dB over the floor, why).
    """
    check_selection(bank.fps, fmin, fmax, count, freqs)
    nyq = bank.fps / 2
    if freqs:
        chosen = []
        for peak in requested_peaks(bank.frequencies, bank.snr, bank.power, freqs):
            test = _shape_test(bank, peak)
            _classify(bank, peak, test)  # as asked, whatever it is; its kind says what it is
            chosen.append((peak, test))
    else:
        cands = candidate_peaks(bank.frequencies, bank.snr, bank.power, fmin, fmax, min_prominence_db, min_separation)
        slow = _slow_motion(bank, fmin)
        if slow:
            log.info("not a mode: %.3g Hz (%.1f dB over the floor): %s", *slow)
            if dropped is not None:
                dropped.append(slow)
        chosen = []
        band = np.array(band_bins(bank.frequencies, fmin, fmax)) * bank.resolution
        keys = keyframe_rate(bank.plate.frame_types() if bank.plate is not None else None, bank.fps)
        for peak in cands:
            if len(chosen) == count:
                break
            test = _shape_test(bank, peak, band=band)
            why = (
                _classify(bank, peak, test)
                or shadow_of(peak, test, chosen, bank.resolution, fps=bank.fps, keyframes=keys)
                or _cadence(bank, peak, test)
            )
            if not why:
                trial = [(p, t) for p, t in chosen] + [(peak, test)]
                fitted = _fit(bank, [(Peak(p.frequency, p.bin, p.power), t) for p, t in trial])[-1]
                if not fitted.frequency_error <= _pole_tolerance(fitted, bank.resolution, bank.frame_count):
                    why = (
                        f"no stable pole (the fitted frequency wanders by ±{fitted.frequency_error:.2g} Hz; "
                        f"damping {'' if fitted.damping_resolved else '<= '}{fitted.damping:.2g})"
                    )
                else:
                    # where its pole lies, which can be bins from where its broad bump peaks (the real
                    # 64 Hz fork at 500 fps: a bump read at 125.1 Hz whose pole is 126.39 ± 0.28, the
                    # 128.1 Hz harmonic less the keyframes' 2.0 Hz)
                    at_pole = dataclasses.replace(peak, frequency=fitted.frequency)
                    why = shadow_of(at_pole, test, chosen, bank.resolution, fps=bank.fps, keyframes=keys)
            if why:
                log.info("not a mode: %.4g Hz (%.1f dB over the floor): %s", peak.frequency, peak.snr_db, why)
                if dropped is not None:
                    dropped.append((float(peak.frequency), float(peak.snr_db), why))
                continue
            chosen.append((peak, test))
        if chosen and len(chosen) < count:
            log.info(
                "%d of the %d modes asked for: every other peak in the band was dropped (said above) or does "
                "not rise %g dB over the noise floor with %g dB of prominence",
                len(chosen),
                count,
                MIN_SNR_DB,
                min_prominence_db,
            )
        if not chosen:
            raise SelectionError(
                f"no mode found between {fmin or 0:g} and {fmax if fmax is not None else nyq:g} Hz: no spectral "
                f"peak rises {MIN_SNR_DB:g} dB above the noise floor with pixels moving in phase; check the "
                "capture rate (--fps, or the read node's fps), widen the band, or give frequencies (--freqs)"
                + (f"; {slow[2]}" if slow else "")
            )
    for peak, test in chosen:
        peak.mpc, peak.support = test.mpc, test.support
    _fit(bank, chosen)
    return sorted((p for p, _ in chosen), key=lambda p: p.frequency)


def _cadence(bank: ModeBank, peak: Peak, test: ShapeTest) -> str | None:
    """Why a candidate is the encoder's frame-type cadence (:func:`~vfxmodal.math.peaks.cadence_share`
    at least :data:`~vfxmodal.math.peaks.CADENCE_SHARE` and :data:`~vfxmodal.math.peaks.CADENCE_OVER_CHANCE`
    times its chance), or None; None too where the plate has no B frames to tell (an image sequence,
    an intra-only or P-only stream)."""
    types = bank.plate.frame_types() if bank.plate is not None else None
    if types is None or len(types) != bank.frame_count or not (types == 3).any():
        return None
    q = _coordinates(bank, [test.weighted])[:, 0]
    half = fit_band(np.array([peak.frequency]), 0, bank.resolution)
    share, chance = cadence_share(q, types, bank.fps, peak.frequency, half)
    if share < max(CADENCE_SHARE, CADENCE_OVER_CHANCE * chance):
        return None
    return (
        f"its motion follows the encoder's frame types (R² {share:.2f} on each frame's place after the "
        f"last reference frame, {chance:.2f} by chance): the codec's cadence, not the object's"
    )


def _slow_motion(bank: ModeBank, fmin: float | None) -> tuple[float, float, str] | None:
    """Motion under three cycles per clip that rises over the floor, as a dropped candidate
    (frequency Hz, dB over the floor, why), or None.

    The bins nearest DC are never searched (drift lives there; :func:`~vfxmodal.math.peaks.band_bins`),
    so a crane swaying at 0.2 Hz for two cycles of a 9 s clip was "no mode found" with nothing said.
    Too few cycles tell no mode from drift, but the user is told where it is and how to take it."""
    df = bank.resolution
    if fmin is not None and fmin >= 3 * df:
        return None
    db = 10 * np.log10(np.maximum(bank.snr[1:3], 1e-30))
    if not db.size or float(db.max()) < MIN_SNR_DB:
        return None
    k = 1 + int(np.argmax(db))
    return (
        float(bank.frequencies[k]),
        float(db.max()),
        f"slow motion under 3 cycles in the clip (below {3 * df:.3g} Hz) rises {float(db.max()):.1f} dB over "
        f"the floor: too few cycles to tell a mode from drift; to take it as one, give --freqs "
        f"{0.5 * df:.3g}-{3 * df:.3g} (a longer clip resolves it)",
    )


def _classify(bank: ModeBank, peak: Peak, test: ShapeTest) -> str | None:
    """Set a candidate's ``kind`` from its shape: a mode when its moving pixels are in phase, an
    operating shape when they are not but its shape repeats between the clip's halves (see
    :mod:`.peaks`); returns why it is neither (noise), or None."""
    if is_mode(test):
        peak.kind = "mode"
        return None
    if test.pixels >= MIN_PIXELS:
        peak.repeat_mac = repeat_mac(halves_at(bank.volume, peak.frequency, bank.fps), test)
        if peak.repeat_mac >= MIN_REPEAT_MAC:
            peak.kind = "operating"
            return None
    return (
        f"its moving pixels are not in phase (MPC {test.mpc:.2f}) and its shape is not the same in "
        f"both halves of the clip (MAC {0.0 if np.isnan(peak.repeat_mac) else peak.repeat_mac:.2f})"
    )


#: most damping a mode may have for its resonance's own width to bound its pole (see _pole_tolerance)
RESOLVED_POLE_DAMPING = 0.05


def _pole_tolerance(peak: Peak, resolution: float, frames: int) -> float:
    """How far a mode's fitted frequency may wander (its jackknife error) for the pole to be stable.

    A bin; on a clip longer than :data:`~vfxmodal.math.spectra.DETECTION_SEGMENT` frames, for a
    resolved, lightly damped mode (ξ ≤ 5 %), its half-power half-width ξ·f: a mode driven at random
    over a long clip is located to a fraction of its own width, never to a bin (a 12,418-frame clip
    at 1000 fps: bins of 0.08 Hz, ±0.5 Hz for a 230 Hz mode 4.6 Hz wide). On shorter clips the bin
    stays: there a broad bump beside a harmonic (the 64 Hz fork at 500 fps, 1728 frames: 124.9 Hz,
    ξ 0.03, ±0.56 Hz, shapes scattered off the tines) passed the half-width and is no mode.
    """
    if frames > DETECTION_SEGMENT and peak.damping_resolved and 0 < peak.damping <= RESOLVED_POLE_DAMPING:
        return max(resolution, peak.damping * peak.frequency)
    return resolution


def _shape_test(bank: ModeBank, peak: Peak, *, band: np.ndarray | None = None) -> ShapeTest:
    """The shape test at the frequency within ±2 bins of the peak where its most moving pixels move most.

    The detection spectrum's multitaper is 5 bins wide, so its maximum can sit a bin or two from
    the mode; the analysis window's main lobe is narrower, so the shape is read where it peaks (the
    peak's ``frequency`` is moved there). An automatic pick's search stays inside the searched
    ``band`` (Hz, low and high): a candidate three cycles into the clip, beside the drift at DC,
    was otherwise moved to one cycle.
    """
    lo, hi = band if band is not None else (bank.resolution, bank.fps / 2)
    offsets = np.arange(-2.0, 2.01, 0.5) * bank.resolution
    trial = np.clip(peak.frequency + offsets, lo, hi)
    phi = dft_at(bank.volume, trial, bank.fps)
    floor = noise_floor(bank, peak.frequency)
    ratio = (np.abs(phi) ** 2).sum(axis=1) / np.maximum(floor, 1e-30)[None] * (bank.weights > 0)[None]
    k = max(1, min(ratio.shape[1], max(16, int((bank.weights > 0).sum()) // 500)))
    best = int(np.argmax(np.partition(ratio, ratio.shape[1] - k, axis=1)[:, -k:].sum(axis=1)))
    peak.frequency = float(trial[best])
    w = bank.weights
    peak.power = float((np.abs(phi[best]) ** 2).sum(axis=0) @ w / max(float(w.sum()), 1e-30))
    return shape_test(phi[best], floor, bank.weights)


def _coordinates(bank: ModeBank, fields: list[np.ndarray]) -> np.ndarray:
    """The modal filter: every frame's displacement projected on the modes' shapes on the bank's grid
    (complex (2, N) each, rotated to real here), (T, K)."""
    shapes = [rotate_to_real(field).real.reshape(-1) for field in fields]
    weights = np.concatenate([bank.weights, bank.weights]).astype(np.float32)
    return modal_coordinates(bank.volume, np.stack(shapes), weights)


def _fit(bank: ModeBank, chosen: list[tuple[Peak, ShapeTest]]) -> list[Peak]:
    """Refine each chosen peak's frequency and damping from its modal coordinate (in place; returns the peaks)."""
    q = _coordinates(bank, [test.weighted for _, test in chosen])
    f0 = np.array([p.frequency for p, _ in chosen])
    for k, (peak, _) in enumerate(chosen):
        fit = fit_mode(q[:, k], bank.fps, f0[k], fit_band(f0, k, bank.resolution))
        if fit is None:
            # too short or too flat to fit: the bin, with the honest uncertainty of a bin
            peak.frequency_error = bank.resolution / 2
            peak.damping = RECT_HALF_POWER_BINS * bank.resolution / (2 * peak.frequency)
            peak.damping_resolved = False
            continue
        peak.frequency, peak.frequency_error = fit.frequency, fit.frequency_error
        peak.damping, peak.damping_error, peak.damping_resolved = fit.damping, fit.damping_error, fit.damping_resolved
    return [p for p, _ in chosen]


def extract_shapes(bank: ModeBank, peaks: list[Peak], *, refine: bool = True) -> ModeSet:
    """Shapes of the selected peaks at the plate's resolution, rotated and normalised, and the
    object's matte.

    With ``refine`` (the default) the plate is read once more and each shape is measured at full
    resolution from every pixel's own intensity change with the mode, inside the matte of the
    object the modes move (:mod:`vfxmodal.math.object_shapes`); the matte is the mode set's
    ``objects``. A mode that moves no pixel significantly there, and every mode without ``refine``
    (the viewer's quick look at a clicked frequency), keeps the bank's shape: the spectrum of the
    filtered displacements at the mode's frequency times a per-pixel Wiener gain 1 − floor/power,
    upsampled from the bank's grid. With a user mask, shapes are zero off it.
    """
    plate = bank.plate
    freqs = np.array([p.frequency for p in peaks])
    t0 = time.perf_counter()
    grid = bank.grid
    phi = dft_at(bank.volume, freqs, bank.fps)
    h, w = plate.height, plate.width
    coarse = []
    for k, peak in enumerate(peaks):
        floor = noise_floor(bank, peak.frequency)
        ratio = (np.abs(phi[k]) ** 2).sum(axis=0) / np.maximum(floor, 1e-30)
        # only pixels the bank weighs (in the mask, with confidence) carry a shape: a weak mode's
        # gain rising only outside the mask gave a shape the modal filter reads as zero, its
        # coordinate zero and its shape lost (a beam's third mode in a wide mask)
        gained = phi[k] * (wiener_gain(ratio) * (bank.weights > 0))
        coarse.append(gained if np.any(gained) else phi[k])  # a weak mode's coordinate from its plain spectrum
    found = _object_shapes(bank, freqs, coarse) if refine else None
    support = bank.mask if found is None or not found.matte.any() else found.matte.astype(np.float32)
    modes = []
    for k, peak in enumerate(peaks):
        if found is not None and found.resolved[k]:
            shape = found.shapes[k]
        else:
            if found is not None:
                log.info(
                    "mode %d (%.4g Hz): no pixel's intensity follows it at full resolution; its shape is the "
                    "bank's, smoothed over %.0f px",
                    k,
                    peak.frequency,
                    bank.settings.get("sigmaPixels", 0.0),
                )
            shape = np.empty((h, w, 2), np.complex64)
            for c in range(2):
                field = coarse[k][c].reshape(grid)
                re = upsample(np.ascontiguousarray(field.real), (h, w))
                im = upsample(np.ascontiguousarray(field.imag), (h, w))
                shape[:, :, c] = re + 1j * im
            if bank.masked:
                shape *= bank.mask[:, :, None]
        shape = rotate_to_real(shape, support)
        shape, _ = normalize_shape(shape, support if found is None or not found.resolved[k] else None)
        modes.append(
            Mode(
                _f32(peak.frequency),
                _f32(peak.damping),
                shape,
                peak.damping_resolved,
                _f32(peak.power),
                mpc=_f32(peak.mpc),
                snr_db=_f32(peak.snr_db),
                frequency_error=_f32(peak.frequency_error),
                damping_error=_f32(peak.damping_error),
                kind=peak.kind,
            )
        )
        log.info(
            "%s %d: %.5g ± %.2g Hz, damping %s%.3g, amplitude %.3g px, %.1f dB over the floor, MPC %.2f%s",
            "mode" if peak.kind == "mode" else "operating shape",
            k,
            peak.frequency,
            peak.frequency_error,
            "" if peak.damping_resolved else "<= ",
            peak.damping,
            np.sqrt(peak.power),
            peak.snr_db,
            peak.mpc,
            ""
            if peak.kind == "mode"
            else f" (not a standing mode: its pixels move out of phase, the same way in both halves of the "
            f"clip, MAC {peak.repeat_mac:.2f}: a running machine or a travelling wave)",
        )
    bank.timings["shapes"] = time.perf_counter() - t0
    attributes = {
        "owner": "vfxmodal",
        "comments": f"image-space modal basis of {plate.path}",
        "vfxmodal/plate": plate.path,
        "vfxmodal/frames": f"{plate.frame_numbers[0]}-{plate.frame_numbers[-1]}",
        "vfxmodal/fpsSource": plate.fps_source,
    }
    attributes.update({f"vfxmodal/{k}": v for k, v in bank.settings.items()})
    objects = found.matte.astype(np.uint8) if found is not None and found.matte.any() else None
    return ModeSet(
        modes, plate.fps_fraction, str(plate.roi) if plate.roi else None, plate.downscale, attributes, objects
    )


def _object_shapes(bank: ModeBank, freqs: np.ndarray, coarse: list[np.ndarray]):
    """The second pass (:func:`~vfxmodal.math.object_shapes.object_shapes`) over the plate, or over
    the mask's bounding box: the modes' coordinates come from the bank's modal filter on its shapes."""
    from vfxmodal.math.flow import object_region

    # each shape at unit norm: the modal filter's regularisation is relative to the strongest
    q = _coordinates(bank, [c / max(float(np.linalg.norm(c)), 1e-30) for c in coarse])
    plate = bank.plate
    frames = plate.iter_luma()
    rest = next(frames)
    frames.close()
    # with a mask, its bounding box and a margin of the picture around it (the matte's refinement
    # compares the object with the still background next to it)
    region = object_region(bank.mask, 32, 64) if bank.masked else None
    t0 = time.perf_counter()
    found = object_shapes(
        plate.iter_luma,
        q,
        bank.fps,
        freqs,
        bank.resolution,
        rest,
        plate.read_rgb(),
        mask=bank.mask if bank.masked else None,
        region=region,
    )
    log.info(
        "object: %d px (%.1f %% of the frame), shapes at full resolution in %.1f s",
        found.matte.sum(),
        100 * found.matte.mean(),
        time.perf_counter() - t0,
    )
    return found


def _finite(v: float) -> float | None:
    """JSON has no NaN: an unknown figure is null."""
    return float(v) if np.isfinite(v) else None


def _f32(v: float) -> float:
    """The value a 32-bit EXR float attribute will hold, so the JSON summary and the file agree."""
    return float(np.float32(v))


@dataclass
class Analysis:
    """Everything one extraction produced."""

    bank: ModeBank
    peaks: list[Peak]
    #: None when no mode was found (the analysis a report of the plate still shows)
    modeset: ModeSet | None
    #: the candidates dropped: (frequency Hz, dB over the floor, why)
    dropped: list = field(default_factory=list)

    def summary(self) -> dict:
        """The ``--json`` record: fps, frames, resolution [w, h] and the modes."""
        h, w = self.modeset.shape
        return {
            "fps": self.bank.fps,
            "frames": self.bank.frame_count,
            "resolution": [w, h],
            "modes": [
                {
                    "frequency": m.frequency,
                    "damping": m.damping,
                    "damping_resolved": m.damping_resolved,
                    "frequency_error": _finite(m.frequency_error),
                    "damping_error": _finite(m.damping_error),
                    "power": m.power,
                    "snr_db": _finite(m.snr_db),
                    "mpc": _finite(m.mpc),
                    "kind": m.kind,
                    "object": m.object,
                }
                for m in self.modeset.modes
            ],
        }


def with_objects(bank: ModeBank, masks: list[np.ndarray]) -> ModeBank:
    """The bank of several objects' masks (their union measured): each pixel's object recorded, a
    pixel of two masks going to the later one. One mask or none: the bank as it is."""
    if len(masks) < 2:
        return bank
    objects = np.zeros(bank.mask.shape, np.uint8)
    for i, m in enumerate(masks, 1):
        objects[np.asarray(m) > 0.5] = i
    return dataclasses.replace(bank, objects=objects)


def select_modes(
    bank: ModeBank,
    *,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = DEFAULT_COUNT,
    freqs: list[float | tuple[float, float]] | None = None,
    min_prominence_db: float = DEFAULT_PROMINENCE_DB,
    min_separation: float | None = None,
    dropped: list | None = None,
) -> tuple[list[Peak], ModeSet]:
    """:func:`select_peaks` and :func:`extract_shapes` of a bank, object by object when it has several.

    Each object gets its own spectra, its own picks (up to ``count`` each) and shapes on it alone,
    so that two objects with nearly the same spectrum (the paper's "dinos") are two sets of modes and
    a force on one leaves the others still. Its modes carry the object's label and the mode set's
    ``objects`` is the label image. Returns the peaks of every object in ascending frequency.
    """
    picking = {
        "fmin": fmin,
        "fmax": fmax,
        "count": count,
        "freqs": freqs,
        "min_prominence_db": min_prominence_db,
        "min_separation": min_separation,
    }
    if bank.objects is None:
        peaks = select_peaks(bank, **picking, dropped=dropped)
        return peaks, extract_shapes(bank, peaks)
    picked, still = [], []
    for i in range(1, int(bank.objects.max()) + 1):
        part = object_bank(bank, (bank.objects == i).astype(np.float32))
        mine: list = []
        try:
            peaks = select_peaks(part, **picking, dropped=mine)
        except SelectionError as exc:
            # an object that does not move is told, and the others keep their modes
            log.warning("object %d: %s", i, exc)
            still.append(f"object {i}: {exc}")
            continue
        finally:
            if dropped is not None:
                dropped += [(f, db, f"object {i}: {why}") for f, db, why in mine]
        picked.append((i, part, peaks))
    if not freqs:
        for i, f, db, why in _seen_on_another_object(bank, picked):
            log.info("not a mode of object %d: %.4g Hz (%.1f dB over the floor): %s", i, f, db, why)
            if dropped is not None:
                dropped.append((f, db, f"object {i}: {why}"))
    parts, all_peaks = [], []
    for i, part, peaks in picked:
        if not peaks:
            still.append(f"object {i}: its only modes are other objects' motion (said above)")
            continue
        log.info("object %d: %s", i, ", ".join(f"{p.frequency:.4g} Hz" for p in peaks))
        parts.append((i, extract_shapes(part, peaks)))
        all_peaks += peaks
    if not parts:
        raise SelectionError("; ".join(still))
    return sorted(all_peaks, key=lambda p: p.frequency), merge_objects(parts)


def _seen_on_another_object(bank: ModeBank, picked: list[tuple[int, ModeBank, list[Peak]]]) -> list:
    """Drop (in place) the automatic picks that are another object's motion, and say which.

    One motion has one time course. Two objects' lines within a bin of each other whose band-limited
    coordinates are the same motion over the clip (squared coherence ≥ ``MIN_REPEAT_MAC``, the bound
    that makes two shapes the same everywhere in the picking) are one mode: the object whose pixels
    move less at it only sees the other's motion (the filter's smoothing across the masks' margins, a
    codec's blocks spanning both, or a joint that couples them), and it is kept on the one that moves
    most. Two objects ringing on their own at nearly the same frequency are different motions: kicked
    or driven apart they are incoherent, and struck together two lines 0.4 bins apart drift a
    0.4 cycle apart over the clip (squared coherence about 0.6). Returns (object, frequency Hz,
    dB over the floor, why) for each pick dropped.
    """
    res = bank.resolution
    lines = [(i, part, p) for i, part, peaks in picked for p in peaks]
    near = [
        (a, b)
        for a in range(len(lines))
        for b in range(a + 1, len(lines))
        if lines[a][0] != lines[b][0] and abs(lines[a][2].frequency - lines[b][2].frequency) < res
    ]
    if not near:
        return []
    fields = {}
    for k in {k for pair in near for k in pair}:
        _, part, p = lines[k]
        fields[k] = _shape_test(part, dataclasses.replace(p)).weighted
    keys = sorted(fields)
    q = _coordinates(bank, [fields[k] for k in keys])
    col = {k: j for j, k in enumerate(keys)}
    gone, out = set(), []
    for a, b in sorted(near, key=lambda ab: -max(lines[ab[0]][2].power, lines[ab[1]][2].power)):
        if a in gone or b in gone:
            continue
        f = 0.5 * (lines[a][2].frequency + lines[b][2].frequency)
        za = band_limited(q[:, col[a]], bank.fps, f, 2 * res)
        zb = band_limited(q[:, col[b]], bank.fps, f, 2 * res)
        coh = abs(np.vdot(za, zb)) ** 2 / max(float(np.vdot(za, za).real * np.vdot(zb, zb).real), 1e-300)
        if coh < MIN_REPEAT_MAC:
            continue
        strong, weak = (a, b) if lines[a][2].power >= lines[b][2].power else (b, a)
        (i, _, p), (j, _, s) = lines[weak], lines[strong]
        gone.add(weak)
        out.append(
            (
                i,
                float(p.frequency),
                float(p.snr_db),
                f"object {j}'s {s.frequency:.4g} Hz motion seen on it (the same time course, squared "
                f"coherence {coh:.2f}; it moves {10 * np.log10(max(s.power, 1e-30) / max(p.power, 1e-30)):.0f} dB "
                f"less than object {j})",
            )
        )
    for _, _, peaks in picked:
        peaks[:] = [p for p in peaks if not any(lines[k][2] is p for k in gone)]
    return out


def object_bank(bank: ModeBank, mask: np.ndarray) -> ModeBank:
    """The bank of one object of several: the same displacements, weighed by that object's mask
    (its own power and detection spectra, its own noise floor)."""
    h, w = bank.mask.shape
    mask = np.asarray(mask, np.float32)
    if mask.shape != (h, w):
        raise ParameterError(f"mask: expected {w}x{h} at analysis resolution, got {mask.shape[1]}x{mask.shape[0]}")
    grid = bank.grid
    share = cv2.resize(mask, (grid[1], grid[0]), interpolation=cv2.INTER_AREA).reshape(-1)
    union = cv2.resize(bank.mask, (grid[1], grid[0]), interpolation=cv2.INTER_AREA).reshape(-1)
    weights = (bank.weights * np.where(union > 0, share / np.maximum(union, 1e-12), 0.0)).astype(np.float32)
    snr, floor = detection_spectrum(bank.volume, weights)
    return dataclasses.replace(
        bank, power=power_spectrum(bank.volume, weights), snr=snr, floor=floor, weights=weights, mask=mask
    )


def merge_objects(parts: list[tuple[int, ModeSet]]) -> ModeSet:
    """One mode set from each object's (label, modes): the modes in ascending frequency, each with its
    object's label, and the label image (a pixel of two objects' mattes goes to the later one)."""
    first = parts[0][1]
    objects = np.zeros(first.shape, np.uint8)
    modes = []
    for label, ms in parts:
        for m in ms.modes:
            m.object = label
            modes.append(m)
        if ms.objects is not None:
            objects[ms.objects > 0] = label
    modes.sort(key=lambda m: m.frequency)
    return dataclasses.replace(first, modes=modes, objects=objects if objects.any() else None)
