"""Reading object masks: a PNG the size of the plate, white where the object is."""

from __future__ import annotations

import os

import cv2
import numpy as np

from vfxmodal.errors import MaskError
from vfxmodal.io.plate import Plate


def _read_exr_matte(path: str) -> np.ndarray | None:
    """An EXR matte as float32 (H, W): its A channel, else the mean of R, G, B, else its one channel."""
    import OpenEXR

    try:
        ch = OpenEXR.File(path, separate_channels=True).channels()
    except Exception:  # not an EXR, or unreadable: reported by the caller
        return None
    if "A" in ch:
        return ch["A"].pixels.astype(np.float32)
    if all(c in ch for c in "RGB"):
        return np.mean([ch[c].pixels.astype(np.float32) for c in "RGB"], axis=0)
    if len(ch) == 1:
        return next(iter(ch.values())).pixels.astype(np.float32)
    return None


def read_matte(path: str | os.PathLike) -> np.ndarray | None:
    """A matte image as float32 (H, W) in [0, 1]: its alpha if it has one, else its grey level.

    PNG/TIFF/JPEG (8 or 16 bit) through OpenCV, EXR through OpenEXR (A, else the mean of R, G, B, else
    its one channel). None when the file cannot be read.
    """
    path = os.fspath(path)
    if path.lower().endswith(".exr"):
        return _read_exr_matte(path)
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        return None
    if img.ndim == 3:
        img = img[:, :, 3] if img.shape[2] == 4 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    scale = 65535.0 if img.dtype == np.uint16 else 255.0 if img.dtype == np.uint8 else 1.0
    return img.astype(np.float32) / np.float32(scale)


def matte_problem(path: str | os.PathLike, size: tuple[int, int]) -> str | None:
    """What is wrong with a matte for a plate of ``size`` (width, height), or None (for validation)."""
    m = read_matte(path)
    if m is None:
        return f"{path}: cannot read this image"
    if (m.shape[1], m.shape[0]) != tuple(size):
        return f"{path} is {m.shape[1]}x{m.shape[0]}, the plate is {size[0]}x{size[1]}"
    return None


def read_mask(path: str | os.PathLike, plate: Plate) -> np.ndarray:
    """Read a mask and bring it to the plate's working grid (ROI and downscale applied).

    Parameters
    ----------
    path : str
        Image the size of the source plate (PNG, TIFF, ... or EXR); white marks the object. An
        alpha channel, if present, is used instead of the colour.
    plate : Plate
        The plate the mask belongs to.

    Returns
    -------
    mask : ndarray of float32, shape (plate.height, plate.width)
        Object weight in [0, 1] (area-averaged when downscaled).
    """
    path = os.fspath(path)
    return _to_plate(path, (_read_sized(path, plate) > 0.5).astype(np.float32), plate)


def _read_sized(path: str, plate: Plate) -> np.ndarray:
    m = read_matte(path)
    if m is None:
        raise MaskError(f"{path}: cannot read the mask image" + ("" if os.path.exists(path) else " (no such file)"))
    if m.shape != (plate.source_height, plate.source_width):
        raise MaskError(
            f"{path}: the mask is {m.shape[1]}x{m.shape[0]}, but the plate {plate.path} is "
            f"{plate.source_width}x{plate.source_height}; a mask must be the size of the plate"
        )
    return m


def label_levels(m: np.ndarray) -> int:
    """How many objects a matte read by :func:`read_matte` labels: N when it is a label image (every
    value below half, 0 the background and 1, 2, ..., N on the 8-bit scale with none left out), else 0.

    A white-on-object mask cannot be below half everywhere (it would be empty), so the two never
    meet."""
    if not m.size or m.max() >= 0.5:
        return 0
    raw = m * np.float32(255)
    levels = np.unique(np.rint(raw))
    if not np.allclose(raw, np.rint(raw), atol=1e-3) or levels[0] != 0 or len(levels) < 2:
        return 0
    return int(levels[-1]) if np.array_equal(levels, np.arange(len(levels))) else 0


def read_objects(path: str | os.PathLike, plate: Plate) -> list[np.ndarray]:
    """The object masks in one image: a white-on-object mask gives one (as :func:`read_mask`), a label
    image (0 the background, pixel value k on the 8-bit scale object k; 16-bit PNGs count 257 a step)
    one per label, in order."""
    path = os.fspath(path)
    m = _read_sized(path, plate)
    n = label_levels(m)
    if not n:
        return [_to_plate(path, (m > 0.5).astype(np.float32), plate)]
    labels = np.rint(m * 255).astype(np.int32)
    return [_to_plate(f"{path} (object {k})", (labels == k).astype(np.float32), plate) for k in range(1, n + 1)]


def _to_plate(path: str, m: np.ndarray, plate: Plate) -> np.ndarray:
    if plate.roi is not None:
        r = plate.roi
        m = m[r.y : r.y + r.h, r.x : r.x + r.w]
    if (m.shape[1], m.shape[0]) != (plate.width, plate.height):
        m = cv2.resize(m, (plate.width, plate.height), interpolation=cv2.INTER_AREA)
    if not (m > 0.5).any():
        raise MaskError(f"{path}: the mask is empty inside the analysed region (nothing is white)")
    return np.ascontiguousarray(m)


def matte_path(modes_path: str | os.PathLike) -> str:
    """Where the matte of a mode file's objects is written: ``fork_modes.exr`` → ``fork_modes.matte.png``."""
    root, _ = os.path.splitext(os.fspath(modes_path))
    return root + ".matte.png"


def write_matte(path: str | os.PathLike, objects: np.ndarray) -> str:
    """Write the objects of a mode set as an 8-bit PNG, what ``--mask`` reads back (edit it in Nuke or
    any paint tool and give it again): white on the object, or with several objects a label image
    (object k has the value k). Atomic; returns the path."""
    from vfxmodal.io.atomic import atomic_write

    path = os.fspath(path)
    with atomic_write(path) as tmp:
        objects = np.asarray(objects)
        image = objects.astype(np.uint8) if objects.max(initial=0) > 1 else (objects > 0).astype(np.uint8) * 255
        ok, buf = cv2.imencode(".png", image)
        if not ok:
            raise MaskError(f"{path}: cannot encode the matte")
        with open(tmp, "wb") as f:
            f.write(buf.tobytes())
    return path
