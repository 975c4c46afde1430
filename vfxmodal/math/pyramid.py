"""A complex steerable pyramid built in the Fourier domain, batched over orientations.

The filters are those of Simoncelli's frequency-domain steerable pyramid (pyrtools'
``SteerablePyramidFreq(is_complex=True)``): octave-wide log-raised-cosine radial bands centred on
|ω| = π/2, π/4, π/8, ... and one-sided angular lobes cos(θ − πk/K)^(K−1). Each band is computed
from the frame's spectrum cropped to the band's support, so level ``s`` lives on a grid 2^s times
coarser than the frame; the masks are built once per frame size and every FFT is complex64 on
``scipy.fft`` with all cores.
"""

from __future__ import annotations

import os
from math import factorial

import cv2
import numpy as np

from vfxmodal.errors import ParameterError

CORES = max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def max_levels(shape: tuple[int, int]) -> int:
    """Largest pyramid height pyrtools allows for this frame size (floor(log2(min side)) − 2)."""
    return max(1, int(np.floor(np.log2(min(shape)))) - 2)


class SteerablePyramid:
    """Complex steerable pyramid for frames of one size.

    Parameters
    ----------
    shape : (int, int)
        Frame size (H, W); both must be divisible by 2**(levels − 1).
    levels : int
        Number of band-pass scales (level 0 is the finest, centred on π/2 rad/px).
    orientations : int
        Number of orientations K (4 in the paper); the angular order is K − 1.
    fft_threads : int
        FFT threads (default: all cores; 1 when frames are measured a frame per core).

    Notes
    -----
    The high-pass and low-pass residuals are not computed: phase-based flow does not use them.
    """

    def __init__(self, shape: tuple[int, int], levels: int, orientations: int = 4, *, fft_threads: int = CORES) -> None:
        h, w = shape
        if levels < 1 or orientations < 2:
            raise ParameterError(f"pyramid: need levels >= 1 and orientations >= 2, got {levels}, {orientations}")
        step = 2 ** (levels - 1)
        if h % step or w % step or h % 2 or w % 2:
            raise ParameterError(f"pyramid: frame size {w}x{h} must be even and divisible by {step}")
        self.shape = (h, w)
        self.levels = levels
        self.orientations = orientations
        self.fft_threads = max(1, int(fft_threads))
        order = orientations - 1
        const = (2 ** (2 * order)) * factorial(order) ** 2 / (orientations * factorial(2 * order))
        gain = 2.0 * np.sqrt(const) * (-1j) ** order
        self._rows: list[np.ndarray] = []
        self._cols: list[np.ndarray] = []
        self.masks: list[np.ndarray] = []
        for s in range(levels):
            hs, ws = h >> s, w >> s
            ky = np.rint(np.fft.fftfreq(hs) * hs)  # integer frequency index of the full grid
            kx = np.rint(np.fft.fftfreq(ws) * ws)
            self._rows.append(np.where(ky < 0, ky + h, ky).astype(np.intp))
            self._cols.append(np.where(kx < 0, kx + w, kx).astype(np.intp))
            fy = (2.0 * ky / h)[:, None]  # normalised so that Nyquist is 1, as in pyrtools
            fx = (2.0 * kx / w)[None, :]
            rad = np.sqrt(fx**2 + fy**2)
            with np.errstate(divide="ignore"):
                lr = np.log2(rad) + (s + 1)  # distance in octaves from the band centre 2^-(s+1)
            lr[0, 0] = -np.inf  # DC belongs to no band
            radial = np.cos(np.pi / 2 * np.clip(lr, -1, 1))
            angle = np.arctan2(fy, fx)
            masks = np.empty((orientations, hs, ws), np.complex64)
            for k in range(orientations):
                alfa = np.mod(np.pi + angle - np.pi * k / orientations, 2 * np.pi) - np.pi
                ang = np.where(np.abs(alfa) < np.pi / 2, np.cos(alfa) ** order, 0.0)
                masks[k] = gain * radial * ang
            self.masks.append(masks)

    def level_shape(self, level: int) -> tuple[int, int]:
        return self.shape[0] >> level, self.shape[1] >> level

    def spectrum(self, frame: np.ndarray) -> np.ndarray:
        """2-D FFT of a frame (H, W) as complex64."""
        if frame.shape != self.shape:
            raise ParameterError(f"pyramid: frame is {frame.shape}, pyramid was built for {self.shape}")
        import scipy.fft  # on use: the render reads CORES from here and needs no FFT

        return scipy.fft.fft2(np.asarray(frame, np.float32), workers=self.fft_threads)

    def band(self, spectrum: np.ndarray, level: int) -> np.ndarray:
        """All orientations of one level, complex64 of shape (K, H/2^level, W/2^level)."""
        crop = spectrum if level == 0 else spectrum[np.ix_(self._rows[level], self._cols[level])]
        out = self.masks[level] * crop[None]
        # OpenCV's inverse DFT, one orientation at a time in place: 1.3-2x pocketfft's on these
        # sizes, single-threaded, and the same to float32 rounding (2.5e-7 of the band's peak)
        flags = cv2.DFT_INVERSE | cv2.DFT_SCALE | cv2.DFT_COMPLEX_OUTPUT
        for plane in out:
            view = plane.view(np.float32).reshape(*plane.shape, 2)
            cv2.dft(view, dst=view, flags=flags)
        return out

    def build(self, frame: np.ndarray) -> list[np.ndarray]:
        """Every level of a frame: a list, finest first, of complex64 arrays (K, h_s, w_s)."""
        spec = self.spectrum(frame)
        return [self.band(spec, s) for s in range(self.levels)]
