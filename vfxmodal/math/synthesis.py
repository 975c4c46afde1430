"""Synthesis (paper §4.6): the displacement field of a modal state and the warp of the rest frame.

D(t) = Σ Re{φᵢ qᵢ(t)} (Eq. 18) is a float32 product of the basis with up to eight modal states at
once. The rest frame is warped forward: every source pixel lands at p + D(p); where two land on one
target pixel, the one that moves more wins (the paper's depth culling, larger screen motion ≈ closer
to the camera); target pixels nothing lands on are holes (disocclusions), to be inpainted.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

import cv2
import numba
import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.values import ModeSet, Roi

#: displacement values per block of the basis (pixels × 2)
BLOCK = 2048
#: modal states combined per pass over the basis
LANES = 8


class ModalBasis:
    """Mode shapes laid out for fast synthesis.

    The 2K real coefficients [Re φ, −Im φ] of every displacement value (H·W·2 of them) are stored
    mode-major in blocks of :data:`BLOCK` values, and only the blocks some mode moves: pixels off the
    object cost neither memory nor time. D(t) is computed for up to :data:`LANES` modal states per
    pass over the basis (:meth:`displacements`): a render that reads the basis once per eight frames
    is bounded by arithmetic, not by memory.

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
        self.frequencies = modeset.frequencies
        self.dampings = np.array([m.damping for m in modeset.modes])
        self.shapes = shapes
        flat = shapes.reshape(k, -1)
        self.values = flat.shape[1]  # H·W·2
        rows = -(-2 * k // 4) * 4  # coefficients, padded to the kernel's 4-row steps
        nblocks = -(-self.values // BLOCK)
        coef = np.zeros((rows, nblocks * BLOCK), np.float32)
        coef[:k, : self.values] = flat.real
        coef[k : 2 * k, : self.values] = flat.imag
        blocks = coef.reshape(rows, nblocks, BLOCK)
        moving = np.flatnonzero(np.any(blocks != 0, axis=(0, 2)))
        #: (moving blocks, rows, BLOCK) float32, and where each block lies
        self.blocks = np.ascontiguousarray(blocks[:, moving].transpose(1, 0, 2))
        self.block_index = moving.astype(np.int64)
        self.nblocks = nblocks
        self.rows = rows

    @property
    def nbytes(self) -> int:
        """Bytes of the stored basis (what one pass of :meth:`displacements` reads)."""
        return self.blocks.nbytes

    def displacement(self, q: np.ndarray) -> np.ndarray:
        """D = Σ Re{φᵢ qᵢ} for complex modal coordinates q (K,): float32 (H, W, 2) in pixels."""
        return self.displacements(np.asarray(q)[None])[0]

    def displacements(self, qs: np.ndarray) -> np.ndarray:
        """D for several modal states at once, float32 (N, H, W, 2) in pixels, from qs (N, K) complex.

        Each D is bit for bit the same whichever states it is computed with, so renders split into
        chunks equal serial ones.
        """
        qs = np.asarray(qs)
        n, k = qs.shape[0], self.count
        c = np.zeros((-(-n // 4) * 4, self.rows), np.float32)
        c[:n, :k], c[:n, k : 2 * k] = qs.real, -qs.imag
        out = np.zeros((n, self.nblocks * BLOCK), np.float32)  # blocks no mode moves stay zero
        for first in range(0, n, LANES):
            _combine(self.blocks, self.block_index, c[first : first + LANES], out[first : first + LANES])
        return out[:, : self.values].reshape(n, *self.shape, 2)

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


class Motion:
    """D(q(frame)) of a simulated trajectory frame by frame, computed up to :data:`LANES` frames per
    pass over the basis and kept for the neighbouring frames a render asks for next.

    A warp reads D at its frame and the frames either side (its motion layers), so a render in frame
    order computes each D once, eight frames to one read of the basis. Each D is the same bit for bit
    whichever frames are computed with it (:meth:`ModalBasis.displacements`).

    Parameters
    ----------
    basis : ModalBasis
    trajectory : Trajectory
        Anything with ``frames`` (list of int) and ``q(frame)`` (complex (K,)).
    keep : int
        Fields kept (least recently used go first): a batch and the frames before it a warp still reads.
    """

    def __init__(self, basis: ModalBasis, trajectory, *, keep: int = LANES + 4) -> None:
        self.basis, self.trajectory, self.keep = basis, trajectory, keep
        self._index = {f: i for i, f in enumerate(trajectory.frames)}
        self._fields: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()

    def at(self, frame: int) -> np.ndarray:
        """D at a simulated shot frame: float32 (H, W, 2) in pixels, read-only."""
        with self._lock:
            if frame not in self._fields:
                self._compute(frame)
            self._fields.move_to_end(frame)
            return self._fields[frame]

    def _compute(self, frame: int) -> None:
        frames = self.trajectory.frames
        i = self._index.get(frame)
        if i is None:
            raise ValueError(f"frame {frame} was not simulated")
        if i > 0 and frames[i - 1] not in self._fields:
            i -= 1  # the frame before is asked for too (the backward motion)
        batch = [f for f in frames[i : i + LANES] if f not in self._fields]
        fields = self.basis.displacements(np.stack([self.trajectory.q(f) for f in batch]))
        fields.setflags(write=False)
        for f, d in zip(batch, fields, strict=True):
            self._fields[f] = d
        while len(self._fields) > max(self.keep, len(batch)):
            self._fields.popitem(last=False)


#: how far (px) a force point off every shape's support looks for the object it touches
CONTACT_RADIUS = 6


@numba.njit(cache=True, parallel=True, fastmath={"contract"})
def _combine(blocks: np.ndarray, where: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """out[v, block] = Σ_k c[v, k] · blocks[b, k] for the stored blocks and the states v.

    ``c`` has a multiple of 4 states (zero-padded) and ``out`` at most as many rows. Pixels are the
    vector lanes and each step reads four basis rows once for four states, so one pass of the basis
    serves up to :data:`LANES` frames (a pixel-major dot product per value, one state per pass, was
    3-4x slower at 720p, 34 modes). Each value's sum is one fixed chain over k, the same for every
    state and every batch: deterministic whatever frames are computed together.
    """
    nb, rows, block = blocks.shape
    nv, used = c.shape[0], out.shape[0]
    for b in numba.prange(nb):
        blk = blocks[b]
        at = where[b] * block
        acc = np.zeros((nv, block), np.float32)
        for k in range(0, rows, 4):
            r0, r1, r2, r3 = blk[k], blk[k + 1], blk[k + 2], blk[k + 3]
            for v in range(0, nv, 4):
                c00, c01, c02, c03 = c[v, k], c[v, k + 1], c[v, k + 2], c[v, k + 3]
                c10, c11, c12, c13 = c[v + 1, k], c[v + 1, k + 1], c[v + 1, k + 2], c[v + 1, k + 3]
                c20, c21, c22, c23 = c[v + 2, k], c[v + 2, k + 1], c[v + 2, k + 2], c[v + 2, k + 3]
                c30, c31, c32, c33 = c[v + 3, k], c[v + 3, k + 1], c[v + 3, k + 2], c[v + 3, k + 3]
                o0, o1, o2, o3 = acc[v], acc[v + 1], acc[v + 2], acc[v + 3]
                for j in range(block):
                    a0, a1, a2, a3 = r0[j], r1[j], r2[j], r3[j]
                    o0[j] += c00 * a0 + c01 * a1 + c02 * a2 + c03 * a3
                    o1[j] += c10 * a0 + c11 * a1 + c12 * a2 + c13 * a3
                    o2[j] += c20 * a0 + c21 * a1 + c22 * a2 + c23 * a3
                    o3[j] += c30 * a0 + c31 * a1 + c32 * a2 + c33 * a3
        for v in range(used):
            out[v, at : at + block] = acc[v]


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
    """The forward splat of :func:`forward_warp` alone: ``(forward, holes)`` (what :func:`element`
    reads its fields through)."""
    return _splat(np.ascontiguousarray(d, np.float32), np.float32(still))


@numba.njit(cache=True, parallel=True)
def _splat(d: np.ndarray, still: np.float32):  # pragma: no cover - compiled
    """Z-buffered splat: the displacement of the winning source at every target, and the holes.

    A source's priority is one int64 key, the bits of its |D| (non-negative floats order as their
    bits) above its raster index, so "larger |D| wins, ties go to the later source" is a single
    max. The source rows are split into bands splatted in parallel into their own key buffers, and
    the merge takes the largest key: exactly the sequential raster-order result.
    """
    h, w = d.shape[0], d.shape[1]
    mag = np.empty((h, w), np.float32)
    for y in numba.prange(h):
        for x in range(w):
            mag[y, x] = np.float32(np.sqrt(d[y, x, 0] * d[y, x, 0] + d[y, x, 1] * d[y, x, 1]))
    bits = mag.view(np.int32)
    bands = 2
    keys = np.empty((bands, h, w), np.int64)  # 0: nothing landed (still pixels keep their place)
    for row in numba.prange(bands * h):
        keys[row // h, row % h, :] = 0
    for band in numba.prange(bands):
        kb = keys[band]
        for y in range(band * h // bands, (band + 1) * h // bands):
            for x in range(w):
                if mag[y, x] < still:
                    continue
                key = (np.int64(bits[y, x]) << 32) | np.int64(y * w + x)
                x0, y0 = int(np.floor(x + d[y, x, 0])), int(np.floor(y + d[y, x, 1]))
                if 0 <= x0 and x0 + 1 < w and 0 <= y0 and y0 + 1 < h:  # inside: four stores, no branches
                    kb[y0, x0] = max(kb[y0, x0], key)
                    kb[y0, x0 + 1] = max(kb[y0, x0 + 1], key)
                    kb[y0 + 1, x0] = max(kb[y0 + 1, x0], key)
                    kb[y0 + 1, x0 + 1] = max(kb[y0 + 1, x0 + 1], key)
                else:
                    for ty in range(max(y0, 0), min(y0 + 2, h)):
                        for tx in range(max(x0, 0), min(x0 + 2, w)):
                            kb[ty, tx] = max(kb[ty, tx], key)
    fwd = np.empty((h, w, 2), np.float32)
    holes = np.empty((h, w), np.bool_)
    for y in numba.prange(h):
        for x in range(w):
            key = keys[0, y, x]
            for band in range(1, bands):
                key = max(key, keys[band, y, x])
            if key > 0:
                src = key & 0xFFFFFFFF
                fwd[y, x, 0] = d[src // w, src % w, 0]
                fwd[y, x, 1] = d[src // w, src % w, 1]
                holes[y, x] = False
            else:
                fwd[y, x, 0] = 0
                fwd[y, x, 1] = 0
                holes[y, x] = mag[y, x] >= still  # moved away and nothing landed: a hole
    return fwd, holes


@numba.njit(cache=True, parallel=True, fastmath={"contract"})
def _sample(image: np.ndarray, fwd: np.ndarray, holes: np.ndarray):  # pragma: no cover - compiled
    """Bilinear sample of the rest image at target − forward (edges repeated); zero in holes."""
    h, w, c = image.shape
    out = np.empty((h, w, c), np.float32)
    src = image.reshape(h * w, c)
    dst = out.reshape(h * w, c)
    for y in numba.prange(h):
        for x in range(w):
            i = y * w + x
            if holes[y, x]:
                dst[i, :] = 0
                continue
            # the source position in float64 (float32 loses 1e-4 px at x ~ 1000), the weights in float32
            sx = min(max(x - np.float64(fwd[y, x, 0]), 0.0), w - 1.0)
            sy = min(max(y - np.float64(fwd[y, x, 1]), 0.0), h - 1.0)
            x0, y0 = min(int(sx), w - 2), min(int(sy), h - 2)
            ax, ay = np.float32(sx - x0), np.float32(sy - y0)
            j = y0 * w + x0
            for k in range(c):
                dst[i, k] = _lerp2(src[j, k], src[j + 1, k], src[j + w, k], src[j + w + 1, k], ax, ay)
    return out


#: the planes :func:`element` returns, in order (EXR layer names; px, x right, y up)
ELEMENT_PLANES = (
    "forward.u",
    "forward.v",
    "backward.u",
    "backward.v",
    "displacement.x",
    "displacement.y",
    "stmap.u",
    "stmap.v",
    "holes.A",
    "matte.A",
)

_BACKGROUNDS = {"rest": 0, "none": 1, "plate": 2}


def element(
    rest: np.ndarray,
    d: np.ndarray,
    fwd: np.ndarray,
    holes: np.ndarray,
    matte: np.ndarray,
    *,
    following: tuple[np.ndarray, float] | None = None,
    preceding: tuple[np.ndarray, float] | None = None,
    live: np.ndarray | None = None,
    background: str = "plate",
) -> tuple[np.ndarray, np.ndarray]:
    """A warp's comp element and its layers, in one pass over the frame.

    Each target pixel reads its source (target − fwd, bilinear, as :func:`forward_warp`): the rest
    colour, the source's motion to the next and the previous frame and its matte; the colour is
    then laid over the background.

    Parameters
    ----------
    rest : ndarray of float32, shape (H, W, 4)
        The rest frame, RGBA.
    d : ndarray of float32, shape (H, W, 2)
        This frame's displacement (x, y down, px), gain applied; ``fwd, holes`` its :func:`splat`.
    matte : ndarray of float32, shape (H, W)
        The object's matte at rest.
    following, preceding : (D, gain), optional
        The next / previous frame's displacement before its gain, and the gain: the motion to it is
        ``D·gain − d``. Without one, that motion is zero.
    live : ndarray of float32, shape (H, W, 4), optional
        The live plate frame, for ``background="plate"``.
    background : {"plate", "rest", "none"}
        ``plate``: the element premultiplied by its matte over ``live``; ``none``: the element
        alone; ``rest``: the warped rest frame as it is.

    Returns
    -------
    rgba : ndarray of float32, shape (H, W, 4)
    planes : ndarray of float32, shape (10, H, W)
        :data:`ELEMENT_PLANES` in Nuke's meanings (y up): the motion to the next and previous frame,
        the displacement from rest, Nuke's STMap of the warp (the normalised source position, origin
        bottom left, pixel centres at .5; holes map to themselves), the holes and the warped matte.
    """
    mode = _BACKGROUNDS[background]
    if mode == 2 and live is None:
        raise ValueError("background plate needs the live frame")
    f32 = np.float32
    empty = np.zeros((1, 1, 2), f32)
    nxt, g_next = (np.ascontiguousarray(following[0], f32), f32(following[1])) if following else (empty, f32(0))
    prv, g_prev = (np.ascontiguousarray(preceding[0], f32), f32(preceding[1])) if preceding else (empty, f32(0))
    return _element(
        np.ascontiguousarray(rest, f32),
        np.ascontiguousarray(d, f32),
        nxt,
        g_next,
        following is not None,
        prv,
        g_prev,
        preceding is not None,
        np.ascontiguousarray(matte, f32),
        fwd,
        holes,
        np.ascontiguousarray(live, f32) if live is not None else np.zeros((1, 1, 4), f32),
        mode,
    )


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def _lerp2(v00, v01, v10, v11, ax, ay):  # pragma: no cover - compiled
    """Bilinear interpolation as two lerps (a constant stays exactly itself, e.g. an alpha of 1)."""
    top = v00 + (v01 - v00) * ax
    bottom = v10 + (v11 - v10) * ax
    return top + (bottom - top) * ay


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def _bilinear(f, k, y0, x0, ax, ay):  # pragma: no cover - compiled
    return _lerp2(f[y0, x0, k], f[y0, x0 + 1, k], f[y0 + 1, x0, k], f[y0 + 1, x0 + 1, k], ax, ay)


@numba.njit(cache=True, inline="always", fastmath={"contract"})
def _bilinear_step(f, gain, d, k, y0, x0, ax, ay):  # pragma: no cover - compiled
    """Bilinear read of the motion f·gain − d to another frame."""
    x1, y1 = x0 + 1, y0 + 1
    return _lerp2(
        f[y0, x0, k] * gain - d[y0, x0, k],
        f[y0, x1, k] * gain - d[y0, x1, k],
        f[y1, x0, k] * gain - d[y1, x0, k],
        f[y1, x1, k] * gain - d[y1, x1, k],
        ax,
        ay,
    )


@numba.njit(cache=True, parallel=True, fastmath={"contract"})
def _element(rest, d, nxt, g_next, has_next, prv, g_prev, has_prev, matte, fwd, holes, live, mode):  # pragma: no cover
    h, w, _ = rest.shape
    rgba = np.empty((h, w, 4), np.float32)
    planes = np.empty((10, h, w), np.float32)
    half, fw, fh, one, zero = np.float32(0.5), np.float32(w), np.float32(h), np.float32(1), np.float32(0)
    for y in numba.prange(h):
        for x in range(w):
            hole = holes[y, x]
            r = g = b = a = alpha = zero  # colour and matte at the source (zero in holes)
            nu = nv = pu = pv = zero  # its motion to the next frame (x, y down), to the previous
            if not hole and fwd[y, x, 0] == zero and fwd[y, x, 1] == zero and x < w - 1 and y < h - 1:
                # a still pixel reads itself: what the bilinear reads below give at zero weights, exactly
                r, g, b, a = rest[y, x, 0], rest[y, x, 1], rest[y, x, 2], rest[y, x, 3]
                if has_next:
                    nu = nxt[y, x, 0] * g_next - d[y, x, 0]
                    nv = nxt[y, x, 1] * g_next - d[y, x, 1]
                if has_prev:
                    pu = prv[y, x, 0] * g_prev - d[y, x, 0]
                    pv = prv[y, x, 1] * g_prev - d[y, x, 1]
                alpha = matte[y, x]
            elif not hole:
                sx = min(max(x - np.float64(fwd[y, x, 0]), 0.0), w - 1.0)
                sy = min(max(y - np.float64(fwd[y, x, 1]), 0.0), h - 1.0)
                x0, y0 = min(int(sx), w - 2), min(int(sy), h - 2)
                ax, ay = np.float32(sx - x0), np.float32(sy - y0)
                r = _bilinear(rest, 0, y0, x0, ax, ay)
                g = _bilinear(rest, 1, y0, x0, ax, ay)
                b = _bilinear(rest, 2, y0, x0, ax, ay)
                a = _bilinear(rest, 3, y0, x0, ax, ay)
                if has_next:
                    nu = _bilinear_step(nxt, g_next, d, 0, y0, x0, ax, ay)
                    nv = _bilinear_step(nxt, g_next, d, 1, y0, x0, ax, ay)
                if has_prev:
                    pu = _bilinear_step(prv, g_prev, d, 0, y0, x0, ax, ay)
                    pv = _bilinear_step(prv, g_prev, d, 1, y0, x0, ax, ay)
                alpha = _lerp2(matte[y0, x0], matte[y0, x0 + 1], matte[y0 + 1, x0], matte[y0 + 1, x0 + 1], ax, ay)
            planes[0, y, x], planes[1, y, x] = nu, -nv
            planes[2, y, x], planes[3, y, x] = pu, -pv
            planes[4, y, x], planes[5, y, x] = fwd[y, x, 0], -fwd[y, x, 1]
            px, py = np.float32(x), np.float32(y)
            if not hole:
                px, py = px - fwd[y, x, 0], py - fwd[y, x, 1]
            planes[6, y, x] = (px + half) / fw
            planes[7, y, x] = one - (py + half) / fh
            planes[8, y, x] = one if hole else zero
            planes[9, y, x] = alpha
            if mode == 1:
                r, g, b, a = r * alpha, g * alpha, b * alpha, a * alpha
            elif mode == 2:
                under = one - alpha
                r = r * alpha + live[y, x, 0] * under
                g = g * alpha + live[y, x, 1] * under
                b = b * alpha + live[y, x, 2] * under
                a = a * alpha + live[y, x, 3] * under
            rgba[y, x, 0], rgba[y, x, 1], rgba[y, x, 2], rgba[y, x, 3] = r, g, b, a
    return rgba, planes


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
    # OpenCV fills from the known pixels within ``radius`` of the front it marches in from the
    # holes' edge, so the holes' bounding box with a margin gives the same fill as the whole frame
    # (tested) at the cost of the holes, not of the frame
    ys, xs = np.nonzero(holes.any(axis=1))[0], np.nonzero(holes.any(axis=0))[0]
    margin = int(np.ceil(radius)) + INPAINT_MARGIN
    y0, y1 = max(0, ys[0] - margin), min(holes.shape[0], ys[-1] + margin + 1)
    x0, x1 = max(0, xs[0] - margin), min(holes.shape[1], xs[-1] + margin + 1)
    box = holes[y0:y1, x0:x1]
    mask = box.astype(np.uint8)
    out = rgba.copy()
    known = ~holes
    for c in range(rgba.shape[2]):
        # OpenCV's Telea gives garbage on float32 planes, so fill a 16-bit encoding of each channel's range
        plane = rgba[:, :, c]
        lo = float(plane.min(where=known, initial=np.inf))
        hi = float(plane.max(where=known, initial=-np.inf))
        if not np.isfinite(lo):  # nothing known
            lo, hi = 0.0, 1.0
        scale = 65535.0 / (hi - lo) if hi > lo else 0.0
        enc = np.clip(np.rint((plane[y0:y1, x0:x1] - lo) * scale), 0, 65535).astype(np.uint16)
        filled = cv2.inpaint(enc, mask, radius, flags[method]).astype(np.float32)
        out[y0:y1, x0:x1, c][box] = (filled[box] / scale + lo) if scale else lo
    return out


#: pixels past the inpainting radius kept around the holes (OpenCV's own border and rounding)
INPAINT_MARGIN = 4


#: how far beyond its matte at rest the live plate's own object may reach (its filmed motion), px
LIVE_REACH = 4
#: the width of the ramp from the clean plate back to the live plate, px
CLEAN_FEATHER = 2


def clean_plate(rest: np.ndarray, matte: np.ndarray, *, radius: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """The background under an object: its rest frame with the object removed, and where to use it.

    Under a warped element the live plate still holds the filmed object, which shows wherever the
    element has moved off it or is partly transparent (a thin line at the matte's edge, a copy in
    the holes). This plate replaces it: inside the matte (grown by 2 px, the object's anti-aliased
    edge) the rest frame is inpainted (OpenCV Telea) from the background around it, never from the
    object's own colours; beside the object, as far as the live object may reach
    (:data:`LIVE_REACH`), it is the rest frame's background, still; a ramp of
    :data:`CLEAN_FEATHER` px leads back to the live plate.

    Parameters
    ----------
    rest : ndarray of float32, shape (H, W, 4)
        The rest frame, RGBA.
    matte : ndarray of float32, shape (H, W)
        The object's matte at rest (any value above 1/255 is the object).
    radius : float
        Telea's neighbourhood, px.

    Returns
    -------
    clean : ndarray of float32, shape (H, W, 4)
    weight : ndarray of float32, shape (H, W)
        1 where ``clean`` replaces the live plate, 0 where the live plate stays, a ramp between.
    """
    obj = (matte > 1 / 255).astype(np.uint8)
    if not obj.any():
        return rest, np.zeros(matte.shape, np.float32)
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    inside = cv2.dilate(obj, disk) > 0
    clean = inpaint(rest, inside, "telea", radius)
    reach = cv2.dilate(obj, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * LIVE_REACH + 1,) * 2))
    # distance (px) from the reached region: 1 inside it, falling to 0 over the feather
    far = cv2.distanceTransform((reach == 0).astype(np.uint8), cv2.DIST_L2, 3)
    weight = np.clip(1.0 - far / (CLEAN_FEATHER + 1.0), 0.0, 1.0).astype(np.float32)
    return clean, weight


def over_clean(live: np.ndarray, clean: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """The live frame (H, W, 4) with the object's clean plate laid in where ``weight`` > 0."""
    ys, xs = np.nonzero(weight.any(axis=1))[0], np.nonzero(weight.any(axis=0))[0]
    if not len(ys):
        return live
    out = np.array(live, np.float32, order="C")
    _lay_in(
        out,
        np.ascontiguousarray(clean, np.float32),
        np.ascontiguousarray(weight, np.float32),
        ys[0],
        ys[-1] + 1,
        xs[0],
        xs[-1] + 1,
    )
    return out


@numba.njit(cache=True)
def _lay_in(out, clean, weight, y0, y1, x0, x1):  # pragma: no cover - compiled
    """out = clean·w + out·(1 − w) over the rows y0:y1 and columns x0:x1, in place: numpy's own
    rounding (no fused multiply-add), exactly the clean plate where w is 1, in one pass (0.9 ms a
    frame of the demo through numpy's temporaries)."""
    one = np.float32(1)
    for y in range(y0, y1):
        for x in range(x0, x1):
            w = weight[y, x]
            if w == 0:
                continue
            u = one - w
            for c in range(out.shape[2]):
                out[y, x, c] = clean[y, x, c] * w + out[y, x, c] * u
