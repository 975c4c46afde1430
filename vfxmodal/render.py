"""Synthesis (paper §4.6): the displacement field of a modal state and the warp of the rest frame.

D(t) = Σ Re{φᵢ qᵢ(t)} (Eq. 18) is one float32 matrix product over modes. The rest frame is warped
forward: every source pixel lands at p + D(p); where two land on one target pixel, the one that
moves more wins (the paper's depth culling, larger screen motion ≈ closer to the camera); target
pixels nothing lands on are holes (disocclusions), to be inpainted.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import cv2
import numpy as np

from .errors import ParameterError
from .io.modefile import ModeSet


@dataclass
class Image:
    """A frame in the graph.

    Attributes
    ----------
    rgba : ndarray of float32, shape (H, W, 4)
        Scene-linear, premultiplied colour.
    layers : dict of str to ndarray of float32, shape (H, W)
        Data channels (``forward.u``, ``forward.v`` in pixels, ``holes`` in [0, 1]); never colour-managed.
    """

    rgba: np.ndarray
    layers: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return self.rgba.shape[:2]


class ModalBasis:
    """Mode shapes laid out for fast synthesis: a (2K, H·W·2) float32 matrix [Re φ; Im φ].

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
        self.matrix = np.ascontiguousarray(np.concatenate([flat.real, flat.imag]), np.float32)
        self.frequencies = modeset.frequencies
        self.dampings = np.array([m.damping for m in modeset.modes])
        self.shapes = shapes

    def displacement(self, q: np.ndarray) -> np.ndarray:
        """D = Σ Re{φᵢ qᵢ} for complex modal coordinates q (K,): float32 (H, W, 2) in pixels."""
        c = np.concatenate([q.real, -q.imag]).astype(np.float32)
        return (c @ self.matrix).reshape(*self.shape, 2)

    def at(self, x: float, y: float) -> np.ndarray:
        """Shapes at a sub-pixel point (bilinear): complex (K, 2) of x, y displacement per mode."""
        h, w = self.shape
        if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
            raise ParameterError(f"point ({x:g}, {y:g}) is outside the {w}x{h} frame")
        x0, y0 = min(int(x), w - 2), min(int(y), h - 2)
        fx, fy = x - x0, y - y0
        s = self.shapes
        return (
            (1 - fx) * (1 - fy) * s[:, y0, x0]
            + fx * (1 - fy) * s[:, y0, x0 + 1]
            + (1 - fx) * fy * s[:, y0 + 1, x0]
            + fx * fy * s[:, y0 + 1, x0 + 1]
        )


def _to_plate(shapes: np.ndarray, modeset: ModeSet, size: tuple[int, int]) -> np.ndarray:
    """Place shapes analysed on a ROI / downscaled grid into the full plate (zero outside the ROI)."""
    k, h, w, _ = shapes.shape
    if modeset.roi:
        x, y, rw, rh = (int(v) for v in str(modeset.roi).split(","))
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
        Pixels moving less than this stay where they are without being splatted.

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
    (to 1/1024 px; ties: the later source in raster order), so the result is deterministic. The colour is then
    sampled at target − D(winner) with bilinear interpolation, which keeps sub-pixel motion smooth.
    """
    h, w = d.shape[:2]
    dx, dy = d[..., 0].reshape(-1), d[..., 1].reshape(-1)
    mag = np.hypot(dx, dy)
    moving = np.flatnonzero(mag >= still)
    # still pixels show themselves; a pixel that moved away is a hole until something lands on it
    winner = np.arange(h * w, dtype=np.int64)
    winner[moving] = -1
    if moving.size:
        sx = (moving % w).astype(np.float32) + dx[moving]
        sy = (moving // w).astype(np.float32) + dy[moving]
        x0, y0 = np.floor(sx).astype(np.int32), np.floor(sy).astype(np.int32)
        # z-test in one pass: the key packs |D| (1/1024 px steps) above the source index, so the
        # largest key per target is the source that moves most (ties: the later source)
        key = (np.minimum(mag[moving] * 1024, 2**30).astype(np.int64) + 1) << 32 | moving
        best = np.full(h * w + 1, -1, np.int64)  # the last slot collects splats that leave the frame
        trash = h * w
        base = y0 * w + x0
        inx = ((x0 >= 0) & (x0 < w), (x0 >= -1) & (x0 < w - 1))
        iny = ((y0 >= 0) & (y0 < h), (y0 >= -1) & (y0 < h - 1))
        for ox in (0, 1):
            for oy in (0, 1):
                np.maximum.at(best, np.where(inx[ox] & iny[oy], base + (oy * w + ox), trash), key)
        best = best[:trash]
        covered = best >= 0
        winner[covered] = best[covered] & 0xFFFFFFFF
    holes = winner < 0
    win = np.where(holes, 0, winner)
    fwd = d.reshape(-1, 2)[win]
    fwd[holes.reshape(-1)] = 0
    fwd = fwd.reshape(h, w, 2)
    gx, gy = _grid(h, w)
    out = cv2.remap(image, gx - fwd[..., 0], gy - fwd[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if out.ndim == 2:
        out = out[:, :, None]
    holes = holes.reshape(h, w)
    out[holes] = 0
    return out, fwd, holes


@functools.lru_cache(maxsize=4)
def _grid(h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    gx, gy = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    gx.flags.writeable = gy.flags.writeable = False
    return gx, gy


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
