"""Writing EXR frames: RGBA (premultiplied, half or float) plus float32 data layers, atomically."""

from __future__ import annotations

import cv2
import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.io.atomic import atomic_write

COMPRESSIONS = ("zip", "zips", "piz", "rle", "zstd", "none")


def _compression(name: str):
    import OpenEXR

    table = {
        "zip": OpenEXR.ZIP_COMPRESSION,
        "zips": OpenEXR.ZIPS_COMPRESSION,
        "piz": OpenEXR.PIZ_COMPRESSION,
        "rle": OpenEXR.RLE_COMPRESSION,
        "none": OpenEXR.NO_COMPRESSION,
    }
    if hasattr(OpenEXR, "ZSTD_COMPRESSION"):
        table["zstd"] = OpenEXR.ZSTD_COMPRESSION
    if name not in table:
        raise ParameterError(f"compression: expected one of {', '.join(sorted(table))}, got {name!r}")
    return table[name]


def exr_channels(rgba: np.ndarray, layers: dict[str, np.ndarray], half: bool = True) -> dict[str, np.ndarray]:
    """Channel dict for OpenEXR: R, G, B, A (half unless asked) and float32 data layers (never cast)."""
    chans = {}
    for i, name in enumerate("RGBA"):
        plane = np.ascontiguousarray(rgba[:, :, i], np.float32)
        chans[name] = cv2.multiply(plane, 1.0, dtype=cv2.CV_16F) if half else plane
    for name, plane in layers.items():
        chans[name] = np.ascontiguousarray(plane, np.float32)
    return chans


def write_exr(path: str, channels: dict[str, np.ndarray], header: dict, compression: str = "zip") -> None:
    """Write one EXR frame atomically: a temporary file in the same folder, then a rename.

    A render interrupted at any moment leaves either the previous complete file or none, never a
    truncated frame (leftover ``.tmp-*.exr`` files are ignored and may be deleted).
    """
    import OpenEXR

    hdr = dict(header)
    hdr["compression"] = _compression(compression)
    with atomic_write(path) as tmp:
        OpenEXR.File(hdr, channels).write(tmp)
