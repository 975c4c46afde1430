"""Mode shapes at the plate's own resolution, and the matte of the object they move.

The mode bank (:func:`vfxmodal.analysis.compute_mode_bank`) measures motion smoothed over σ
(3 % of the frame) on a decimated grid: enough to find the modes and fit their poles, but a shape
read from it is the object's motion smeared over σ, and where the background has no texture the
contrast-weighted filter carries the object's motion across it (on the real 32 Hz fork, 57 % of the
frame moved in a render). This module reads the plate once more, at full resolution, and asks of
every pixel whether its **own intensity** changes in time with each selected mode:

1. **Projection.** Every pixel's luminance I(p, t) is projected on each mode's own motion over time:
   its modal coordinate from the bank, band-limited around the mode into an analytic signal
   z_k(t) (:func:`vfxmodal.math.modal_fit.band_limited`). The joint least-squares coefficients
   c_k(p) of I ≈ Ī + Re Σ c_k z_k are that pixel's intensity change per unit of mode k. The same
   projection on **null kernels** — z_k shifted in frequency by several of its band-widths, so that
   they share its statistics but none of its motion — measures the pixel's own noise near the mode
   (the median over the nulls: one of them may land on another mode). Kernels are orthogonal to a
   constant and a linear trend, so the still picture and slow drift contribute nothing.
2. **Significance.** A pixel takes part in mode k when |c_k|² rises ``SIGNIFICANT`` times above its
   noise (a Wiener gain 1 − κ·noise/|c|²). Static pixels — the background next to the object, a
   textured strip inside a generous mask — do not change, however the flow's filters blur motion
   across them. The union over the modes, smoothed along the rest frame's edges (a string
   observed in pieces is one string), is where the object is.
3. **The matte** (:func:`object_matte`): each connected region of significant pixels is refined to
   the image's edges. A lossy codec drags a few pixels of background along with a moving edge (its
   motion compensation works in blocks), so the moving region is a little wider than the object;
   GrabCut (Rother, Kolmogorov & Blake 2004), seeded with that region, snaps it to the object's own
   colour edges. Thin structures inside that band, which a graph cut trims, keep the cut or the
   pixels that do not look like the still background around them, whichever keeps more while it
   still looks like an object (not crumbs); regions the colours cannot separate stay as they move.
4. **Shapes** (:func:`aperture_shapes`): with small motion, I(p, t) ≈ I₀(p) − ∇I₀(p)·u(p, t), so
   each pixel gives one linear constraint ∇I₀·φ_k = −c_k on the mode's displacement φ_k (the
   optical-flow constraint, in the frequency domain). The constraints are solved in least squares
   over a Gaussian neighbourhood **inside the matte** (so nothing outside the object takes part), per
   eigen-direction of the aggregated structure tensor: along an edge the motion is unobservable (the
   aperture problem) and is left at zero instead of being filled with amplified noise; a direction
   is kept only where it carries at least 10–30 % of the stronger one's information and its
   projection rises above the nulls'. Where the object has no texture of its own, the solution of
   a wider neighbourhood (still inside the matte) fills in.
5. **Each pixel's own share** (:func:`own_share`): the neighbourhood's motion is the part's, and the
   matte holds a rim of background beside a thin object (pixels its edge passes over, pixels the
   codec changes with the edge's). A pixel moves with the share of that motion its own texture,
   carried by it, would explain of its intensity change (read about the object's mean position,
   :func:`centre`), unless its colour shows the object (:func:`shows_object`: an anti-aliased edge).

References
----------
Rother, C., Kolmogorov, V. & Blake, A. (2004). "GrabCut": interactive foreground extraction using
iterated graph cuts. ACM Transactions on Graphics 23(3), 309–314. https://doi.org/10.1145/1015706.1015720
Lucas, B. D. & Kanade, T. (1981). An iterative image registration technique with an application to
stereo vision. Proceedings of IJCAI'81, 674–679.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import cv2
import numpy as np
import scipy.ndimage as ndi

from vfxmodal.math.modal_fit import band_limited

log = logging.getLogger("vfxmodal")

#: a pixel takes part in a mode when its power at the mode is this many times its noise (as the bank's)
SIGNIFICANT = 4.0
#: null kernels per mode, and their frequency offsets in units of the mode's band half-width, nearest
#: first: beyond 3 the shifted band (raised-cosine edges at 1.5 half-widths) shares nothing with the
#: mode's own; offsets whose band would leave 0..Nyquist are skipped. The nulls stay this close
#: because a lossy codec's noise is far from white (its flicker grows towards low frequencies); where
#: one lands on another mode, that mode's motion is projected out of it (below)
NULLS = 4
NULL_OFFSETS = tuple(s * (3.0 + 1.5 * i) for i in range(12) for s in (1, -1))
#: σ (px) of the smoothing of the significance before it is thresholded at one half, and the length
#: (px, σ along the edge) of the smoothing along the rest frame's edges
SUPPORT_BLUR = 1.5
SUPPORT_ALONG = 4.0
#: the smoothed significance a pixel of the moving region reaches
SUPPORT_LEVEL = 0.35
#: a region this thin (px, twice its largest inner distance) is a thin structure (a string, a cable): a
#: graph cut or a colour test would break it, so it is kept as it moves
THIN = 8.0
#: smallest connected region of moving pixels that is kept (px), and how far its summed power must rise
#: over its summed noise at least (more for a small region, see :func:`region_threshold`)
MIN_REGION = 32
MIN_REGION_SNR = SIGNIFICANT
#: rms gradient (display-encoded luminance per px, Sobel) under which a region's rest frame is flat: two
#: 8-bit code values a pixel. Motion changes intensity only through texture, so what changes at a mode's
#: frequency in a region that flat is a brightness change (a codec's blocks flickering with its rate
#: control: the real 64 Hz fork's background specks, 0.03–0.76 code values a pixel), not motion; the
#: flattest moving object of the scene family has 9.9, the fork's tines 12.5
FLAT_GRADIENT = 2 / 255
#: pixels of a lossy codec's transform block (8×8), whose pixels flicker together: a region of n px
#: holds about n / CODEC_BLOCK independent samples of noise
CODEC_BLOCK = 64
#: chance of keeping, anywhere in the frame, a region of pure noise
FALSE_REGION = 0.01
#: a region is refined by GrabCut when the cut keeps at least this share of it; else by whichever of
#: the cut and the colour test keeps more while at least COHERENT of what it keeps lies in pieces an
#: object could be (MIN_REGION px or more: a thin object inside the band a codec dragged along with
#: it); else it is kept as it moves. A refinement that leaves crumbs is cutting through an object
#: whose colours are like its background's, not trimming what the codec dragged
REFINE_KEEP = 0.5
COHERENT = 0.75
#: the colour test: a moving pixel is the object's unless it lies within this many standard
#: deviations of the still background around it (σ of that neighbourhood, px)
COLOUR_SIGMAS = 2.5
COLOUR_REACH = 6.0
#: σ (px) of the neighbourhoods the shape is solved over, finest first: a wider one fills where a
#: finer one has too little texture
SHAPE_SCALES = (4.0, 16.0, 64.0)
#: a direction of motion is used where its information is at least LO and fully from HI of the
#: stronger direction's: phase and gradient constraints of an edge mixed with the texture behind it
#: point a few degrees off its normal (6° on the guitar's strings), which a direction with 3 % of the
#: information would amplify thirty-fold
APERTURE_LO, APERTURE_HI = 0.1, 0.3
#: a pixel just outside the matte moves with the object when its colour is at least this far from the
#: still background's towards the object's (it is partly covered: the object's anti-aliased edge)
EDGE_COVER = 0.3
#: edge directions the along-edge smoothing tells apart (over π)
EDGE_ORIENTATIONS = 8
#: σ (px) along the rest frame's edges over which a pixel's own share of the motion is measured
SHARE_ALONG = 4.0
#: the share of its neighbourhood's motion from which a pixel moves fully with it (less: in
#: proportion): an object's own edges show 0.9-1 of it (a moving edge's change saturates a little,
#: the demo bar's edges 0.95 on average), the pixels beside a 4 px string that its edge passes over or
#: the codec's blocks carry along 0.27-0.4 (scene family, seed 202134)
SHARE_FULL = 0.6
#: bytes of projections accumulated at once; a larger frame is projected a band of rows per pass
PROJECTION_BYTES = 256 * 2**20


@dataclass
class Kernels:
    """The temporal kernels the plate is projected on (see :func:`mode_kernels`).

    Attributes
    ----------
    rows : ndarray of complex128, shape (G, T)
        K mode kernels z̄_k(t), then each mode's null kernels, all orthogonal to 1 and t.
    gram : ndarray of complex128, shape (K, K)
        Γ_kl = Σ_t z_k z̄_l of the mode signals.
    nulls : list of slice
        Rows of ``rows`` holding mode k's null kernels.
    """

    rows: np.ndarray
    gram: np.ndarray
    nulls: list[slice]

    @property
    def count(self) -> int:
        return len(self.gram)


def fit_band(frequencies: np.ndarray, k: int, resolution: float) -> float:
    """Half-width (Hz) of the band around mode ``k`` in which its motion is read: ±max(5 bins, 10 %),
    at most 0.45× the distance to the nearest other mode, at least 2 bins."""
    f = np.asarray(frequencies, float)
    half = max(5 * resolution, 0.1 * f[k])
    others = np.abs(np.delete(f, k) - f[k])
    if others.size:
        half = min(half, 0.45 * float(others.min()))
    return max(half, 2 * resolution)


def mode_kernels(q: np.ndarray, fps: float, frequencies: np.ndarray, resolution: float) -> Kernels:
    """Mode and null kernels from the modes' coordinates.

    Parameters
    ----------
    q : ndarray, shape (T, K)
        Modal coordinate of every frame (the bank's modal filter).
    fps : float
        Capture rate, Hz.
    frequencies : ndarray, shape (K,)
        The modes' frequencies, Hz.
    resolution : float
        Frequency resolution fps / T, Hz.
    """
    t, k = q.shape
    nyq = fps / 2
    halves = [fit_band(frequencies, i, resolution) for i in range(k)]
    z = np.stack([band_limited(q[:, i], fps, frequencies[i], halves[i]) for i in range(k)])
    # unit energy: the coefficients' scale is arbitrary (shapes are normalised later), and the joint
    # solve's conditioning then depends on how alike the modes' motions are, not on how strong
    z /= np.maximum(np.linalg.norm(z, axis=1, keepdims=True), 1e-300)
    time = np.arange(t) / fps
    rows, nulls = [np.conj(z)], []
    start = k
    for i in range(k):
        f, h = frequencies[i], halves[i]

        offsets = [d * h for d in NULL_OFFSETS if 0 < f + d * h - 1.5 * h and f + d * h + 1.5 * h < nyq][:NULLS]
        scale = 2.0 / max(float((np.abs(z[i]) ** 2).sum()), 1e-300)
        block = np.stack([np.conj(z[i]) * np.exp(-2j * np.pi * d * time) * scale for d in offsets]) if offsets else None
        if block is not None:
            rows.append(block)
        nulls.append(slice(start, start + (0 if block is None else len(block))))
        start += 0 if block is None else len(block)
    rows = np.concatenate(rows)
    # every kernel sees nothing of a still picture or a slow drift, and the nulls nothing of any
    # selected mode's own motion (Re and Im of each z span its real motion at any phase)
    trend = np.stack([np.ones(t), np.linspace(-1.0, 1.0, t)])
    basis = np.linalg.qr(trend.T)[0].T
    rows = rows - (rows @ basis.T) @ basis
    full = np.linalg.qr(np.concatenate([trend, z.real, z.imag]).T)[0].T
    rows[k:] -= (rows[k:] @ full.T) @ full
    return Kernels(rows, z @ np.conj(z).T, nulls)


def project(frames, kernels: Kernels, shape: tuple[int, int], block: int = 16) -> np.ndarray:
    """Σ_t I(p, t) · row(t) for every kernel row and pixel, in one pass over ``frames``.

    Parameters
    ----------
    frames : iterable of ndarray of float32, shape (h, w)
    kernels : Kernels
    shape : (h, w)

    Returns
    -------
    ndarray of complex64, shape (G, h, w)
    """
    g = len(kernels.rows)
    h, w = shape
    real = np.concatenate([kernels.rows.real, kernels.rows.imag]).astype(np.float32)
    acc = np.zeros((2 * g, h * w), np.float32)
    buf = np.empty((block, h * w), np.float32)
    n = t0 = 0
    for frame in frames:
        buf[n] = frame.reshape(-1)
        n += 1
        if n == block:
            acc += real[:, t0 : t0 + n] @ buf[:n]
            t0, n = t0 + n, 0
    if n:
        acc += real[:, t0 : t0 + n] @ buf[:n]
    return (acc[:g] + 1j * acc[g:]).astype(np.complex64).reshape(g, h, w)


def coefficients(projections: np.ndarray, kernels: Kernels) -> tuple[np.ndarray, list[np.ndarray]]:
    """Joint least-squares coefficients c_k (K, h, w) of I ≈ Ī + Re Σ c_k z_k, and each mode's null
    projections (J, h, w) in the same units."""
    k = kernels.count
    p = projections[:k].reshape(k, -1).astype(np.complex128)
    energy = np.abs(np.diag(kernels.gram))
    live = energy > 1e-12 * max(float(energy.max()), 1e-300)  # a mode whose coordinate is all zero is left out
    c = np.zeros(p.shape, np.complex128)
    if live.any():
        c[live] = 2 * np.linalg.solve(kernels.gram[np.ix_(live, live)].T, p[live])
    c = c.reshape(projections[:k].shape).astype(np.complex64)
    return c, [projections[s] for s in kernels.nulls]


def significance(c: np.ndarray, nulls: np.ndarray) -> np.ndarray:
    """Wiener gain clip(1 − κ·noise/|c|², 0, 1) (h, w) of one mode's coefficients against the median
    power of its null projections (J, h, w); all zero without nulls."""
    if not len(nulls):
        return np.zeros(c.shape, np.float32)
    noise = np.median(np.abs(nulls) ** 2, axis=0)
    power = np.abs(c) ** 2
    gain = np.clip(1.0 - SIGNIFICANT * noise / np.maximum(power, 1e-30), 0.0, 1.0)
    return np.where(power > 0, gain, 0.0).astype(np.float32)


# --- where the object is ------------------------------------------------------------------------


def _gradients(luma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """∂I/∂x, ∂I/∂y of a frame (Sobel, per pixel)."""
    return (
        cv2.Sobel(luma, cv2.CV_32F, 1, 0, ksize=3, scale=0.125),
        cv2.Sobel(luma, cv2.CV_32F, 0, 1, ksize=3, scale=0.125),
    )


def _edge_directions(luma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's edge direction, quantised to :data:`EDGE_ORIENTATIONS` steps over π (int (h, w)),
    and whether the rest frame has an edge there (the structure tensor's coherence over 2 px
    is over 0.5; bool (h, w))."""
    gx, gy = _gradients(luma)
    jxx = cv2.GaussianBlur(gx * gx, (0, 0), 2.0)
    jxy = cv2.GaussianBlur(gx * gy, (0, 0), 2.0)
    jyy = cv2.GaussianBlur(gy * gy, (0, 0), 2.0)
    edge = 0.5 * np.arctan2(2 * jxy, jxx - jyy) + np.pi / 2  # the edge runs across the dominant gradient
    coherence = np.hypot(jxx - jyy, 2 * jxy) / np.maximum(jxx + jyy, 1e-12)
    step = np.pi / EDGE_ORIENTATIONS
    return np.mod(np.rint(edge / step), EDGE_ORIENTATIONS).astype(int), coherence > 0.5


def _line_blurs(img: np.ndarray, directions: tuple[np.ndarray, np.ndarray], sigma: float):
    """(the edge pixels of one direction, ``img`` under a line Gaussian of σ ``sigma`` along it and
    0.7 px across) for each direction some edge pixel has."""
    which, edge = directions
    r = int(np.ceil(3 * sigma))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float32)
    img = np.ascontiguousarray(img, np.float32)
    for i in range(EDGE_ORIENTATIONS):
        sel = (which == i) & edge
        if not sel.any():
            continue
        a = i * np.pi / EDGE_ORIENTATIONS
        along, across = xx * np.cos(a) + yy * np.sin(a), -xx * np.sin(a) + yy * np.cos(a)
        kern = np.exp(-0.5 * (along / sigma) ** 2 - 0.5 * (across / 0.7) ** 2)
        yield sel, cv2.filter2D(img, cv2.CV_32F, kern / kern.sum(), borderType=cv2.BORDER_REFLECT)


def _along_edges(img: np.ndarray, luma: np.ndarray, sigma: float) -> np.ndarray:
    """``img`` raised to its smoothing along the rest frame's edges (a line Gaussian of σ ``sigma``
    along each pixel's edge direction, 0.7 px across) where the frame has an edge; ``img`` elsewhere."""
    out = img.copy()
    for sel, smooth in _line_blurs(img, _edge_directions(luma), sigma):
        out[sel] = np.maximum(out[sel], smooth[sel])
    return out


def _smooth_along(img: np.ndarray, directions: tuple[np.ndarray, np.ndarray], sigma: float) -> np.ndarray:
    """``img`` (h, w) or (h, w, channels) smoothed along the rest frame's edges (as
    :func:`_along_edges`) where it has one, over 0.7 px isotropically elsewhere: an edge's profile
    across it is kept."""
    out = cv2.GaussianBlur(np.ascontiguousarray(img, np.float32), (0, 0), 0.7)
    for sel, smooth in _line_blurs(img, directions, sigma):
        out[sel] = smooth[sel]
    return out


def region_threshold(size: np.ndarray, frame_pixels: int) -> np.ndarray:
    """The power-to-noise ratio a region of ``size`` px must reach to be motion, not chance.

    A region of n px holds about n_e = n / :data:`CODEC_BLOCK` independent noise samples, so that
    the ratio of its summed power to its noise is Γ(n_e)/n_e for pure noise; the threshold is that
    distribution's tail at :data:`FALSE_REGION` shared over the frame's blocks (a Bonferroni bound),
    and at least :data:`MIN_REGION_SNR` (in a 640×420 frame: 13× for a lone 8×8 block, 5× for four, 4× from ten).
    """
    import scipy.stats  # imported on use (start-up of commands that never analyse)

    blocks = max(1.0, frame_pixels / CODEC_BLOCK)
    n = np.maximum(1.0, np.asarray(size, float) / CODEC_BLOCK)
    return np.maximum(MIN_REGION_SNR, scipy.stats.gamma.isf(FALSE_REGION / blocks, n) / n)


def moving_region(gains: np.ndarray, power: np.ndarray, noise: np.ndarray, luma: np.ndarray) -> np.ndarray:
    """Where any mode moves the picture: bool (h, w).

    ``gains`` (K, h, w) are the modes' significance, ``power`` and ``noise`` (K, h, w) each mode's
    |c|² and null power. The union of the gains is smoothed (isotropically and along the rest
    frame's edges) and thresholded at :data:`SUPPORT_LEVEL`; regions under :data:`MIN_REGION` px, or
    in which no mode's summed power rises over its summed noise as far as a region of its size
    must (:func:`region_threshold`: a codec block flickering by chance does not), or whose rest
    frame is flat (rms gradient under :data:`FLAT_GRADIENT`: nothing there can show a motion) are
    dropped; small holes are filled.
    """
    union = gains.max(axis=0) if len(gains) else np.zeros(luma.shape, np.float32)
    iso = cv2.GaussianBlur(union, (0, 0), SUPPORT_BLUR)
    smooth = _along_edges(iso, luma, SUPPORT_ALONG)
    region = smooth > SUPPORT_LEVEL
    lab, n = ndi.label(region)
    if n:
        idx = np.arange(1, n + 1)
        size = ndi.sum(region, lab, idx)
        snr = np.max(
            [ndi.sum(p, lab, idx) / np.maximum(ndi.sum(n, lab, idx), 1e-30) for p, n in zip(power, noise, strict=True)],
            axis=0,
        )
        gx, gy = _gradients(luma)
        texture = ndi.sum(gx * gx + gy * gy, lab, idx) / size
        keep = np.zeros(n + 1, bool)
        keep[1:] = (size >= MIN_REGION) & (snr >= region_threshold(size, region.size)) & (texture >= FLAT_GRADIENT**2)
        region = keep[lab]
    return fill_small_holes(region)


def fill_small_holes(region: np.ndarray, share: float = 0.1, least: int = 64) -> np.ndarray:
    """``region`` with its holes filled where a hole is under ``share`` of the region around it (or
    ``least`` px): the textureless inside of an object, not the background between two strings."""
    holes = ndi.binary_fill_holes(region) & ~region
    if not holes.any():
        return region
    lab, n = ndi.label(holes)
    size = ndi.sum(holes, lab, np.arange(1, n + 1))
    owner, _ = ndi.label(region | holes)
    around = ndi.sum(region, owner, np.arange(1, owner.max() + 1))
    keep = np.zeros(n + 1, bool)
    for i, sl in enumerate(ndi.find_objects(lab), 1):
        o = owner[sl][lab[sl] == i][0]
        keep[i] = size[i - 1] <= max(least, share * around[o - 1])
    return region | keep[lab]


def _grabcut(component: np.ndarray, rgb8: np.ndarray, band: int = 10, iterations: int = 5) -> np.ndarray | None:
    """GrabCut of a crop seeded with ``component`` as probable foreground and a band around it as
    probable background; None when OpenCV cannot cut it (too few pixels of one kind)."""
    init = np.full(component.shape, cv2.GC_BGD, np.uint8)
    init[ndi.binary_dilation(component, iterations=band)] = cv2.GC_PR_BGD
    init[component] = cv2.GC_PR_FGD
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.setRNGSeed(0)  # its colour models start from k-means++: the same picture gives the same matte
    try:
        cv2.grabCut(rgb8, init, None, bgd, fgd, iterations, cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        return None
    return (init == cv2.GC_FGD) | (init == cv2.GC_PR_FGD)


def _coherent(kept: np.ndarray, region: np.ndarray) -> bool:
    """Whether what a refinement keeps of ``region`` looks like objects: at least :data:`COHERENT` of
    its pixels in pieces of :data:`MIN_REGION` px or more (crumbs are a cut through a texture like
    the background's), and at least the share of the region a 1 px object would keep inside a band
    of one codec block dragged along on either side of it (1/17)."""
    n = float(kept.sum())
    if n < region.sum() / (1 + 2 * np.sqrt(CODEC_BLOCK)):
        return False
    lab, pieces = ndi.label(kept)
    sizes = ndi.sum(kept, lab, np.arange(1, pieces + 1))
    return float(sizes[sizes >= MIN_REGION].sum()) >= COHERENT * n


def _unlike_background(component: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """Pixels of ``component`` whose colour lies more than :data:`COLOUR_SIGMAS` standard deviations
    from the still pixels around it (a normalised Gaussian of σ :data:`COLOUR_REACH`, four times wider
    where that has no still pixels)."""
    still = ~ndi.binary_dilation(component, iterations=2)
    mean = var = None
    for reach in (COLOUR_REACH, 4 * COLOUR_REACH):
        g = lambda x, s=reach: cv2.GaussianBlur(x.astype(np.float32), (0, 0), s)  # noqa: E731
        w = np.maximum(g(still), 1e-6)[:, :, None]
        m = np.dstack([g(rgb[:, :, c] * still) for c in range(3)]) / w
        v = np.dstack([g(rgb[:, :, c] ** 2 * still) for c in range(3)]) / w - m**2
        if mean is None:
            mean, var, covered = m, v, w[:, :, 0] > 0.05
        else:
            mean[~covered], var[~covered] = m[~covered], v[~covered]
    d = np.sqrt(((rgb - mean) ** 2 / np.maximum(var, 1e-5)).mean(axis=2))
    return component & (d > COLOUR_SIGMAS)


def object_matte(region: np.ndarray, rgb: np.ndarray, *, margin: int = 30) -> np.ndarray:
    """The object's matte from the moving region, refined to the rest frame's edges: bool (h, w).

    Parameters
    ----------
    region : ndarray of bool, shape (h, w)
        Where the modes move the picture (:func:`moving_region`).
    rgb : ndarray of float32, shape (h, w, 3)
        The rest frame, display-encoded, in [0, 1].
    margin : int
        Picture (px) around each region given to the refinement.

    Each connected region is refined on its own crop: by GrabCut when the cut keeps at least
    :data:`REFINE_KEEP` of it (a compact object with an edge of its own colour), else by whichever of
    the cut and the colour test keeps more while it is :func:`_coherent` (a thin structure inside the
    band a codec dragged along, which a graph cut trims), else it is kept as it moves (an object the
    colours do not tell from its background).
    """
    rgb = np.clip(np.asarray(rgb, np.float32), 0.0, 1.0)
    rgb8 = np.ascontiguousarray((rgb[:, :, ::-1] * 255).astype(np.uint8))
    h, w = region.shape
    lab, n = ndi.label(region)
    out = np.zeros(region.shape, bool)
    for i, sl in enumerate(ndi.find_objects(lab), 1):
        y0, y1 = max(0, sl[0].start - margin), min(h, sl[0].stop + margin)
        x0, x1 = max(0, sl[1].start - margin), min(w, sl[1].stop + margin)
        comp = lab[y0:y1, x0:x1] == i
        size = comp.sum()
        thin = 2 * float(ndi.distance_transform_edt(comp).max()) <= THIN
        cut = None if thin else _grabcut(comp, np.ascontiguousarray(rgb8[y0:y1, x0:x1]))
        if thin:
            how, keep = "nothing (a thin structure)", comp
        elif cut is not None and (cut & comp).sum() >= REFINE_KEEP * size:
            how, keep = "colour edges", cut
        else:
            unlike = ndi.binary_closing(_unlike_background(comp, rgb[y0:y1, x0:x1]), iterations=1) & comp
            # whichever keeps more of the region while it still looks like an object
            candidates = [("colour edges", cut & comp)] if cut is not None else []
            candidates = [c for c in [*candidates, ("colours unlike the background", unlike)] if _coherent(c[1], comp)]
            how, keep = max(candidates, key=lambda c: int(c[1].sum()), default=("as it moves", comp))
        log.debug("object region %d (%d px at %d,%d): refined by %s to %d px", i, size, x0, y0, how, keep.sum())
        out[y0:y1, x0:x1] |= keep
    # what a refinement cut into crumbs is not an object
    lab, n = ndi.label(out)
    if n:
        keep = np.zeros(n + 1, bool)
        keep[1:] = ndi.sum(out, lab, np.arange(1, n + 1)) >= MIN_REGION
        out = keep[lab]
    return fill_small_holes(out)


# --- the shapes -------------------------------------------------------------------------------------


#: σ (px) from which a blur runs on a grid σ/4 coarser (area-averaged down, bilinear up): the box adds
#: 1/192 of σ² to the variance, and a 64 px blur costs what a 4 px one does
COARSE_BLUR = 8.0


def _blur(x: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of every leading plane of a real array (..., h, w)."""
    flat = x.reshape(-1, *x.shape[-2:])
    h, w = flat.shape[-2:]
    step = int(sigma // 4) if sigma >= COARSE_BLUR else 1
    if step > 1 and min(h, w) >= 4 * step:
        size = (-(-w // step), -(-h // step))

        def one(p):
            small = cv2.resize(p, size, interpolation=cv2.INTER_AREA)
            small = cv2.GaussianBlur(small, (0, 0), sigma * size[0] / w, sigmaY=sigma * size[1] / h)
            return cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)
    else:

        def one(p):
            return cv2.GaussianBlur(p, (0, 0), sigma)

    out = np.stack([one(np.ascontiguousarray(p, np.float32)) for p in flat])
    return out.reshape(x.shape)


def _cblur(x: np.ndarray, sigma: float) -> np.ndarray:
    return _blur(x.real, sigma) + 1j * _blur(x.imag, sigma)


def aperture_solve(tensor: np.ndarray, rhs: np.ndarray, null_rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel least squares φ of tensor·φ = rhs, direction by direction.

    Parameters
    ----------
    tensor : ndarray, shape (3, h, w)
        Aggregated structure tensor [[a, b], [b, c]] as (a, b, c).
    rhs : ndarray of complex, shape (2, h, w)
        Aggregated right-hand side.
    null_rhs : ndarray of complex, shape (J, 2, h, w)
        The same aggregation of the null projections (the noise of ``rhs``).

    Returns
    -------
    phi : ndarray of complex64, shape (2, h, w)
    information : ndarray of float32, shape (h, w)
        The stronger eigenvalue (the information the solution rests on).
    gain : ndarray of float32, shape (h, w)
        The stronger direction's Wiener gain (how far the solution rises above its noise).

    Each eigen-direction v_i of the tensor contributes g_i·(v_iᵀ rhs)/λ_i·v_i. The weaker direction is
    weighed by a smooth step of λ₂/λ₁ from :data:`APERTURE_LO` to :data:`APERTURE_HI` (along an edge it
    is not observed), and each by a Wiener gain of its projection against the nulls'.
    """
    a, b, c = (np.asarray(t, np.float64) for t in tensor)
    half_tr = (a + c) / 2
    d = np.sqrt(((a - c) / 2) ** 2 + b**2)
    l1, l2 = half_tr + d, np.maximum(half_tr - d, 0.0)
    theta = 0.5 * np.arctan2(2 * b, a - c)
    vx, vy = np.cos(theta), np.sin(theta)
    p1 = vx * rhs[0] + vy * rhs[1]
    p2 = -vy * rhs[0] + vx * rhs[1]
    if len(null_rhs):
        n1 = np.median(np.abs(vx * null_rhs[:, 0] + vy * null_rhs[:, 1]) ** 2, axis=0)
        n2 = np.median(np.abs(-vy * null_rhs[:, 0] + vx * null_rhs[:, 1]) ** 2, axis=0)
    else:
        n1 = n2 = np.zeros(l1.shape)
    g1 = np.clip(1 - SIGNIFICANT * n1 / np.maximum(np.abs(p1) ** 2, 1e-300), 0, 1)
    g2 = np.clip(1 - SIGNIFICANT * n2 / np.maximum(np.abs(p2) ** 2, 1e-300), 0, 1)
    step = np.clip((l2 / np.maximum(l1, 1e-300) - APERTURE_LO) / (APERTURE_HI - APERTURE_LO), 0, 1)
    step = step * step * (3 - 2 * step)
    f1 = np.where(l1 > 0, g1 / np.maximum(l1, 1e-300), 0.0)
    f2 = np.where(l2 > 0, g2 * step / np.maximum(l2, 1e-300), 0.0)
    phi = np.stack([f1 * p1 * vx - f2 * p2 * vy, f1 * p1 * vy + f2 * p2 * vx])
    return phi.astype(np.complex64), l1.astype(np.float32), g1.astype(np.float32)


def shows_object(matte: np.ndarray, rgb: np.ndarray, sigma: float = 3.0) -> np.ndarray:
    """Pixels whose colour lies at least :data:`EDGE_COVER` of the way from the still background's
    local colour to the object's (bool (h, w)): local means over σ ``sigma`` px of the matte's and of
    the pixels 2 px or more outside it; False where no still background lies within reach or the two
    colours are alike, that is where the local means differ by less than the background's own
    spread of colour (its standard deviation over the same reach): there any pixel of the texture
    lies "a third of the way" towards the object by chance (seed 202147: two pixels in three of the
    textured background within 3 px of a 4 px string, in a mask 3 px wider, passed as its edge)."""
    still = ~cv2.dilate(matte.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    g = lambda x: cv2.GaussianBlur(x.astype(np.float32), (0, 0), sigma)  # noqa: E731
    wf, wb = g(matte), np.maximum(g(still), 1e-6)
    fg = np.dstack([g(rgb[:, :, i] * matte) / np.maximum(wf, 1e-6) for i in range(3)])
    bg = np.dstack([g(rgb[:, :, i] * still) for i in range(3)]) / wb[:, :, None]
    spread = sum(g(rgb[:, :, i] ** 2 * still) / wb - bg[:, :, i] ** 2 for i in range(3))
    d = fg - bg
    dd = (d * d).sum(axis=2)
    cover = ((rgb - bg) * d).sum(axis=2) / np.maximum(dd, 1e-6)
    return (cover >= EDGE_COVER) & (dd > np.maximum(spread, 1e-4)) & (wb > 0.01) & (wf > 0.01)


def edge_reach(matte: np.ndarray, coloured: np.ndarray) -> np.ndarray:
    """The matte and the pixels just outside it that the object partly covers: bool (h, w).

    A refinement cuts the object's anti-aliased edge at about half coverage; the pixels of the ring
    around the matte whose colour shows the object (``coloured``: :func:`shows_object` of the
    matte) are its edge, and move with it.
    """
    ring = cv2.dilate(matte.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & ~matte
    return matte | (ring & coloured)


def centre(luma: np.ndarray, phis, starts) -> np.ndarray:
    """The rest frame ``luma`` (h, w) moved to the object's mean position: the plate's first frame
    shows it displaced by u₀ = Σ_k Re(φ_k z_k(0)) (``phis``: (2, h, w) each; ``starts``: each z_k at
    that frame, :func:`first_coordinates`), so I_mean(p) = I₀(p + u₀(p))."""
    h, w = luma.shape
    ux = sum(np.real(phi[0] * z) for phi, z in zip(phis, starts, strict=True))
    uy = sum(np.real(phi[1] * z) for phi, z in zip(phis, starts, strict=True))
    xx, yy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    src = np.ascontiguousarray(luma, np.float32)
    return cv2.remap(src, xx + np.float32(ux), yy + np.float32(uy), cv2.INTER_CUBIC, borderMode=cv2.BORDER_REPLICATE)


def own_share(
    phi: np.ndarray,
    luma: np.ndarray,
    c: np.ndarray,
    nulls: np.ndarray,
    directions: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """How much of its neighbourhood's motion each pixel moves with, in [0, 1] (h, w): its own
    intensity's share of it over :data:`SHARE_FULL`, at most 1.

    Parameters
    ----------
    phi : ndarray of complex, shape (2, h, w)
        The mode's displacement solved over each pixel's neighbourhood (px per unit of the mode).
    luma : ndarray of float32, shape (h, w)
        The rest frame at the object's mean position (:func:`centre`): the coefficients are changes
        about it.
    c : ndarray of complex, shape (h, w)
        Each pixel's intensity change per unit of the mode (:func:`coefficients`).
    nulls : ndarray of complex, shape (J, h, w)
        The same projection on the mode's null kernels (its noise).
    directions
        The rest frame's edge directions (:func:`_edge_directions`).

    Moving with the neighbourhood, a pixel's intensity changes by ĉ = −∇I·φ (its own texture carried
    along). The share is the least-squares gain of c on ĉ, Re(c ĉ*)/|ĉ|², with :data:`SIGNIFICANT`
    times the pixel's noise added to both terms (where ĉ is under the noise, the pixel tells nothing
    and keeps its neighbourhood's motion: a textureless inside), both terms smoothed along the rest
    frame's edges over :data:`SHARE_ALONG` px (an edge's profile across it is kept). A pixel beside a
    thin object whose intensity changes because the object's edge passes over it, or because the
    codec spreads the edge's change through its block, shows little of its own texture moving, and
    so takes little of the object's motion; the object's own pixels show most of it (a moving edge's
    change saturates a little), and from :data:`SHARE_FULL` move fully.

    The share is only as good as the picture it predicts from: read off a rest frame that stands
    displaced (the real 64 Hz fork's first frame is 1 px off its mean), ĉ lies a pixel beside the
    measured change and the tines' own edges lose their motion.
    """
    gx, gy = _gradients(luma)
    chat = -(gx * phi[0] + gy * phi[1])
    noise = SIGNIFICANT * (np.median(np.abs(nulls) ** 2, axis=0) if len(nulls) else np.zeros(c.shape))
    terms = np.dstack([np.real(c * np.conj(chat)) + noise, np.abs(chat) ** 2 + noise])
    smooth = _smooth_along(terms, directions, SHARE_ALONG)  # both at once (OpenCV filters channels alike)
    num, den = smooth[..., 0], smooth[..., 1]
    return np.clip(num / np.maximum(den, 1e-30) / SHARE_FULL, 0.0, 1.0).astype(np.float32)


def aperture_shapes(
    c: np.ndarray,
    nulls: list[np.ndarray],
    luma: np.ndarray,
    matte: np.ndarray,
    support: np.ndarray | None = None,
    *,
    starts,
    coloured: np.ndarray,
) -> np.ndarray:
    """Displacement shapes (K, h, w, 2) from the intensity coefficients, inside ``matte``.

    Parameters
    ----------
    c : ndarray of complex, shape (K, h, w)
        Intensity change per unit of each mode (:func:`coefficients`).
    nulls : list of ndarray of complex, shape (J, h, w)
        Each mode's null projections.
    luma : ndarray of float32, shape (h, w)
        The rest frame's luminance (its gradients linearise the intensity).
    matte : ndarray of bool, shape (h, w)
    support : ndarray of bool, shape (h, w), optional
        Where the shapes are given (default the matte; :func:`edge_reach` adds the object's partly
        covered edge, which moves with it).
    starts : ndarray of complex, shape (K,)
        Each mode's coordinate at the rest frame (:func:`first_coordinates`).
    coloured : ndarray of bool, shape (h, w)
        Pixels whose colour shows the object (:func:`shows_object`): they move with it whatever
        their share.

    The optical-flow constraint ∇I·φ = −c is solved over Gaussian neighbourhoods of
    :data:`SHAPE_SCALES` inside the matte, each connected part of it on its own (a normalised
    convolution: only that part's pixels take part): the finer where it has information (a tenth of
    the object's median or more), the wider elsewhere. Each pixel then takes the share of that
    motion its own intensity shows (:func:`own_share`), or all of it where its colour shows the
    object (an anti-aliased edge mixes the still background's texture into the object's, so its
    share understates it; a pixel of background colour beside the object has only the share to tell
    it). Zero outside ``support``.
    """
    gx, gy = _gradients(luma)
    support = matte if support is None else support
    out = np.zeros((len(c), *luma.shape, 2), np.complex64)
    # each connected part of the object on its own: a fork's two tines, moving in antiphase, never
    # share a neighbourhood, however wide
    lab, _ = ndi.label(support)
    h, w = luma.shape
    pad = int(np.ceil(3 * SHAPE_SCALES[-1]))
    # the information a finest neighbourhood must hold to be trusted: a tenth of the object's median
    m = matte.astype(np.float32)
    fine = _blur(np.stack([gx * gx, gx * gy, gy * gy]) * m, SHAPE_SCALES[0])
    half_tr = (fine[0] + fine[2]) / 2
    l1 = half_tr + np.sqrt(((fine[0] - fine[2]) / 2) ** 2 + fine[1] ** 2)
    ref = float(np.median(l1[matte])) if matte.any() else 0.0
    for i, sl in enumerate(ndi.find_objects(lab), 1):
        ys = slice(max(0, sl[0].start - pad), min(h, sl[0].stop + pad))
        xs = slice(max(0, sl[1].start - pad), min(w, sl[1].stop + pad))
        part = lab[ys, xs] == i
        weight = (part & matte[ys, xs]).astype(np.float32)
        if not weight.any():
            continue
        cx, cy = gx[ys, xs], gy[ys, xs]
        tensor = np.stack([cx * cx, cx * cy, cy * cy]) * weight
        grad = np.stack([cx, cy]) * weight
        tensors = {sigma: _blur(tensor, sigma) for sigma in SHAPE_SCALES}  # the same for every mode
        # the share is wanted on the part only: its box and the reach of the smoothing around it
        near = int(np.ceil(3 * SHARE_ALONG)) + 1
        inner = tuple(
            slice(max(0, a.start - o.start - near), a.stop - o.start + near) for a, o in zip(sl, (ys, xs), strict=True)
        )
        directions = _edge_directions(luma[ys, xs][inner])
        phis, noises = [], []
        for k in range(len(c)):
            rhs = -grad * c[k][ys, xs][None]
            nk = nulls[k][:, ys, xs] if len(nulls[k]) else np.zeros((0, *part.shape), np.complex64)
            null_rhs = -grad[None] * nk[:, None]
            phi = None
            for sigma in SHAPE_SCALES[::-1]:
                finer, info, gain = aperture_solve(tensors[sigma], _cblur(rhs, sigma), _cblur(null_rhs, sigma))
                if phi is None:
                    phi = finer
                    continue
                trust = np.clip(info / max(0.1 * ref, 1e-30), 0.0, 1.0)
                phi = trust * finer + (1 - trust) * phi
            phis.append(phi)
            noises.append(nk[(slice(None), *inner)])
        # the rest frame is the plate's first frame, displaced from the object's mean position by the
        # modes' motion at that frame; the intensity coefficients are changes about the mean position
        centred = centre(luma[ys, xs][inner], [phi[(slice(None), *inner)] for phi in phis], starts)
        for k, phi in enumerate(phis):
            share = own_share(phi[(slice(None), *inner)], centred, c[k][ys, xs][inner], noises[k], directions)
            phi[(slice(None), *inner)] *= np.maximum(share, coloured[ys, xs][inner])[None]
            out[k, ys, xs][part] = np.moveaxis(phi, 0, -1)[part]
    return out


def first_coordinates(q: np.ndarray, fps: float, frequencies: np.ndarray, resolution: float) -> np.ndarray:
    """Each mode's coordinate at the plate's first frame about its mean over the clip (K,), in the
    units of :func:`mode_kernels`' z_k (unit energy).

    The bank measures every frame's motion against the first, so q_k(0) − mean q_k is where the
    first frame stands along mode k relative to the object's mean position: exact, where reading
    the band-limited z_k at frame 0 is not (its filter reaches past the clip's start, into zeros,
    and halves it) and turning a later z_k back at the mode's frequency is wrong wherever the
    motion was kicked in between."""
    f = np.asarray(frequencies, float)
    out = np.zeros(q.shape[1], complex)
    for k in range(q.shape[1]):
        z = band_limited(q[:, k], fps, f[k], fit_band(f, k, resolution))
        out[k] = (q[0, k] - q[:, k].mean()) / max(float(np.linalg.norm(z)), 1e-300)
    return out


@dataclass
class ObjectShapes:
    """What :func:`object_shapes` found.

    Attributes
    ----------
    shapes : ndarray of complex64, shape (K, H, W, 2)
        Each mode's displacement, zero off the matte (not yet rotated or normalised).
    matte : ndarray of bool, shape (H, W)
        The object's matte.
    gains : ndarray of float32, shape (K, H, W)
        Each mode's per-pixel significance.
    resolved : ndarray of bool, shape (K,)
        Whether each mode moves any pixel of the matte significantly (otherwise its shape here is
        noise and the caller should keep the bank's).
    """

    shapes: np.ndarray
    matte: np.ndarray
    gains: np.ndarray
    resolved: np.ndarray


def object_shapes(
    frames,
    q: np.ndarray,
    fps: float,
    frequencies: np.ndarray,
    resolution: float,
    rest: np.ndarray,
    rgb: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    region: tuple[slice, slice] | None = None,
) -> ObjectShapes:
    """Full-resolution shapes and the object's matte, from one more pass over the plate.

    Parameters
    ----------
    frames : callable
        ``frames(region=(rows, cols))`` yields that part of every plate frame's luminance, float32,
        in order (:meth:`~vfxmodal.io.plate.Plate.iter_luma`); called once per band of rows when
        the projections would exceed :data:`PROJECTION_BYTES`.
    q : ndarray, shape (T, K)
        The modes' coordinates over the clip (the bank's modal filter).
    fps, frequencies, resolution
        Capture rate (Hz), the modes' frequencies (Hz) and the clip's frequency resolution (Hz).
    rest : ndarray of float32, shape (H, W)
        The rest frame's luminance.
    rgb : ndarray of float32, shape (H, W, 3)
        The rest frame in display-encoded colour.
    mask : ndarray, shape (H, W), optional
        The user's mask: the matte lies inside it.
    region : (slice, slice), optional
        Rows and columns to analyse (the mask's bounding box); zero elsewhere.
    """
    h, w = rest.shape
    region = region or (slice(0, h), slice(0, w))
    kern = mode_kernels(q, fps, np.asarray(frequencies, float), resolution)
    rh = region[0].stop - region[0].start
    rw = region[1].stop - region[1].start
    per_row = 8 * len(kern.rows) * rw
    band = max(1, PROJECTION_BYTES // per_row)
    proj = np.empty((len(kern.rows), rh, rw), np.complex64)
    for r0 in range(0, rh, band):
        rows = slice(region[0].start + r0, region[0].start + min(rh, r0 + band))
        proj[:, r0 : r0 + (rows.stop - rows.start)] = project(
            frames(region=(rows, region[1])), kern, (rows.stop - rows.start, rw)
        )
    c, nulls = coefficients(proj, kern)
    del proj
    gains = np.stack([significance(c[k], nulls[k]) for k in range(len(c))])
    inside = None if mask is None else np.asarray(mask[region], np.float32) > 0.5
    if inside is not None:
        gains *= inside
    for k in range(len(c)):
        log.debug("mode %d (%.4g Hz): %d px move significantly", k, frequencies[k], (gains[k] > 0.5).sum())
    power = np.abs(c) ** 2
    noise = np.stack([np.median(np.abs(n) ** 2, axis=0) if len(n) else np.full(c.shape[1:], np.inf) for n in nulls])
    luma = np.ascontiguousarray(rest[region], np.float32)
    moving = moving_region(gains, power, noise, luma)
    colour = np.clip(np.asarray(rgb[region], np.float32), 0, 1)
    matte = object_matte(moving, colour)
    if inside is not None:
        matte &= inside
    coloured = shows_object(matte, colour) if matte.any() else matte
    support = edge_reach(matte, coloured)
    if inside is not None:
        support &= inside
    shapes = aperture_shapes(
        c,
        nulls,
        luma,
        matte,
        support,
        coloured=coloured,
        starts=first_coordinates(q, fps, frequencies, resolution),
    )
    matte = support  # the object with its partly covered edge
    resolved = np.array([bool((g[matte] > 0).sum() >= MIN_REGION) for g in gains])
    full = np.zeros((len(c), h, w, 2), np.complex64)
    full[(slice(None), *region)] = shapes
    full_matte = np.zeros((h, w), bool)
    full_matte[region] = matte
    full_gains = np.zeros((len(c), h, w), np.float32)
    full_gains[(slice(None), *region)] = gains
    return ObjectShapes(full, full_matte, full_gains, resolved)
