"""Synthesis (paper §4.6): the displacement field of a modal state and the warp of the rest frame.

D(t) = Σ Re{φᵢ qᵢ(t)} (Eq. 18) is one float32 matrix-vector product over modes. The rest frame is warped
forward: every source pixel lands at p + D(p); where two land on one target pixel, the one that
moves more wins (the paper's depth culling, larger screen motion ≈ closer to the camera); target
pixels nothing lands on are holes (disocclusions), to be inpainted.
"""

from __future__ import annotations

import cv2
import numba
import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.graph.kinds import ModeSet
from vfxmodal.io.plate import Roi


class ModalBasis:
    """Mode shapes laid out for fast synthesis: a (H·W·2, 2K) float32 matrix [Re φ, Im φ].

    Parameters
    ----------
    modeset : ModeSet
    size : (int, int), optional
        (height, width) of the plate to render into. A mode file made from a ROI or a downscaled
        plate is placed at its ROI and scaled back (displacements scale with the image).
    """

    def __init__(self, modeset: ModeSet, size: tuple[int, int] | None = None) -> None:
        shapes = modeset.stacked()  # (K, h, w, 2)
        k, h, w, _ = shapes.shape
        if size is not None and (modeset.roi or modeset.downscale != 1 or (h, w) != tuple(size)):
            shapes = _to_plate(shapes, modeset, size)
        self.count = k
        self.shape = shapes.shape[1:3]
        flat = shapes.reshape(k, -1)
        # pixel-major: the 2K coefficients of each value are contiguous
        self.matrix = np.ascontiguousarray(np.concatenate([flat.real, flat.imag]).T, np.float32)
        self.frequencies = modeset.frequencies
        self.dampings = np.array([m.damping for m in modeset.modes])
        self.shapes = shapes

    def displacement(self, q: np.ndarray) -> np.ndarray:
        """D = Σ Re{φᵢ qᵢ} for complex modal coordinates q (K,): float32 (H, W, 2) in pixels."""
        c = np.concatenate([q.real, -q.imag]).astype(np.float32)
        return _combine(self.matrix, c).reshape(*self.shape, 2)

    def at(self, x: float, y: float) -> np.ndarray:
        """Shapes at a sub-pixel point (bilinear): complex (K, 2) of x, y displacement per mode."""
        h, w = self.shape
        if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
            raise ParameterError(f"point ({x:g}, {y:g}) is outside the {w}x{h} frame")
        x0, y0 = min(int(x), w - 2), min(int(y), h - 2)
        fx, fy = x - x0, y - y0
        s = self.shapes
        value = (
            (1 - fx) * (1 - fy) * s[:, y0, x0]
            + fx * (1 - fy) * s[:, y0, x0 + 1]
            + (1 - fx) * fy * s[:, y0 + 1, x0]
            + fx * fy * s[:, y0 + 1, x0 + 1]
        )
        # a point on the object's silhouette or just off it (a rider's wheels, a finger on an edge) acts
        # on the nearest pixel that moves: shapes read with a mask are zero off the object
        r = CONTACT_RADIUS
        ya, yb, xa, xb = max(0, y0 - r), min(h, y0 + r + 2), max(0, x0 - r), min(w, x0 + r + 2)
        energy = (np.abs(s[:, ya:yb, xa:xb]) ** 2).sum(axis=(0, 3))
        top = float(energy.max(initial=0.0))
        if top > 0 and float((np.abs(value) ** 2).sum()) < 1e-3 * top:
            iy, ix = np.nonzero(energy >= 1e-3 * top)
            j = int(np.argmin((iy + ya - y) ** 2 + (ix + xa - x) ** 2))
            value = s[:, iy[j] + ya, ix[j] + xa]
        return value


#: how far (px) a force point off every shape's support looks for the object it touches
CONTACT_RADIUS = 6


@numba.njit(cache=True, parallel=True, fastmath={"reassoc", "contract"})  # no "nsz": keep -0 vs +0 exact
def _combine(a: np.ndarray, c: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """a @ c for a pixel-major (P, 2K) float32 basis, on numba's threads.

    As fast as OpenBLAS's sgemv alone, but OpenBLAS threads left spinning after a call took a core
    from the parallel warp and cost ~40 % of a frame (24 vs 16 frames/s at 720p, 34 modes).
    """
    n, rows = a.shape
    out = np.empty(n, np.float32)
    for p in numba.prange(n):
        acc = np.float32(0)
        for k in range(rows):
            acc += a[p, k] * c[k]
        out[p] = acc
    return out


def _to_plate(shapes: np.ndarray, modeset: ModeSet, size: tuple[int, int]) -> np.ndarray:
    """Place shapes analysed on a ROI / downscaled grid into the full plate (zero outside the ROI)."""
    k, h, w, _ = shapes.shape
    if modeset.roi:
        r = Roi.parse(str(modeset.roi))
        x, y, rw, rh = r.x, r.y, r.w, r.h
    else:
        x, y, rw, rh = 0, 0, round(w * modeset.downscale), round(h * modeset.downscale)
    if x + rw > size[1] or y + rh > size[0]:
        raise ParameterError(f"the mode file's region {x},{y},{rw},{rh} does not fit the {size[1]}x{size[0]} plate")
    out = np.zeros((k, *size, 2), np.complex64)
    scale = rw / w  # the downscale factor: displacements grow with the image
    for i in range(k):
        for c in range(2):
            re = cv2.resize(np.ascontiguousarray(shapes[i, :, :, c].real), (rw, rh), interpolation=cv2.INTER_LINEAR)
            im = cv2.resize(np.ascontiguousarray(shapes[i, :, :, c].imag), (rw, rh), interpolation=cv2.INTER_LINEAR)
            out[i, y : y + rh, x : x + rw, c] = (re + 1j * im) * scale
    return out


def forward_warp(image: np.ndarray, d: np.ndarray, still: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Warp an image forward by a displacement field, larger motion in front.

    Parameters
    ----------
    image : ndarray of float32, shape (H, W, C)
    d : ndarray of float32, shape (H, W, 2)
        Displacement (x, y) of each source pixel, px.
    still : float
        Pixels moving less than this stay where they are (they lose to any pixel landing on them).

    Returns
    -------
    out : ndarray of float32, shape (H, W, C)
        The warped image (zero in holes).
    forward : ndarray of float32, shape (H, W, 2)
        Displacement of the source pixel now shown at each target pixel (zero in holes).
    holes : ndarray of bool, shape (H, W)
        Target pixels no source pixel lands on.

    Notes
    -----
    Each moving source pixel covers the (up to) four target pixels around its landing point, so a
    stretched region leaves no cracks. Among the sources covering a target the largest |D| wins
    (ties: the later source in raster order), so the result is deterministic. The colour is then
    sampled at target − D(winner) with bilinear interpolation (edge pixels repeated), which keeps
    sub-pixel motion smooth. Both passes are compiled with numba: a z-buffered scatter has no fast
    vectorised form (numpy's best, packed keys through ``np.maximum.at``, was 5x slower).
    """
    if image.ndim == 2:
        image = image[:, :, None]
    fwd, holes = splat(d, still)
    return _sample(np.ascontiguousarray(image, np.float32), fwd, holes), fwd, holes


def splat(d: np.ndarray, still: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The forward splat of :func:`forward_warp` alone: ``(forward, holes)``, to sample several
    fields through at once with :func:`sample_field`."""
    return _splat(np.ascontiguousarray(d, np.float32), np.float32(still))


@numba.njit(cache=True, parallel=True)
def _splat(d: np.ndarray, still: np.float32):  # pragma: no cover - compiled
    """Z-buffered splat: the displacement of the winning source at every target, and the holes.

    The source rows are split into bands splatted in parallel into their own z-buffers, then merged
    keeping the larger |D| (ties: the later band), which is exactly the sequential raster-order result.
    """
    h, w = d.shape[0], d.shape[1]
    mag = np.empty((h, w), np.float32)
    holes = np.empty((h, w), np.bool_)
    for y in numba.prange(h):
        for x in range(w):
            m = np.float32(np.sqrt(d[y, x, 0] * d[y, x, 0] + d[y, x, 1] * d[y, x, 1]))
            mag[y, x] = m
            holes[y, x] = m >= still  # moved away: a hole unless something lands here
    bands = 2
    zbuf = np.full((bands, h, w), -1.0, np.float32)  # still pixels keep their place at priority −1
    land = np.zeros((bands, h, w, 2), np.float32)
    for band in numba.prange(bands):
        for y in range(band * h // bands, (band + 1) * h // bands):
            for x in range(w):
                m = mag[y, x]
                if m < still:
                    continue
                dx, dy = d[y, x, 0], d[y, x, 1]
                x0, y0 = int(np.floor(x + dx)), int(np.floor(y + dy))
                for ty in range(max(y0, 0), min(y0 + 2, h)):
                    for tx in range(max(x0, 0), min(x0 + 2, w)):
                        if m >= zbuf[band, ty, tx]:  # ties: the later source in raster order
                            zbuf[band, ty, tx] = m
                            land[band, ty, tx, 0] = dx
                            land[band, ty, tx, 1] = dy
    fwd = np.zeros((h, w, 2), np.float32)
    for y in numba.prange(h):
        for x in range(w):
            best = -1
            z = np.float32(-1.0)
            for band in range(bands):
                if zbuf[band, y, x] >= 0 and zbuf[band, y, x] >= z:
                    z = zbuf[band, y, x]
                    best = band
            if best >= 0:
                fwd[y, x, 0] = land[best, y, x, 0]
                fwd[y, x, 1] = land[best, y, x, 1]
                holes[y, x] = False
    return fwd, holes


@numba.njit(cache=True, parallel=True)
def _sample(image: np.ndarray, fwd: np.ndarray, holes: np.ndarray):  # pragma: no cover - compiled
    """Bilinear sample of the rest image at target − forward (edges repeated); zero in holes."""
    h, w, c = image.shape
    out = np.zeros((h, w, c), np.float32)
    for y in numba.prange(h):
        for x in range(w):
            if holes[y, x]:
                continue
            sx = min(max(x - fwd[y, x, 0], 0.0), w - 1.0)
            sy = min(max(y - fwd[y, x, 1], 0.0), h - 1.0)
            x0, y0 = min(int(sx), w - 2), min(int(sy), h - 2)
            ax, ay = sx - x0, sy - y0
            for k in range(c):
                top = image[y0, x0, k] * (1 - ax) + image[y0, x0 + 1, k] * ax
                bot = image[y0 + 1, x0, k] * (1 - ax) + image[y0 + 1, x0 + 1, k] * ax
                out[y, x, k] = top * (1 - ay) + bot * ay
    return out


def sample_field(field: np.ndarray, fwd: np.ndarray, holes: np.ndarray) -> np.ndarray:
    """A per-source field (H, W, C) read at each target pixel's source (target − fwd), zero in holes.

    The same bilinear sampling as the colour of :func:`forward_warp`: what the source pixel shown at
    each target carries (its motion to the next frame, its matte).
    """
    if field.ndim == 2:
        return _sample(np.ascontiguousarray(field[:, :, None], np.float32), fwd, holes)[:, :, 0]
    return _sample(np.ascontiguousarray(field, np.float32), fwd, holes)


def stmap(fwd: np.ndarray, holes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nuke's STMap of a warp: the normalised source position of each target pixel.

    Nuke's STMap node samples its input at (u·W, v·H) in Nuke's coordinates (origin at the bottom
    left, pixel centres at .5), so a target pixel (x, y) (y down, integer centres) showing the source
    at (x − fx, y − fy) holds u = (x − fx + 0.5) / W, v = 1 − (y − fy + 0.5) / H. Holes map to
    themselves (their colour is the inpainting's; the holes layer says where).
    """
    h, w = fwd.shape[:2]
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    sx = np.where(holes, xs, xs - fwd[..., 0])
    sy = np.where(holes, ys, ys - fwd[..., 1])
    return ((sx + 0.5) / w).astype(np.float32), (1 - (sy + 0.5) / h).astype(np.float32)


def support(shapes: np.ndarray) -> np.ndarray:
    """Where modes (K, H, W, 2) move anything, float32 (H, W) of 0 or 1: the object's matte when no
    other is given."""
    energy = (np.abs(shapes) ** 2).sum(axis=(0, 3))
    top = float(energy.max(initial=0.0))
    return (energy > 1e-6 * top).astype(np.float32) if top > 0 else np.ones(energy.shape, np.float32)


def inpaint(
    rgba: np.ndarray, holes: np.ndarray, method: str = "telea", radius: float = 3.0, clean: np.ndarray | None = None
) -> np.ndarray:
    """Fill holes: from a clean plate, or by OpenCV's Telea / Navier–Stokes inpainting, per channel."""
    if not holes.any():
        return rgba
    if method == "clean":
        if clean is None:
            raise ParameterError("method clean needs a clean plate input")
        out = rgba.copy()
        out[holes] = clean[holes]
        return out
    flags = {"telea": cv2.INPAINT_TELEA, "ns": cv2.INPAINT_NS}
    if method not in flags:
        raise ParameterError(f"method: expected telea, ns or clean, got {method!r}")
    mask = holes.astype(np.uint8)
    out = rgba.copy()
    known = ~holes
    for c in range(rgba.shape[2]):
        # OpenCV's Telea gives garbage on float32 planes, so fill a 16-bit encoding of each channel's range
        plane = rgba[:, :, c]
        lo, hi = (float(plane[known].min()), float(plane[known].max())) if known.any() else (0.0, 1.0)
        scale = 65535.0 / (hi - lo) if hi > lo else 0.0
        enc = np.clip(np.rint((plane - lo) * scale), 0, 65535).astype(np.uint16)
        filled = cv2.inpaint(enc, mask, radius, flags[method]).astype(np.float32)
        out[:, :, c][holes] = (filled[holes] / scale + lo) if scale else lo
    return out
