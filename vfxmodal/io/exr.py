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


def timecode(frame: int, fps: float):
    """SMPTE timecode of a frame number at a frame rate, as an OpenEXR ``timeCode`` attribute.

    Non-drop-frame, counted at the nominal rate (24 for 23.976, 30 for 29.97), frame 0 being
    00:00:00:00. Above 30 fps, two frames share a timecode frame and ``fieldPhase`` tells them apart
    (SMPTE ST 12 for 50 and 60 fps).
    """
    import OpenEXR

    nominal = max(1, round(fps))
    pairs = nominal > 30
    base = (nominal + 1) // 2 if pairs else nominal
    n = frame // 2 if pairs else frame
    tc = OpenEXR.TimeCode()
    total = int(n) // base
    tc.hours, tc.minutes, tc.seconds, tc.frame = (total // 3600) % 24, (total // 60) % 60, total % 60, int(n) % base
    tc.fieldPhase = bool(pairs and frame % 2)
    return tc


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
