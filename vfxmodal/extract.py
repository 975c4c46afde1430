"""From a plate to a modal basis: flow → contrast-weighted filter → mode bank → selection → shapes.

Memory stays bounded on long high-speed clips. Pass one streams the plate once, filtering each
frame's displacement and keeping it on the filter's decimated grid (lossless: the filtered field
is smooth at that scale). If that volume would exceed ``memory_limit`` it is decimated further
for the spectrum alone, peaks are picked there, and a streaming second pass accumulates only the
selected frequencies at the filter's resolution.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from . import __version__
from .errors import ParameterError, PlateError, SelectionError
from .flow import ContrastFilter, make_flow, upsample
from .io.modefile import Mode, ModeSet
from .io.plate import Plate
from .modes import Peak, find_peaks, half_power_damping, normalize_shape, peaks_for, rotate_to_real
from .progress import Progress
from .spectra import SpectralAccumulator, dft_at, frequency_axis, power_spectrum

log = logging.getLogger("vfxmodal")

#: default σ of the contrast-weighted filter, as a fraction of the larger frame dimension
DEFAULT_SIGMA = 0.03
#: default cap on the in-memory displacement volume, bytes
DEFAULT_MEMORY_LIMIT = 1.5 * 2**30
MIN_FRAMES = 16


@dataclass
class ModeBank:
    """Candidate modes of a plate: the power spectrum and what is needed to read any shape.

    Attributes
    ----------
    plate : Plate
    fps : float
        Capture frame rate, Hz.
    frequencies, power : ndarray, shape (T // 2 + 1,)
        Frequency axis (Hz) and mask-weighted power spectrum (px²).
    mask : ndarray of float32, shape (H, W)
        Object mask at analysis resolution (all ones without a mask).
    volume : ndarray of float32, shape (T, 2, h·w)
        Filtered displacements on the spectral grid ``grid`` (h, w).
    grid : (int, int)
        Grid of ``volume``; equals ``shape_grid`` unless memory forced a coarser one.
    shape_grid : (int, int)
        Grid of the filter on which mode shapes are accumulated.
    settings : dict
        Method and parameters, recorded in the mode file.
    flow_options : dict
        Options of the displacement estimator (to repeat the flow in a second pass).
    timings : dict
        Seconds per stage.
    """

    plate: Plate
    fps: float
    frequencies: np.ndarray
    power: np.ndarray
    mask: np.ndarray
    volume: np.ndarray
    grid: tuple[int, int]
    shape_grid: tuple[int, int]
    settings: dict
    flow_options: dict
    timings: dict = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return self.volume.shape[0]

    @property
    def resolution(self) -> float:
        """Frequency resolution fps / T, Hz."""
        return self.fps / self.frames


def _flow_and_filter(plate: Plate, method: str, sigma_px: float, flow_options: dict):
    """The displacement estimator against the plate's first frame, and its contrast-weighted filter."""
    frames = plate.iter_luma()
    reference = next(frames)
    frames.close()
    flow = make_flow(method, reference, **flow_options)
    filt = ContrastFilter(flow.confidence, sigma_px)
    return flow, filt


def _stream_fields(plate: Plate, flow, filt, label: str, timing: dict | None = None):
    """Yield (index, filtered displacement (2, h, w)) for every frame; adds stage seconds to ``timing``."""
    prog = Progress(label, plate.frames)
    timing = {} if timing is None else timing
    for key in ("read", "flow", "filter"):
        timing.setdefault(key, 0.0)
    t0 = time.perf_counter()
    for i, frame in enumerate(plate.iter_luma()):
        t1 = time.perf_counter()
        u = flow.displacement(frame)
        t2 = time.perf_counter()
        f = filt.apply(u)
        t3 = time.perf_counter()
        timing["read"] += t1 - t0
        timing["flow"] += t2 - t1
        timing["filter"] += t3 - t2
        yield i, f
        prog.step()
        t0 = time.perf_counter()


def compute_mode_bank(
    plate: Plate,
    mask: np.ndarray | None = None,
    method: str = "phase",
    sigma: float = DEFAULT_SIGMA,
    levels: int | None = None,
    scales: list[int] | None = None,
    memory_limit: float = DEFAULT_MEMORY_LIMIT,
) -> ModeBank:
    """Pass one: displacement of every frame, filtered, and the power spectrum inside the mask.

    Parameters
    ----------
    plate : Plate
    mask : ndarray, shape (plate.height, plate.width), optional
        Object weight in [0, 1]; the whole frame when omitted.
    method : {"phase", "dis"}
        Phase-based (steerable pyramid) or Lagrangian (OpenCV DIS) displacement.
    sigma : float
        σ of the contrast-weighted Gaussian filter as a fraction of the larger frame dimension
        (the paper uses 0.05–0.10; smaller keeps neighbouring parts apart). 0 disables it.
    levels, scales : optional
        Pyramid height and the levels combined in the phase solve (phase method only).
    memory_limit : float
        Largest in-memory displacement volume, bytes.
    """
    if plate.frames < MIN_FRAMES:
        raise PlateError(f"{plate.path}: {plate.frames} frames; modal analysis needs at least {MIN_FRAMES}")
    if not 0 <= sigma < 1:
        raise ParameterError(f"sigma: expected a fraction of the frame size in [0, 1), got {sigma!r}")
    h, w = plate.height, plate.width
    if mask is None:
        mask = np.ones((h, w), np.float32)
    elif mask.shape != (h, w):
        raise ParameterError(f"mask: expected {w}x{h} at analysis resolution, got {mask.shape[1]}x{mask.shape[0]}")
    if min(h, w) < 16:
        raise PlateError(f"{plate.path}: {w}x{h} is too small to analyse (need at least 16x16 pixels)")
    sigma_px = sigma * max(h, w)
    log.info("%s", plate.describe())
    t_start = time.perf_counter()
    flow_options = {} if method == "dis" else {"levels": levels, "scales": scales}
    if method == "dis" and (levels is not None or scales is not None):
        raise ParameterError("levels/scales apply to the phase method only")
    flow, filt = _flow_and_filter(plate, method, sigma_px, flow_options)
    shape_grid = filt.out_shape
    t = plate.frames
    extra = 1
    while t * 2 * (shape_grid[0] // extra) * (shape_grid[1] // extra) * 4 > memory_limit and extra < 64:
        extra += 1
    grid = (max(1, shape_grid[0] // extra), max(1, shape_grid[1] // extra)) if extra > 1 else shape_grid
    if extra > 1:
        log.info(
            "the displacement volume at %dx%d would exceed the memory limit; picking peaks at %dx%d "
            "and reading the shapes in a second pass",
            shape_grid[1],
            shape_grid[0],
            grid[1],
            grid[0],
        )
    volume = np.empty((t, 2, grid[0] * grid[1]), np.float32)
    t_setup = time.perf_counter() - t_start
    timing: dict = {}
    for i, f in _stream_fields(plate, flow, filt, f"{method} flow", timing):
        if extra > 1:
            f = np.stack([cv2.resize(c, (grid[1], grid[0]), interpolation=cv2.INTER_AREA) for c in f])
        volume[i] = f.reshape(2, -1)
    t_sp = time.perf_counter()
    confidence = cv2.resize(filt.confidence, (grid[1], grid[0]), interpolation=cv2.INTER_AREA)
    weights = (cv2.resize(mask, (grid[1], grid[0]), interpolation=cv2.INTER_AREA) * confidence).reshape(-1)
    freqs = frequency_axis(t, plate.fps)
    power = power_spectrum(volume, weights)
    timings = {"setup": t_setup, **timing, "spectrum": time.perf_counter() - t_sp}
    settings = {"method": method, "sigma": float(sigma), "sigmaPixels": float(sigma_px)}
    if method == "phase":
        settings.update(levels=flow.levels, scales=",".join(map(str, flow.scales)))
        flow_options = {"levels": flow.levels, "scales": flow.scales}
    return ModeBank(plate, plate.fps, freqs, power, mask, volume, grid, shape_grid, settings, flow_options, timings)


def check_selection(
    fps: float,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = 5,
    freqs: list[float | tuple[float, float]] | None = None,
) -> None:
    """Reject selection settings that cannot work at this frame rate, before any work starts."""
    nyq = fps / 2
    if freqs is not None and (fmin is not None or fmax is not None):
        raise ParameterError("give either freqs or an fmin/fmax band, not both")
    for name, v in (("fmin", fmin), ("fmax", fmax)):
        if v is not None and not 0 <= v <= nyq:
            raise ParameterError(f"{name}: {v:g} Hz is outside 0-{nyq:g} Hz (the Nyquist limit at {fps:g} fps)")
    if fmin is not None and fmax is not None and fmin >= fmax:
        raise ParameterError(f"fmin ({fmin:g} Hz) must be below fmax ({fmax:g} Hz)")
    if count < 1:
        raise ParameterError(f"count: expected at least 1, got {count}")
    for req in freqs or []:
        top = req[1] if isinstance(req, tuple) else req
        if top > nyq:
            raise SelectionError(
                f"freqs: {top:g} Hz is above the Nyquist limit {nyq:g} Hz at {fps:g} fps "
                "(a higher mode appears aliased below it; check --fps)"
            )


def select_peaks(
    bank: ModeBank,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = 5,
    freqs: list[float | tuple[float, float]] | None = None,
    min_prominence_db: float = 6.0,
    min_separation: float | None = None,
) -> list[Peak]:
    """Pick the modes: automatic peak picking in [fmin, fmax], or the requested frequencies/ranges."""
    check_selection(bank.fps, fmin, fmax, count, freqs)
    nyq = bank.fps / 2
    if freqs:
        peaks = peaks_for(bank.frequencies, bank.power, freqs, min_prominence_db, min_separation)
    else:
        peaks = find_peaks(bank.frequencies, bank.power, fmin, fmax, count, min_prominence_db, min_separation)
    if not peaks:
        raise SelectionError(
            f"no spectral peak rises {min_prominence_db:g} dB above its surroundings between "
            f"{fmin or 0:g} and {fmax if fmax is not None else nyq:g} Hz; check --fps, widen the band, "
            "or lower the prominence"
        )
    return peaks


def _damping(bank: ModeBank, peak: Peak, phi: np.ndarray) -> tuple[float, bool]:
    """Half-power damping from a zero-padded, rectangular-window spectrum of the strongest pixels."""
    weights = cv2.resize(bank.mask, (bank.grid[1], bank.grid[0]), interpolation=cv2.INTER_AREA).reshape(-1)
    strength = (np.abs(phi) ** 2).sum(axis=0) * weights
    top = np.argsort(strength)[::-1][: min(512, int((strength > 0).sum()) or 1)]
    series = bank.volume[:, :, top].reshape(bank.frames, -1).astype(np.float64)
    t = np.arange(bank.frames)
    series -= np.polyval(np.polyfit(t, series, 1), t[:, None]) if bank.frames > 2 else series.mean(0)
    pad = 8
    n = pad * bank.frames
    spec = np.fft.rfft(series, n=n, axis=0)
    power = (np.abs(spec) ** 2).sum(axis=1)
    f = np.fft.rfftfreq(n, 1.0 / bank.fps)
    span = max(6 * bank.resolution, 0.1 * peak.frequency)
    sel = (f > peak.frequency - span) & (f < peak.frequency + span)
    return half_power_damping(f[sel], power[sel], peak.frequency, bank.resolution)


def extract_shapes(bank: ModeBank, peaks: list[Peak]) -> ModeSet:
    """Shapes of the selected peaks at the plate's analysis resolution, rotated and normalised."""
    plate = bank.plate
    freqs = np.array([p.frequency for p in peaks])
    t0 = time.perf_counter()
    phi_grid = dft_at(bank.volume.reshape(bank.frames, -1), freqs, bank.fps).reshape(len(peaks), 2, -1)
    if bank.grid != bank.shape_grid:
        # second pass: accumulate just these frequencies on the filter's grid
        s = bank.settings
        flow, filt = _flow_and_filter(plate, s["method"], s["sigmaPixels"], bank.flow_options)
        acc = SpectralAccumulator(freqs, plate.frames, plate.fps, 2 * bank.shape_grid[0] * bank.shape_grid[1])
        for _, f in _stream_fields(plate, flow, filt, "shapes (second pass)"):
            acc.add(f)
        phi = acc.result().reshape(len(peaks), 2, *bank.shape_grid)
    else:
        phi = phi_grid.reshape(len(peaks), 2, *bank.grid)
    modes = []
    h, w = plate.height, plate.width
    for k, peak in enumerate(peaks):
        shape = np.empty((h, w, 2), np.complex64)
        for c in range(2):
            re = upsample(np.ascontiguousarray(phi[k, c].real), (h, w))
            im = upsample(np.ascontiguousarray(phi[k, c].imag), (h, w))
            shape[:, :, c] = re + 1j * im
        damping, resolved = _damping(bank, peak, phi_grid[k])
        shape = rotate_to_real(shape, bank.mask)
        shape, _ = normalize_shape(shape, bank.mask)
        modes.append(Mode(_f32(peak.frequency), _f32(damping), shape, resolved, _f32(peak.power)))
        log.info(
            "mode %d: %.4g Hz, damping %s%.3g, amplitude %.3g px, %+.1f dB prominence",
            k,
            peak.frequency,
            "" if resolved else "<= ",
            damping,
            np.sqrt(peak.power),
            peak.prominence_db,
        )
    bank.timings["shapes"] = time.perf_counter() - t0
    attributes = {
        "owner": "vfxmodal",
        "comments": f"image-space modal basis of {plate.path}",
        "vfxmodal/version": __version__,
        "vfxmodal/plate": plate.path,
        "vfxmodal/frames": f"{plate.frame_numbers[0]}-{plate.frame_numbers[-1]}",
        "vfxmodal/fpsSource": plate.fps_source,
    }
    attributes.update({f"vfxmodal/{k}": v for k, v in bank.settings.items()})
    return ModeSet(modes, plate.fps_fraction, str(plate.roi) if plate.roi else None, plate.downscale, attributes)


def _f32(v: float) -> float:
    """The value a 32-bit EXR float attribute will hold, so the JSON summary and the file agree."""
    return float(np.float32(v))


@dataclass
class Analysis:
    """Everything one extraction produced."""

    bank: ModeBank
    peaks: list[Peak]
    modeset: ModeSet

    def summary(self) -> dict:
        """The ``--json`` record: fps, frames, resolution [w, h] and the modes."""
        h, w = self.modeset.shape
        return {
            "fps": self.bank.fps,
            "frames": self.bank.frames,
            "resolution": [w, h],
            "modes": [
                {
                    "frequency": m.frequency,
                    "damping": m.damping,
                    "damping_resolved": m.damping_resolved,
                    "power": m.power,
                }
                for m in self.modeset.modes
            ],
        }


def extract_modes(
    plate: Plate,
    mask: np.ndarray | None = None,
    method: str = "phase",
    sigma: float = DEFAULT_SIGMA,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = 5,
    freqs: list[float | tuple[float, float]] | None = None,
    min_prominence_db: float = 6.0,
    min_separation: float | None = None,
    levels: int | None = None,
    scales: list[int] | None = None,
    memory_limit: float = DEFAULT_MEMORY_LIMIT,
) -> Analysis:
    """The whole analysis of a plate; see :func:`compute_mode_bank` and :func:`select_peaks`."""
    check_selection(plate.fps, fmin, fmax, count, freqs)
    bank = compute_mode_bank(plate, mask, method, sigma, levels, scales, memory_limit)
    try:
        peaks = select_peaks(bank, fmin, fmax, count, freqs, min_prominence_db, min_separation)
    except SelectionError as exc:
        raise SelectionError(f"{plate.path}: {exc}") from None
    return Analysis(bank, peaks, extract_shapes(bank, peaks))
