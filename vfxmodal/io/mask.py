"""Reading object masks: a PNG the size of the plate, white where the object is."""

from __future__ import annotations

import os

import cv2
import numpy as np

from vfxmodal.errors import MaskError
from vfxmodal.io.plate import Plate


def read_mask(path: str | os.PathLike, plate: Plate) -> np.ndarray:
    """Read a mask and bring it to the plate's working grid (ROI and downscale applied).

    Parameters
    ----------
    path : str
        Image the size of the source plate; white (or any value above half) marks the object.
        An alpha channel, if present, is used instead of the colour.
    plate : Plate
        The plate the mask belongs to.

    Returns
    -------
    mask : ndarray of float32, shape (plate.height, plate.width)
        Object weight in [0, 1] (area-averaged when downscaled).
    """
    path = os.fspath(path)
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise MaskError(f"{path}: cannot read the mask image" + ("" if os.path.exists(path) else " (no such file)"))
    if img.ndim == 3:
        img = img[:, :, 3] if img.shape[2] == 4 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    scale = 65535.0 if img.dtype == np.uint16 else 255.0 if img.dtype == np.uint8 else 1.0
    m = img.astype(np.float32) / np.float32(scale)
    if m.shape != (plate.source_height, plate.source_width):
        raise MaskError(
            f"{path}: the mask is {m.shape[1]}x{m.shape[0]}, but the plate {plate.path} is "
            f"{plate.source_width}x{plate.source_height}; a mask must be the size of the plate"
        )
    m = (m > 0.5).astype(np.float32)
    if plate.roi is not None:
        r = plate.roi
        m = m[r.y : r.y + r.h, r.x : r.x + r.w]
    if (m.shape[1], m.shape[0]) != (plate.width, plate.height):
        m = cv2.resize(m, (plate.width, plate.height), interpolation=cv2.INTER_AREA)
    if not (m > 0.5).any():
        raise MaskError(f"{path}: the mask is empty inside the analysed region (nothing is white)")
    return np.ascontiguousarray(m)
