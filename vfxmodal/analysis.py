"""A plate's analysis as one call: read every frame, measure its displacement, keep the volume, and
hand it to the analysis stages (:mod:`vfxmodal.math.extract`).

Memory stays bounded on clips of any length, in one pass over the plate: each frame's displacement
is filtered and kept on the filter's decimated grid (lossless: the filtered field is smooth at that
scale); if that volume would exceed ``memory_limit`` it is kept in a file instead
(:class:`vfxmodal.io.volume.DiskVolume`), and everything downstream — spectra, shape tests, modal
fits, shapes — reads it a block at a time. Frames are measured on all cores, a frame per core, or in
chunks elsewhere (:mod:`vfxmodal.distributed`).

This is the pipeline floor: above :mod:`vfxmodal.math` (the stages, over arrays) and
:mod:`vfxmodal.io` (the plate, the volume's file), below the graph and the applications.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

import cv2
import numpy as np

from vfxmodal.allocator import reuse_freed_buffers
from vfxmodal.errors import ParameterError, PlateError, SelectionError
from vfxmodal.io.plate import Plate
from vfxmodal.io.volume import DiskVolume
from vfxmodal.math.defaults import DEFAULT_COUNT, DEFAULT_PROMINENCE_DB, DEFAULT_SIGMA
from vfxmodal.math.extract import (
    MIN_FRAMES,
    Analysis,
    bank_of,
    check_selection,
    select_modes,
    with_objects,
)
from vfxmodal.math.flow import ContrastFilter, make_flow
from vfxmodal.math.plate_motion import free_damping, measured_shapes, plate_coordinates
from vfxmodal.math.pyramid import CORES
from vfxmodal.progress import Progress
from vfxmodal.values import ModeBank

log = logging.getLogger("vfxmodal")

#: largest displacement volume kept in memory, bytes; a larger one is kept on disk
DEFAULT_MEMORY_LIMIT = 512 * 2**20


def _flow_and_filter(
    plate: Plate, method: str, sigma_px: float, flow_options: dict, mask: np.ndarray | None, *, fft_threads: int = CORES
):
    """The displacement estimator against the plate's first frame, and its contrast-weighted filter.

    With a mask, the filter's weights are zero off the object: it averages the object's motion over
    the object only and never carries it across the silhouette onto the background. ``fft_threads`` is
    the estimator's own FFT threads.
    """
    frames = plate.iter_luma()
    reference = next(frames)
    frames.close()
    options = {**flow_options, "fft_threads": fft_threads} if method == "phase" else flow_options
    flow = make_flow(method, reference, mask=mask, **options)
    weight = flow.confidence if mask is None else flow.confidence * mask
    filt = ContrastFilter(weight, sigma_px)
    return flow, filt


@contextmanager
def _opencv_threads(n: int | None):
    """OpenCV's own thread count set to ``n`` for a while (None: left alone). While every core
    measures a frame, OpenCV's parallel loops inside each (resampling, DFTs) only contend for the
    same cores: on 2 cores they tripled the system time of the fork's analysis."""
    if n is None:
        yield
        return
    before = cv2.getNumThreads()
    cv2.setNumThreads(n)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def _frames_for(plate: Plate, flow):
    """The plate's luminance frames as ``flow`` measures them, and its displacement function: an
    estimator of a region (:class:`~vfxmodal.math.flow.RegionFlow`) gets the region only."""
    region = getattr(flow, "region", None)
    if region is None:
        return plate.iter_luma(), flow.displacement
    return plate.iter_luma(region=region), flow.region_displacement


def _stream_fields(plate: Plate, flow, filt, label: str, timing: dict, threads: int = 1):
    """Yield (index, filtered displacement (2, h, w)) for every frame, in order.

    With ``threads`` > 1 that many frames are measured at once (the estimators' array work releases
    the GIL; each frame's result does not depend on the others, so the fields are the same bit for
    bit). ``timing`` gets the seconds spent decoding (``read``) and waiting for fields (``flow``).
    """
    prog = Progress(label, plate.frame_count)
    for key in ("read", "flow"):
        timing.setdefault(key, 0.0)

    frames, displacement = _frames_for(plate, flow)

    def measure(frame):
        return filt.apply(displacement(frame))

    with (
        _opencv_threads(1 if threads > 1 else None),
        ThreadPoolExecutor(max(1, threads), thread_name_prefix="vfxmodal-flow") as pool,
    ):
        pending: deque = deque()
        done = False
        i = 0
        while pending or not done:
            while not done and len(pending) < 2 * threads:
                t0 = time.perf_counter()
                frame = next(frames, None)
                timing["read"] += time.perf_counter() - t0
                if frame is None:
                    done = True
                else:
                    pending.append(pool.submit(measure, frame))
            if pending:
                t0 = time.perf_counter()
                field = pending.popleft().result()
                timing["flow"] += time.perf_counter() - t0
                yield i, field
                i += 1
                prog.step()


@dataclass(frozen=True)
class FieldJob:
    """What a worker needs to compute the filtered displacements of some frames of a plate by itself:
    the plate's constructor arguments (it reads the frames from shared storage), the estimator's and
    the filter's settings, and the grid the fields are kept on. Plain data: it pickles."""

    path: str
    fps: float
    first: int
    last: int
    roi: str | None
    downscale: float
    method: str
    sigma_px: float
    flow_options: dict
    mask: np.ndarray | None
    grid: tuple[int, int]

    def plate(self, frame_range: tuple[int, int] | None = None) -> Plate:
        return Plate(
            self.path,
            fps=self.fps,
            frame_range=frame_range or (self.first, self.last),
            roi=self.roi,
            downscale=self.downscale,
        )


def field_chunk(job: FieldJob, start: int, stop: int) -> np.ndarray:
    """Filtered displacements of plate frames ``start..stop`` (inclusive, frame numbers), float32
    (n, 2, h·w) on ``job.grid``: exactly what the single-process pass computes for those frames
    (the same reference frame, the plate's first, and the same filter)."""
    reuse_freed_buffers()
    flow, filt = _flow_and_filter(job.plate(), job.method, job.sigma_px, job.flow_options, job.mask)
    part = job.plate((start, stop))
    out = np.empty((part.frame_count, 2, job.grid[0] * job.grid[1]), np.float32)
    frames, displacement = _frames_for(part, flow)
    for i, frame in enumerate(frames):
        out[i] = filt.apply(displacement(frame)).reshape(2, -1)
    return out


def compute_mode_bank(
    plate: Plate,
    mask: np.ndarray | None = None,
    *,
    method: str = "phase",
    sigma: float = DEFAULT_SIGMA,
    levels: int | None = None,
    scales: list[int] | None = None,
    memory_limit: float = DEFAULT_MEMORY_LIMIT,
    run_chunks=None,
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
        Largest displacement volume kept in memory, bytes; a larger one is kept in a temporary
        file (``TMPDIR``) and read a block at a time.
    run_chunks : callable, optional
        ``run_chunks(job, ranges)`` yields ``(start, fields)`` for frame ranges computed elsewhere (by
        :func:`field_chunk`, e.g. on Dask workers: :mod:`vfxmodal.distributed`); the result is the
        same as the single-process pass's, bit for bit.
    """
    if plate.frame_count < MIN_FRAMES:
        raise PlateError(f"{plate.path}: {plate.frame_count} frames; modal analysis needs at least {MIN_FRAMES}")
    reuse_freed_buffers()
    if not 0 <= sigma < 1:
        raise ParameterError(f"sigma: expected a fraction of the frame size in [0, 1), got {sigma!r}")
    h, w = plate.height, plate.width
    masked = mask is not None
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
    # phase flow measures a frame per core (its estimator is read-only once built); OpenCV's DIS
    # object is not safe to share between threads, and is parallel inside
    threads = CORES if run_chunks is None and method == "phase" else 1
    flow, filt = _flow_and_filter(
        plate, method, sigma_px, flow_options, mask if masked else None, fft_threads=max(1, CORES // threads)
    )
    grid = filt.out_shape
    t = plate.frame_count
    shape = (t, 2, grid[0] * grid[1])
    if t * 2 * grid[0] * grid[1] * 4 > memory_limit:
        volume = DiskVolume.create(shape)
        log.info(
            "the displacement volume (%d frames at %dx%d, %.0f MB) is over the memory limit (%.0f MB): "
            "kept in a temporary file",
            t,
            grid[1],
            grid[0],
            volume.nbytes / 2**20,
            memory_limit / 2**20,
        )
    else:
        volume = np.empty(shape, np.float32)
    t_setup = time.perf_counter() - t_start
    timing: dict = {}
    if run_chunks is None:
        for i, f in _stream_fields(plate, flow, filt, f"{method} flow", timing, threads):
            volume[i] = f.reshape(2, -1)
    else:
        first = plate.frame_numbers[0]
        job = FieldJob(
            plate.path,
            plate.fps,
            first,
            plate.frame_numbers[-1],
            str(plate.roi) if plate.roi else None,
            plate.downscale,
            method,
            sigma_px,
            flow_options,
            mask if masked else None,
            grid,
        )
        t0 = time.perf_counter()
        for start, fields in run_chunks(job, frame_ranges(plate.frame_numbers)):
            volume[start - first : start - first + len(fields)] = fields
        timing["flow"] = time.perf_counter() - t0
    settings = {"method": method, "sigma": float(sigma), "sigmaPixels": float(sigma_px)}
    if method == "phase":
        settings.update(levels=flow.levels, scales=",".join(map(str, flow.scales)))
        flow_options = {"levels": flow.levels, "scales": flow.scales}
    confidence = filt.confidence
    del flow, filt  # the estimator's bands and the filter's weights, freed for the spectra's blocks
    return bank_of(
        plate,
        volume,
        mask,
        masked=masked,
        confidence=confidence,
        settings=settings,
        flow_options=flow_options,
        timings={"setup": t_setup, **timing},
    )


def bank_measure(bank: ModeBank):
    """The rest frame's luminance and the bank's own measurement of a frame against it: a frame
    (H, W) → its filtered displacement (2, h, w), through the same estimator, weights, σ and grid
    (built again from the plate's first frame and the bank's settings)."""
    s = bank.settings
    flow, filt = _flow_and_filter(
        bank.plate, s["method"], s["sigmaPixels"], bank.flow_options, bank.mask if bank.masked else None
    )
    frames = bank.plate.iter_luma()
    rest = next(frames)
    frames.close()
    region = getattr(flow, "region", None)

    def measure(frame: np.ndarray) -> np.ndarray:
        if region is None:
            return filt.apply(flow.displacement(frame))
        return filt.apply(flow.region_displacement(np.ascontiguousarray(frame[region])))

    return rest, measure


def filmed_motion(bank: ModeBank, modeset, *, after: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The modes' coordinates over the bank's frames (and ``after`` frames of free motion past them, at
    each mode's :func:`~vfxmodal.math.plate_motion.free_damping`):
    :func:`~vfxmodal.math.plate_motion.plate_coordinates` of the bank's displacements on the modes'
    shapes as the bank's own estimator and filter measure them. The modes must be of the bank's plate
    (its analysis frame)."""
    shapes = measured_shapes(modeset.stacked(), *bank_measure(bank))
    dampings = np.array([free_damping(m) for m in modeset.modes])
    return plate_coordinates(bank.volume, bank.weights, shapes, modeset.frequencies, dampings, bank.fps, after=after)


#: frames per distributed task: a few seconds of work, a few MB back
CHUNK_FRAMES = 64


def frame_ranges(numbers: list[int], size: int = CHUNK_FRAMES) -> list[tuple[int, int]]:
    """Consecutive (start, stop) frame ranges of at most ``size`` frames."""
    return [(numbers[i], numbers[min(i + size, len(numbers)) - 1]) for i in range(0, len(numbers), size)]


def extract_modes(
    plate: Plate,
    mask: np.ndarray | list[np.ndarray] | None = None,
    *,
    method: str = "phase",
    sigma: float = DEFAULT_SIGMA,
    fmin: float | None = None,
    fmax: float | None = None,
    count: int = DEFAULT_COUNT,
    freqs: list[float | tuple[float, float]] | None = None,
    min_prominence_db: float = DEFAULT_PROMINENCE_DB,
    min_separation: float | None = None,
    levels: int | None = None,
    scales: list[int] | None = None,
    memory_limit: float = DEFAULT_MEMORY_LIMIT,
    run_chunks=None,
) -> Analysis:
    """The whole analysis of a plate; see :func:`compute_mode_bank` and
    :func:`~vfxmodal.math.extract.select_peaks`.

    ``mask`` may be a list of masks, one per object: the flow is measured once over all of them and
    each object gets its own modes (:func:`select_modes`), labelled 1, 2, ... in the order given.
    """
    check_selection(plate.fps, fmin, fmax, count, freqs)
    masks = list(mask) if isinstance(mask, list | tuple) else [mask] if mask is not None else []
    union = np.max(np.stack([np.asarray(m, np.float32) for m in masks]), axis=0) if masks else None
    bank = compute_mode_bank(
        plate,
        union,
        method=method,
        sigma=sigma,
        levels=levels,
        scales=scales,
        memory_limit=memory_limit,
        run_chunks=run_chunks,
    )
    bank = with_objects(bank, masks)
    dropped: list = []
    try:
        peaks, modeset = select_modes(
            bank,
            fmin=fmin,
            fmax=fmax,
            count=count,
            freqs=freqs,
            min_prominence_db=min_prominence_db,
            min_separation=min_separation,
            dropped=dropped,
        )
    except SelectionError as exc:
        err = SelectionError(f"{plate.path}: {exc}")
        # what was measured, for a report of a plate with no mode (its spectrum, the candidates dropped)
        err.analysis = Analysis(bank, [], None, dropped)
        raise err from None
    return Analysis(bank, peaks, modeset, dropped)
