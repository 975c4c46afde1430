"""The plate's own motion in the modal basis: each mode's coordinate over the analysed frames, and how
it goes on after them.

The bank keeps every frame's filtered displacement u(t) on its grid, against the analysis's first
frame (the rest frame a render warps). The modes' shapes, measured by the same estimator and filter
onto that grid (the rest frame warped by each), give every frame's modal coordinates by weighted
least squares (the analysis's modal filter):
Re Σ φ_i q_i(t) is the object's filmed motion in the modes. Each coordinate is kept whole, not
band-limited: on kicked and struck scenes a band around each mode loses 9–24 % of the true
coordinate's motion (its onsets and the clip's own window), where the modal filter's noise is a few
per cent. q_i is complex: its real part is the coordinate, its imaginary part the Hilbert transform
(so that |q_i| is its envelope and a complex, operating shape renders as it moved).

At the clip's last frame each coordinate goes on as its mode's free motion, fitted over the last
stretch of the clip with the mode's pole: a plate continued past its end rings on without a seam, at
the mode's frequency and damping. (The same fit extends the clip at both ends before the Hilbert
transform, which would otherwise see the clip stop.)

References
----------
Davis, A., Chen, J. G. & Durand, F. (2015). Image-space modal bases for plausible manipulation of
objects in video. ACM Transactions on Graphics 34(6), 239. https://doi.org/10.1145/2816795.2818095
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from vfxmodal.math.spectra import frame_blocks

#: peak displacement (px) a shape is warped by to be measured: inside the flow's linear range (on the
#: demo bar it reads 0.9970-0.9972 of a global sub-pixel shift, an exact Fourier shift, from 0.01 to 1 px)
MEASURE_PEAK = 0.25


def measured_shapes(shapes: np.ndarray, rest: np.ndarray, measure, *, peak: float = MEASURE_PEAK) -> np.ndarray:
    """Mode shapes as the bank's own estimator measures them: each (real and imaginary) part of a
    shape warps the rest frame, and ``measure`` gives the filtered displacement it reads.

    Parameters
    ----------
    shapes : ndarray of complex, shape (K, H, W, 2)
        Displacement shapes, px per unit coordinate (x then y).
    rest : ndarray of float32, shape (H, W)
        The rest frame's luminance (the estimator's reference).
    measure : callable
        A frame (H, W) → the bank's filtered displacement (2, h, w) against ``rest``.
    peak : float
        The largest displacement (px) a part is warped by; the response is divided by its scale.

    Returns
    -------
    ndarray of complex128, shape (K, 2·h·w)
        x then y, in the order of the bank's volume, so that they compare with its displacements as
        they were measured.

    Notes
    -----
    A shape passed through the contrast filter alone leaves out what the estimator does to it: its
    bands see an edge's motion a few pixels onto the still background beside it, and on the demo
    bar the bank measured its true shapes at 0.965-0.986 of the filtered shapes' scale, 0.993-0.995
    of the measured ones' (correlation 0.9994-0.9997 and 0.9998). The warp is a cubic spline
    (OpenCV's remap rounds sub-pixel positions to 1/32 px: a 0.05 px shift read 38 % too large).
    """
    import scipy.ndimage as ndi

    h, w = rest.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    spline = ndi.spline_filter(np.asarray(rest, np.float64), order=3, mode="mirror")
    out = []
    for shape in shapes:
        scale = peak / max(float(np.abs(shape).max()), 1e-30)
        parts = []
        for part in (shape.real, shape.imag):
            if not np.any(part):
                parts.append(None)
                continue
            coords = [yy - scale * part[..., 1], xx - scale * part[..., 0]]
            warped = ndi.map_coordinates(spline, coords, order=3, prefilter=False, mode="mirror")
            parts.append(np.asarray(measure(warped.astype(np.float32)), np.float64).reshape(-1) / scale)
        size = next((p.size for p in parts if p is not None), None)
        if size is None:
            size = np.asarray(measure(np.asarray(rest, np.float32))).size
        re, im = (np.zeros(size) if p is None else p for p in parts)
        out.append(re + 1j * im)
    return np.stack(out)


def projection(shapes: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The weighted least-squares modal filter P = (ΦᴴWΦ)⁻¹ΦᴴW, (K, M) complex, for shapes Φ (K, M)
    and one weight per value (M,) (or per pixel, (M/2,): both components weigh alike)."""
    phi = np.asarray(shapes, np.complex128)
    w = np.asarray(weights, np.float64)
    if w.size * 2 == phi.shape[1]:
        w = np.concatenate([w, w])
    wp = np.conj(phi) * w[None]
    gram = wp @ phi.T
    gram += np.eye(len(gram)) * 1e-9 * max(float(np.trace(gram).real), 1e-30)
    return np.linalg.solve(gram, wp)


def raw_coordinates(volume, proj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every frame's projections a = Re(P)·u(t) and b = Im(P)·u(t), (T, K) each: the modal coordinate
    is analytic(a) + i·analytic(b) (the Hilbert transform commutes with the projection)."""
    pr = np.ascontiguousarray(proj.real, np.float32)
    pi = np.ascontiguousarray(proj.imag, np.float32)
    t = volume.shape[0]
    a = np.empty((t, len(proj)))
    b = np.empty((t, len(proj)))
    for start, block in frame_blocks(volume):
        flat = block.reshape(len(block), -1)
        a[start : start + len(block)] = flat @ pr.T
        b[start : start + len(block)] = flat @ pi.T
    return a, b


def free_damping(mode) -> float:
    """The damping ratio a mode's free motion is continued with: its measured damping, or, where the
    clip did not resolve it and the mode file holds an upper bound (ζ + 2σ), the estimate under the
    bound (ζ, at least 0): a bound would ring the plate down faster than anything it showed."""
    if mode.damping_resolved or not np.isfinite(mode.damping_error):
        return float(mode.damping)
    return max(float(mode.damping) - 2 * float(mode.damping_error), 0.0)


def pole(frequency: float, damping: float, fps: float) -> complex:
    """λ = exp((−ζω + iω_d)/fps): one frame of a mode's free motion (analytic), for its damped
    frequency ω_d = 2πf and damping ratio ζ < 1 (ω = ω_d/√(1−ζ²), as :mod:`vfxmodal.math.simulate` reads
    a mode)."""
    zeta = min(max(float(damping), 0.0), 0.999)
    omega_d = 2 * np.pi * frequency
    return complex(np.exp((-zeta * omega_d / np.sqrt(1 - zeta**2) + 1j * omega_d) / fps))


def _free_fit(x: np.ndarray, lam: complex) -> tuple[float, complex]:
    """Least squares x[n] ≈ m + Re(C·λⁿ) over n = 0..L−1: (m, C)."""
    n = np.arange(len(x))
    z = lam**n
    design = np.stack([np.ones(len(x)), z.real, -z.imag], 1)
    (m, cr, ci), *_ = np.linalg.lstsq(design, x, rcond=None)
    return float(m), complex(cr, ci)


def _extended(x: np.ndarray, lam: complex, stretch: int, pad: int) -> np.ndarray:
    """``x`` with ``pad`` samples of its free motion before and after it (fitted over ``stretch``
    samples at each end)."""
    m1, c1 = _free_fit(x[-stretch:], lam)
    after = m1 + (c1 * lam ** np.arange(stretch, stretch + pad)).real
    m0, c0 = _free_fit(x[:stretch][::-1], 1 / lam)  # backwards in time the pole is 1/λ
    before = (m0 + (c0 * (1 / lam) ** np.arange(stretch, stretch + pad)).real)[::-1]
    return np.concatenate([before, x, after])


def continued(x: np.ndarray, lam: complex, *, stretch: int, margin: int, after: int) -> np.ndarray:
    """A coordinate's analytic signal over its frames and ``after`` frames of its free motion past them
    (pole ``lam``, fitted over the last ``stretch`` frames), length len(x) + after.

    The series is extended by ``margin + after`` frames of free motion at each end, and the outer
    ``margin`` tapered to zero, so that the Hilbert transform never sees the clip stop; its real part is
    ``x`` exactly."""
    pad = margin + after
    ext = _extended(x, lam, stretch, pad)
    taper = 0.5 - 0.5 * np.cos(np.pi * np.arange(margin) / margin)
    ext[:margin] *= taper
    ext[len(ext) - margin :] *= taper[::-1]
    z = _analytic(ext)[pad : pad + len(x) + after]
    z.real[: len(x)] = x  # exact (the taper never reaches the clip)
    return z


def _analytic(x: np.ndarray) -> np.ndarray:
    """The analytic signal x + i·H[x] of a real series (its real part is x)."""
    n = len(x)
    h = np.zeros(n)
    h[0] = 1
    h[1 : (n + 1) // 2] = 2
    if n % 2 == 0:
        h[n // 2] = 1
    return scipy.fft.ifft(scipy.fft.fft(x) * h)


def plate_coordinates(
    volume,
    weights: np.ndarray,
    shapes: np.ndarray,
    frequencies: np.ndarray,
    dampings: np.ndarray,
    fps: float,
    *,
    after: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The modes' coordinates over the analysed frames and ``after`` frames past them.

    Parameters
    ----------
    volume : ndarray or DiskVolume of float32, shape (T, 2, N)
        A bank's filtered displacements (against its first frame), px.
    weights : ndarray, shape (N,)
        The bank's pixel weights.
    shapes : ndarray of complex, shape (K, 2·N)
        The modes' shapes as the bank measures them (:func:`measured_shapes`).
    frequencies, dampings : ndarray, shape (K,)
        The modes' (damped) frequencies, Hz, and damping ratios.
    fps : float
        Capture rate, Hz.
    after : int
        Frames past the last analysed one to continue into (the modes ringing freely).

    Returns
    -------
    q : ndarray of complex128, shape (T + after, K)
        Each mode's coordinate about its mean over the clip (real part) with its Hilbert transform
        (imaginary part): Re Σ φ_i q_i(t) is the modes' motion about the object's mean position.
    offset : ndarray of complex128, shape (K,)
        The mean coordinate: the object's mean position seen from the first (rest) frame, so that
        Re Σ φ_i (q_i(t) + offset_i) is the motion against the rest frame, as the bank measured it.
    """
    t = volume.shape[0]
    a, b = raw_coordinates(volume, projection(shapes, weights))
    offset = a.mean(axis=0) + 1j * b.mean(axis=0)
    q = np.zeros((t + after, len(frequencies)), complex)
    for k, (f, zeta) in enumerate(zip(frequencies, dampings, strict=True)):
        lam, stretch, margin = pole(f, zeta, fps), *_lengths(f, fps, t)
        for x, unit in ((a[:, k], 1.0), (b[:, k], 1j)):
            if np.any(x):
                q[:, k] += unit * continued(x - x.mean(), lam, stretch=stretch, margin=margin, after=after)
    return q, offset


def _lengths(frequency: float, fps: float, frames: int) -> tuple[int, int]:
    """Frames a free-motion fit reads (four periods, at most half the clip) and the margin the Hilbert
    transform is kept away from (four periods, at least 32 frames)."""
    period = fps / max(float(frequency), 1e-9)
    return int(min(max(8, round(4 * period)), max(8, frames // 2))), int(max(32, round(4 * period)))


def predicted(x: np.ndarray, frequency: float, damping: float, fps: float, *, split: int) -> tuple[np.ndarray, float]:
    """How far a mode predicts its own coordinate: ``x`` (T,) continued from its first ``split`` frames
    alone as the mode's free motion, against what it did after them.

    Returns the prediction (T − split,) and its RMS error relative to the RMS of ``x[split:]`` about
    the first part's mean (0: predicted exactly; 1: no better than standing still). A free decay is
    predicted; a mode kicked at random again after ``split`` is not, past the next kick."""
    head = x[:split]
    mean = float(head.mean())
    stretch, margin = _lengths(frequency, fps, split)
    z = continued(head - mean, pole(frequency, damping, fps), stretch=stretch, margin=margin, after=len(x) - split)
    guess = z.real[split:] + mean
    truth = x[split:]
    scale = float(np.sqrt(np.mean((truth - mean) ** 2)))
    return guess, float(np.sqrt(np.mean((guess - truth) ** 2)) / max(scale, 1e-30))
