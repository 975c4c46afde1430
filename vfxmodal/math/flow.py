"""Displacement of every frame against a reference frame, and the paper's contrast-weighted filter.

Two estimators share one interface (``displacement(frame) -> (2, H, W)`` and ``confidence``):

* :class:`PhaseFlow` — Eulerian, from the local phase of a complex steerable pyramid (paper §4.1).
  For each band, the phase change Δφ against the reference and the band's local spatial frequency
  ω (the reference phase gradient) give one constraint ω·u = −Δφ; the constraints of all
  orientations and scales are solved for u = (x, y) in least squares, weighted by amplitude².
  Levels are visited coarse to fine and each finer phase difference is unwrapped around the
  coarser estimate, so motions larger than a fine band's half wavelength stay correct.
* :class:`DisFlow` — Lagrangian, OpenCV's DIS optical flow.

Displacements are in pixels of the analysed frame, x to the right and y down (image rows).
"""

from __future__ import annotations

import cv2
import numba
import numpy as np
import scipy.fft

from vfxmodal.errors import ParameterError
from vfxmodal.math.pyramid import CORES, SteerablePyramid, max_levels


@numba.njit(nogil=True, cache=True)
def _upsample2(planes: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Planes (n, h, w) of a pyramid level upsampled by 2 to (n, 2h, 2w), with the pyramid's sample
    alignment (coarse i ↔ fine 2i): bilinear, the last row and column repeated beyond the edge.

    The same values bit for bit as OpenCV's ``warpAffine`` (scale ½, INTER_LINEAR, BORDER_REFLECT),
    lerps along x then y, at a quarter of its time (0.17 against 0.66 ms for a 512×704 plane).
    """
    n, hc, wc = planes.shape
    out = np.empty((n, 2 * hc, 2 * wc), np.float32)
    half = np.float32(0.5)
    for k in range(n):
        src, dst = planes[k], out[k]
        for y in range(2 * hc):
            y0 = y >> 1
            y1 = min(y0 + 1, hc - 1) if y & 1 else y0
            for x in range(2 * wc):
                x0 = x >> 1
                x1 = min(x0 + 1, wc - 1) if x & 1 else x0
                top = src[y0, x0] + (src[y0, x1] - src[y0, x0]) * (half if x & 1 else np.float32(0))
                bottom = src[y1, x0] + (src[y1, x1] - src[y1, x0]) * (half if x & 1 else np.float32(0))
                dst[y, x] = top + (bottom - top) * (half if y & 1 else np.float32(0))
    return out


def _pad_shape(h: int, w: int, levels: int) -> tuple[int, int]:
    """Frame size plus a mirrored margin of :func:`_margin` on every side, rounded up to a multiple of
    2^levels whose FFT is fast (no large prime factor: 484 + 12 = 496 = 16·31 costs a third more than 512)."""
    step, m = 2**levels, _margin(levels)

    def fast(n: int) -> int:
        k = -(-n // step)
        while scipy.fft.next_fast_len(k) != k:
            k += 1
        return k * step

    return fast(h + 2 * m), fast(w + 2 * m)


def _margin(levels: int) -> int:
    """Mirrored border added around each frame: the coarsest band's wavelength (2^(levels+1) px).

    The pyramid is built with FFTs, which treat the frame as periodic: without a margin the top rows
    see the bottom rows across a false edge, whose phase flickers with any change in either, and the
    frame's border "moves" at every frequency the plate has.
    """
    return 2 ** (levels + 1)


class PhaseFlow:
    """Phase-based displacement against a fixed reference frame.

    Parameters
    ----------
    reference : ndarray of float32, shape (H, W)
        The reference (rest) frame, luminance.
    levels : int, optional
        Pyramid scales to build (default: as many as fit, at most 4).
    scales : sequence of int, optional
        Which levels take part in the solve (0 is the finest). Default: all of them, combined.
    orientations : int
        Orientations per scale (4).
    regularization : float
        Tikhonov weight relative to the local information, so that pixels with one dominant
        orientation (edges) get the normal-flow solution instead of noise.
    fft_threads : int
        FFT threads (default: all cores).
    """

    def __init__(
        self,
        reference: np.ndarray,
        levels: int | None = None,
        scales: list[int] | None = None,
        orientations: int = 4,
        regularization: float = 1e-3,
        *,
        fft_threads: int = CORES,
    ) -> None:
        reference = np.asarray(reference, np.float32)
        self.frame_shape = h, w = reference.shape
        top = max_levels((h, w))
        levels = min(4, top) if levels is None else int(levels)
        if not 1 <= levels <= top:
            raise ParameterError(f"flow.levels: expected 1..{top} for a {w}x{h} frame, got {levels}")
        self.scales = sorted(set(range(levels) if scales is None else scales))
        if not self.scales or self.scales[0] < 0 or self.scales[-1] >= levels:
            raise ParameterError(f"flow.scales: expected levels within 0..{levels - 1}, got {scales}")
        self.levels = levels
        self.padded_shape = _pad_shape(h, w, levels)
        self._m = _margin(levels)
        self.pyramid = SteerablePyramid(self.padded_shape, levels, orientations, fft_threads=fft_threads)
        spec = self.pyramid.spectrum(self._pad(reference))
        self._ref_conj, self._wx, self._wy, self._cx, self._cy, self._inv = {}, {}, {}, {}, {}, {}
        m_acc = None
        for s in range(levels - 1, -1, -1):
            if m_acc is not None:
                m_acc = _upsample2(m_acc)
            if s in self.scales:
                b, gx, gy = self._band_and_gradient(spec, s)
                a2 = (b.real**2 + b.imag**2).astype(np.float32)
                inv_a2 = np.float32(1) / np.maximum(a2, np.float32(1e-12) * float(a2.max()) + np.float32(1e-30))
                self._ref_conj[s] = np.conj(b)
                self._cx[s], self._cy[s] = gx, gy  # amplitude² × local frequency (rad per full-res px)
                self._wx[s], self._wy[s] = gx * inv_a2, gy * inv_a2  # local frequency itself
                m_s = np.stack([(gx * gx * inv_a2).sum(0), (gx * gy * inv_a2).sum(0), (gy * gy * inv_a2).sum(0)])
                m_acc = m_s if m_acc is None else m_acc + m_s
            if m_acc is not None:
                self._inv[s] = _inverse_2x2(m_acc, regularization)
        if m_acc is None:
            raise ParameterError("flow.scales: no level selected")
        m = self._m
        trace = (m_acc[0] + m_acc[2])[m : m + h, m : m + w]
        self.confidence = (trace / max(float(trace.max()), 1e-30)).astype(np.float32)

    def _band_and_gradient(self, spec: np.ndarray, s: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Level ``s`` of the reference and amplitude² × local frequency along x and y.

        The local frequency is Im(b̄·∂b)/|b|² with ∂b taken exactly in the Fourier domain; a finite
        difference of the phase underestimates it by a few percent and biases every displacement.
        """
        pyr = self.pyramid
        hs, ws = pyr.level_shape(s)
        crop = spec[np.ix_(pyr._rows[s], pyr._cols[s])][None] * pyr.masks[s]
        kx = (2 * np.pi * np.fft.fftfreq(ws)).astype(np.float32)[None, None, :]
        ky = (2 * np.pi * np.fft.fftfreq(hs)).astype(np.float32)[None, :, None]
        b = scipy.fft.ifft2(crop, axes=(-2, -1), workers=pyr.fft_threads)
        dx = scipy.fft.ifft2(crop * (1j * kx), axes=(-2, -1), workers=pyr.fft_threads, overwrite_x=True)
        dy = scipy.fft.ifft2(crop * (1j * ky), axes=(-2, -1), workers=pyr.fft_threads, overwrite_x=True)
        scale = np.float32(1.0 / 2**s)
        gx = (np.imag(np.conj(b) * dx) * scale).astype(np.float32)
        gy = (np.imag(np.conj(b) * dy) * scale).astype(np.float32)
        return b, gx, gy

    def _pad(self, frame: np.ndarray) -> np.ndarray:
        h, w = self.frame_shape
        ph, pw = self.padded_shape
        m = self._m
        return cv2.copyMakeBorder(frame, m, ph - h - m, m, pw - w - m, cv2.BORDER_REFLECT_101)

    def displacement(self, frame: np.ndarray) -> np.ndarray:
        """Displacement of ``frame`` against the reference.

        Parameters
        ----------
        frame : ndarray of float32, shape (H, W)

        Returns
        -------
        u : ndarray of float32, shape (2, H, W)
            x and y displacement in pixels: content at p in the reference is at p + u in ``frame``.
        """
        if frame.shape != self.frame_shape:
            raise ParameterError(f"flow: frame is {frame.shape[::-1]}, the reference is {self.frame_shape[::-1]}")
        spec = self.pyramid.spectrum(self._pad(np.asarray(frame, np.float32)))
        acc = u = None  # accumulated right-hand side and current estimate (2, h_s, w_s) at this level
        for s in range(self.levels - 1, -1, -1):
            shape = self.pyramid.level_shape(s)
            if acc is not None:
                acc, u = _upsample2(acc), _upsample2(u)
            if s in self.scales:
                first = acc is None
                if first:
                    acc, u = np.zeros((2, *shape), np.float32), np.zeros((2, *shape), np.float32)
                # the phase change of every orientation, unwrapped around the change the coarser
                # estimate predicts, into the normal equations' right-hand side; then the solve
                u = _phase_level(
                    self.pyramid.band(spec, s),
                    self._ref_conj[s],
                    self._wx[s],
                    self._wy[s],
                    self._cx[s],
                    self._cy[s],
                    u,
                    acc,
                    self._inv[s],
                    not first,
                )
            elif acc is not None:
                inv = self._inv[s]
                u = -np.stack([inv[0] * acc[0] + inv[1] * acc[1], inv[1] * acc[0] + inv[2] * acc[1]])
        h, w = self.frame_shape
        m = self._m
        return np.ascontiguousarray(u[:, m : m + h, m : m + w], np.float32)


@numba.njit(nogil=True, cache=True)
def _phase_level(band, ref_conj, wx, wy, cx, cy, u, acc, inv, unwrap):  # pragma: no cover - compiled
    """One level of :meth:`PhaseFlow.displacement`, fused pixel by pixel (no temporaries).

    ``band`` (O, h, w) is the frame's level and ``ref_conj`` the reference's conjugate; each
    orientation's phase change is Δφ = arg(b·b̄_ref) (:func:`_atan2`); with ``unwrap`` it is taken
    as Δφ − 2π·rint((Δφ + ω·u)/2π), the residual around the coarser estimate u's prediction −ω·u.
    The right-hand side ``acc`` (2, h, w) gains (Σ_o c_x Δφ, Σ_o c_y Δφ) in place, and the new
    estimate −M⁻¹·acc is returned (M⁻¹'s three entries in ``inv``).
    """
    n_o, h, w = band.shape
    out = np.empty((2, h, w), np.float32)
    two_pi = np.float32(2 * np.pi)
    for o in range(n_o):
        for i in range(h):
            for j in range(w):
                b, r = band[o, i, j], ref_conj[o, i, j]
                d = _atan2(b.real * r.imag + b.imag * r.real, b.real * r.real - b.imag * r.imag)
                if unwrap:
                    pred = wx[o, i, j] * u[0, i, j] + wy[o, i, j] * u[1, i, j] + d
                    d -= two_pi * np.float32(np.rint(pred / two_pi))
                acc[0, i, j] += cx[o, i, j] * d
                acc[1, i, j] += cy[o, i, j] * d
    for i in range(h):
        for j in range(w):
            ax, ay = acc[0, i, j], acc[1, i, j]
            out[0, i, j] = -(inv[0, i, j] * ax + inv[1, i, j] * ay)
            out[1, i, j] = -(inv[1, i, j] * ax + inv[2, i, j] * ay)
    return out


@numba.njit(nogil=True, cache=True, inline="always")
def _atan2(y, x):  # pragma: no cover - compiled
    """arctan2 of float32 values, within 2.7e-7 rad of the exact angle (numpy's float32 arctan2:
    2.5e-7), written without branches so that the loops around it vectorise: numpy's own is
    scalar on CPUs without AVX-512 (62 ms for 2 M values on the 2-core AVX2 machine, this 1.6 ms).

    The angle of the octant's ratio t = min/max in [0, 1] is Cephes' atanf: above tan(π/8) it is
    π/4 + atan((t − 1)/(t + 1)), and a degree-9 odd polynomial on |t| ≤ tan(π/8); the octant and
    the quadrant then place it.
    """
    ax, ay = abs(x), abs(y)
    hi, lo = max(ax, ay), min(ax, ay)
    big = lo > np.float32(0.41421356) * hi
    num = lo - hi if big else lo
    den = lo + hi if big else hi
    t = num / max(den, np.float32(1e-37))  # 0/0 (a zero band) reads as angle 0
    z = t * t
    p = ((np.float32(8.05374449538e-2) * z - np.float32(1.38776856032e-1)) * z + np.float32(1.99777106478e-1)) * z
    r = (p - np.float32(3.33329491539e-1)) * z * t + t
    r = r + (np.float32(np.pi / 4) if big else np.float32(0))
    r = np.float32(np.pi / 2) - r if ay > ax else r
    r = np.float32(np.pi) - r if x < np.float32(0) else r
    return -r if y < np.float32(0) else r


def _inverse_2x2(m: np.ndarray, regularization: float) -> np.ndarray:
    """Inverse of per-pixel symmetric 2x2 matrices [[a, b], [b, c]] with Tikhonov regularisation.

    Returns the three distinct entries (3, H, W) of the inverse of M + λI, λ = reg·trace/2 + tiny.
    """
    a, b, c = m
    tr = a + c
    # relative term: edges get the normal-flow solution; absolute term (a fraction of the
    # information of well-textured pixels): flat pixels shrink towards zero instead of amplifying noise
    floor = float(np.percentile(tr, 90)) or float(tr.max()) or 1.0
    lam = np.float32(regularization) * tr * np.float32(0.5) + np.float32(regularization * floor)
    a, c = a + lam, c + lam
    det = a * c - b * b
    return np.stack([c / det, -b / det, a / det]).astype(np.float32)


class DisFlow:
    """OpenCV DIS optical flow against a fixed reference frame (the Lagrangian alternative).

    Parameters
    ----------
    reference : ndarray of float32, shape (H, W)
        Reference frame, luminance in [0, 1].
    preset : {"ultrafast", "fast", "medium"}
        DIS quality preset (medium by default: sub-pixel motion needs the refinement).
    """

    _PRESETS = {"ultrafast": 0, "fast": 1, "medium": 2}

    def __init__(self, reference: np.ndarray, preset: str = "medium") -> None:
        if preset not in self._PRESETS:
            raise ParameterError(f"flow.preset: expected one of {', '.join(self._PRESETS)}, got {preset!r}")
        self.frame_shape = reference.shape
        self._dis = cv2.DISOpticalFlow_create(self._PRESETS[preset])
        self._ref = _to_u8(reference)
        gx = cv2.Sobel(reference, cv2.CV_32F, 1, 0, ksize=3)
        gy = cv2.Sobel(reference, cv2.CV_32F, 0, 1, ksize=3)
        energy = cv2.GaussianBlur(gx * gx + gy * gy, (0, 0), 1.5)
        self.confidence = (energy / max(float(energy.max()), 1e-30)).astype(np.float32)

    def displacement(self, frame: np.ndarray) -> np.ndarray:
        """Displacement (2, H, W) in pixels of ``frame`` against the reference (see PhaseFlow)."""
        flow = self._dis.calc(self._ref, _to_u8(frame), None)
        return np.ascontiguousarray(flow.transpose(2, 0, 1), np.float32)


def _to_u8(img: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(img * 255.0), 0, 255).astype(np.uint8)


def make_flow(
    method: str, reference: np.ndarray, *, mask: np.ndarray | None = None, **options
) -> PhaseFlow | DisFlow | RegionFlow:
    """Build the displacement estimator named ``method`` ("phase" or "dis").

    With a ``mask`` (H, W), the estimator measures only the mask's bounding box plus a margin
    (:class:`RegionFlow`): the analysis weighs motion by the mask, so motion elsewhere is never used.
    """
    if method not in ("phase", "dis"):
        raise ParameterError(f"method: expected 'phase' or 'dis', got {method!r}")
    make = PhaseFlow if method == "phase" else DisFlow
    if mask is None:
        return make(reference, **options)
    h, w = reference.shape
    if method == "phase":
        top = max_levels((h, w))
        levels = options.get("levels")
        options = {**options, "levels": min(4, top) if levels is None else int(levels)}
        margin = 2 * _margin(options["levels"])  # the coarsest band's wavelength, twice, of real picture
    else:
        margin = 64
    region = object_region(mask, margin, 2 * margin)
    if region == (slice(0, h), slice(0, w)):
        return make(reference, **options)
    return RegionFlow(make(np.ascontiguousarray(reference[region]), **options), region, (h, w))


def object_region(mask: np.ndarray, margin: int, least: int) -> tuple[slice, slice]:
    """Rows and columns of the mask's support widened by ``margin`` px on each side (at least
    ``least`` px on each axis, within the frame); the whole frame for an empty mask."""
    h, w = mask.shape
    rows, cols = np.flatnonzero(mask.max(axis=1) > 0), np.flatnonzero(mask.max(axis=0) > 0)
    if not len(rows):
        return slice(0, h), slice(0, w)

    def span(lo: int, hi: int, n: int) -> slice:
        lo, hi = lo - margin, hi + 1 + margin
        grow = max(0, least - (hi - lo))
        lo, hi = lo - grow // 2, hi + grow - grow // 2
        return slice(max(0, lo), min(n, hi))

    return span(rows[0], rows[-1], h), span(cols[0], cols[-1], w)


class RegionFlow:
    """A displacement estimator run on one region of the frame: zero motion and confidence outside.

    The analysis filter weighs motion by the mask (zero off the object), so only the object's
    motion is ever used; measuring it on the object's bounding box plus a margin of real picture
    (two wavelengths of the coarsest band, then the estimator's own mirrored border) gives the same
    field on the object as the whole frame does, at the cost of the box (tests/test_flow.py).

    Parameters
    ----------
    inner : PhaseFlow or DisFlow
        The estimator, built on the region of the reference frame.
    region : (slice, slice)
        Rows and columns of the frame it covers.
    shape : (int, int)
        The whole frame's (H, W).
    """

    def __init__(self, inner: PhaseFlow | DisFlow, region: tuple[slice, slice], shape: tuple[int, int]) -> None:
        self.inner, self.region, self.frame_shape = inner, region, tuple(shape)
        self.confidence = np.zeros(shape, np.float32)
        self.confidence[region] = inner.confidence

    def __getattr__(self, name: str):
        return getattr(self.inner, name)  # levels, scales, ...

    def displacement(self, frame: np.ndarray) -> np.ndarray:
        """Displacement (2, H, W) of ``frame``, measured on the region (see :class:`PhaseFlow`)."""
        if frame.shape != self.frame_shape:
            raise ParameterError(f"flow: frame is {frame.shape[::-1]}, the reference is {self.frame_shape[::-1]}")
        return self.region_displacement(np.ascontiguousarray(frame[self.region]))

    def region_displacement(self, part: np.ndarray) -> np.ndarray:
        """Displacement (2, H, W) of a frame given as its region only (``frame[region]``)."""
        u = np.zeros((2, *self.frame_shape), np.float32)
        u[(slice(None), *self.region)] = self.inner.displacement(part)
        return u


# --- contrast-weighted filtering ---------------------------------------------------------------


def blur_factor(sigma: float) -> int:
    """Decimation used to blur with standard deviation ``sigma`` px: the largest power of two ≤ σ/4."""
    return int(2 ** max(0, int(np.floor(np.log2(max(sigma, 1.0) / 4.0)))))


def decimated_shape(shape: tuple[int, int], factor: int) -> tuple[int, int]:
    """(h, w) of a frame of ``shape`` decimated by ``factor`` (what :class:`ContrastFilter` returns)."""
    return max(1, round(shape[0] / factor)), max(1, round(shape[1] / factor))


def gaussian_blur(img: np.ndarray, sigma: float, factor: int | None = None) -> np.ndarray:
    """Gaussian blur of a 2-D float32 image, fast at large σ, returned on a decimated grid.

    The image is area-averaged down by ``factor`` (default :func:`blur_factor`), blurred there with
    σ/factor and returned at that size: with σ/factor ≥ 4 the result is smooth enough that
    :func:`upsample` recovers the full-resolution blur to well under a percent. At 720p and σ = 64
    this costs ~3 ms where a direct convolution costs ~445 ms.
    """
    factor = blur_factor(sigma) if factor is None else factor
    h, w = decimated_shape(img.shape, factor)
    small = img if factor == 1 else cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
    return cv2.GaussianBlur(small, (0, 0), sigma / factor, borderType=cv2.BORDER_REFLECT)


def upsample(img: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Bring a decimated image back to (H, W) (bilinear, pixel-centre aligned, matching INTER_AREA)."""
    if img.shape[:2] == tuple(shape):
        return img
    return cv2.resize(img, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)


class ContrastFilter:
    """The paper's contrast-weighted Gaussian filter: blur(w·u) / blur(w).

    Parameters
    ----------
    weight : ndarray of float32, shape (H, W)
        Per-pixel confidence (amplitude² of the reference bands, or gradient energy).
    sigma : float
        Standard deviation in pixels; 0 disables filtering.

    Notes
    -----
    The output lives on a grid decimated by :attr:`factor` (σ/factor ≥ 4, so nothing is lost);
    the weight's blur is computed once.
    """

    def __init__(self, weight: np.ndarray, sigma: float) -> None:
        self.shape = weight.shape
        self.sigma = float(sigma)
        self.weight = weight.astype(np.float32)
        if self.sigma > 0:
            self.factor = blur_factor(self.sigma)
            bw = gaussian_blur(self.weight, self.sigma, self.factor)
            self._inv_bw = (1.0 / np.maximum(bw, 1e-6 * float(bw.max()) + 1e-30)).astype(np.float32)
        else:
            self.factor = 1
            bw = self.weight
        #: confidence of each output value (the blurred weight), on the output grid
        self.confidence = (bw / max(float(bw.max()), 1e-30)).astype(np.float32)
        self.out_shape = decimated_shape(self.shape, self.factor)

    def apply(self, u: np.ndarray) -> np.ndarray:
        """Filter a displacement field (2, H, W); returns (2, h, w) on the decimated grid."""
        if self.sigma <= 0:
            return u
        return np.stack([gaussian_blur(c * self.weight, self.sigma, self.factor) * self._inv_bw for c in u])
