"""The mode file: a multi-part EXR holding an image-space modal basis.

Contract (read by acceptance checks; keep it exactly):

* one part per mode, in ascending frequency, named ``mode_0``, ``mode_1``, ...;
* each part's header has float attributes ``frequency`` (Hz) and ``damping`` (ratio, always a
  float) and ``framesPerSecond`` (the capture rate);
* channels ``x.real``, ``x.imag``, ``y.real``, ``y.imag``: float32, pixels of displacement per
  unit modal coordinate, rows top-down (EXR convention; Nuke's y axis points up, so a positive
  ``y`` here moves a pixel *down* the image);
* the full resolution of the plate, unless the analysis used a ROI or a downscale; those are
  recorded as ``vfxmodal/roi`` (``X,Y,W,H`` in source pixels) and ``vfxmodal/downscale``.

Extra attributes: ``vfxmodal/dampingResolved`` (1 or 0; 0 means the decay could not be measured
from this clip and ``damping`` is an upper bound), ``vfxmodal/power`` (px², mean squared
amplitude in the mask), the quality figures ``vfxmodal/frequencyError`` (Hz) and
``vfxmodal/dampingError`` (standard errors of the modal fit), ``vfxmodal/snr`` (dB over the noise
floor of the pixels that move most) and ``vfxmodal/mpc`` (modal phase collinearity, 0–1),
``vfxmodal/version`` and the analysis settings.

The object a mode moves (format 3): channel ``matte`` (float32, 1 on the object, 0 elsewhere) and
the int attribute ``vfxmodal/object`` (its label, 1, 2, ... when a plate holds several objects). A
comp reads one part and has the mode with its object's matte; :func:`read_modes` gives the labels
back as the mode set's ``objects``.

What a mode is (format 4): the string attribute ``vfxmodal/kind``, ``mode`` (a standing mode: its
pixels move in phase) or ``operating`` (an operating deflection shape: a coherent line whose pixels
do not, such as a running machine's or a travelling wave's; its shape is complex and renders as a
mode's does).

Format version: ``vfxmodal/format`` (int) is :data:`FORMAT`. Files without it are format 1 (before
the quality figures), format 2 files have no matte, format 3 files no kind; all read unchanged, their
unknown figures NaN, their objects unknown (``objects`` None) and every part a ``mode``; reading any
older file and writing it again with :func:`write_modes` upgrades it. A file of a newer format is
refused with a message to update vfxmodal.
"""

from __future__ import annotations

import os
from fractions import Fraction

import numpy as np

from vfxmodal.errors import ModeFileError
from vfxmodal.io.atomic import atomic_write
from vfxmodal.values import Mode, ModeSet

CHANNELS = ("x.real", "x.imag", "y.real", "y.imag")
#: the mode-file format written (1: no format attribute, no quality figures; 2: quality figures;
#: 3: each mode's object, its matte and label; 4: each mode's kind)
FORMAT = 4
#: the values of ``vfxmodal/kind``
KINDS = ("mode", "operating")


def write_modes(path: str | os.PathLike, modeset: ModeSet, *, version: str | None = None) -> None:
    """Write a mode file atomically (a temporary file in the same folder, then a rename).

    Modes are sorted by frequency before writing. ``version``: the vfxmodal release that made the
    modes, recorded as ``vfxmodal/version`` (the applications pass ``vfxmodal.__version__``; the
    analysis itself does not know it, so that a release changes no cached value). Raises
    ModeFileError for an empty set.
    """
    import OpenEXR

    path = os.fspath(path)
    if not modeset.modes:
        raise ModeFileError(f"{path}: no modes to write")
    modes = sorted(modeset.modes, key=lambda m: m.frequency)
    h, w = modes[0].shape.shape[:2]
    parts = []
    for i, m in enumerate(modes):
        if m.shape.shape != (h, w, 2):
            raise ModeFileError(f"{path}: mode {i} has shape {m.shape.shape}, expected {(h, w, 2)}")
        header = {
            "frequency": float(m.frequency),
            "damping": float(m.damping),
            "framesPerSecond": Fraction(modeset.fps),
            "vfxmodal/format": FORMAT,
            "compression": OpenEXR.ZIP_COMPRESSION,
            "vfxmodal/dampingResolved": int(bool(m.damping_resolved)),
            "vfxmodal/power": float(m.power),
            "vfxmodal/kind": str(m.kind),
            "vfxmodal/downscale": float(modeset.downscale),
            **{key: float(getattr(m, name)) for key, name in _QUALITY.items() if np.isfinite(getattr(m, name))},
        }
        if m.kind not in KINDS:
            raise ModeFileError(f"{path}: mode {i} is of kind {m.kind!r}, expected one of {', '.join(KINDS)}")
        if version is not None:
            header["vfxmodal/version"] = str(version)
        if modeset.roi:
            header["vfxmodal/roi"] = str(modeset.roi)
        if modeset.objects is not None:
            header["vfxmodal/object"] = int(m.object)
        for k, v in modeset.attributes.items():
            header.setdefault(k, v)
        shape = m.shape
        channels = {
            "x.real": np.ascontiguousarray(shape[:, :, 0].real, np.float32),
            "x.imag": np.ascontiguousarray(shape[:, :, 0].imag, np.float32),
            "y.real": np.ascontiguousarray(shape[:, :, 1].real, np.float32),
            "y.imag": np.ascontiguousarray(shape[:, :, 1].imag, np.float32),
        }
        if modeset.objects is not None:
            if modeset.objects.shape != (h, w):
                raise ModeFileError(f"{path}: the objects are {modeset.objects.shape}, the modes {(h, w)}")
            channels["matte"] = (modeset.objects == m.object).astype(np.float32)
        parts.append(OpenEXR.Part(header, channels, name=f"mode_{i}"))
    with atomic_write(path) as tmp:
        OpenEXR.File(parts).write(tmp)


def read_modes(path: str | os.PathLike) -> ModeSet:
    """Read a mode file written by :func:`write_modes` (or by anything following the contract)."""
    import OpenEXR

    path = os.fspath(path)
    if not os.path.exists(path):
        raise ModeFileError(f"{path}: no such mode file")
    try:
        f = OpenEXR.File(path, separate_channels=True)
    except Exception as exc:
        raise ModeFileError(f"{path}: cannot read this EXR ({exc})") from exc
    modes, fps, roi, downscale, attrs = [], None, None, 1.0, {}
    objects = None
    for i, part in enumerate(f.parts):
        where = f"{path}: part {i} ({part.name()!r})"
        hdr = part.header
        _check_header(hdr, where)
        missing = [c for c in CHANNELS if c not in part.channels]
        if missing:
            raise ModeFileError(f"{where}: missing channels {', '.join(missing)}")
        px = {c: part.channels[c].pixels.astype(np.float32) for c in CHANNELS}
        shape = np.empty(px["x.real"].shape + (2,), np.complex64)
        shape[:, :, 0] = px["x.real"] + 1j * px["x.imag"]
        shape[:, :, 1] = px["y.real"] + 1j * px["y.imag"]
        modes.append(
            Mode(
                frequency=hdr["frequency"],
                damping=hdr["damping"],
                shape=shape,
                damping_resolved=bool(hdr.get("vfxmodal/dampingResolved", 1)),
                power=float(hdr.get("vfxmodal/power", 0.0)),
                **{name: float(hdr[key]) for key, name in _QUALITY.items() if key in hdr},
                object=int(hdr.get("vfxmodal/object", 1)),
                kind=str(hdr.get("vfxmodal/kind", "mode")),
            )
        )
        if "matte" in part.channels:
            on = part.channels["matte"].pixels > 0.5
            if objects is None:
                objects = np.zeros(on.shape, np.uint8)
            if on.shape == objects.shape:
                objects[on] = modes[-1].object
        if i == 0:
            fps = _fps(hdr, where)
            roi = hdr.get("vfxmodal/roi")
            downscale = float(hdr.get("vfxmodal/downscale", 1.0))
            attrs = {k: v for k, v in hdr.items() if k.startswith("vfxmodal/") and k not in _PER_MODE}
    if not modes:
        raise ModeFileError(f"{path}: the file has no mode parts")
    freqs = [m.frequency for m in modes]
    if freqs != sorted(freqs):
        raise ModeFileError(f"{path}: modes are not in ascending frequency: {freqs}")
    return ModeSet(modes=modes, fps=fps, roi=roi, downscale=downscale, attributes=attrs, objects=objects)


def read_mode_header(path: str | os.PathLike) -> dict:
    """What a mode file holds without reading its pixels: ``count``, ``fps`` (Fraction), ``shape``
    (height, width), ``frequencies`` (Hz), ``format`` and ``whole_plate`` (no ROI or downscale: its
    pixels are the plate's); raises ModeFileError as :func:`read_modes`."""
    import OpenEXR

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ModeFileError(f"{path}: no such mode file")
    try:
        f = OpenEXR.File(path, header_only=True)
        parts = list(f.parts)
    except Exception as exc:
        raise ModeFileError(f"{path}: cannot read this EXR ({exc})") from exc
    if not parts:
        raise ModeFileError(f"{path}: the file has no mode parts")
    freqs = []
    for i, part in enumerate(parts):
        where = f"{path}: part {i} ({part.name()!r})"
        _check_header(part.header, where)
        freqs.append(part.header["frequency"])
    if freqs != sorted(freqs):
        raise ModeFileError(f"{path}: modes are not in ascending frequency: {freqs}")
    lo, hi = parts[0].header["dataWindow"]
    return {
        "count": len(parts),
        "fps": _fps(parts[0].header, f"{path}: part 0"),
        "shape": (int(hi[1] - lo[1] + 1), int(hi[0] - lo[0] + 1)),
        "frequencies": freqs,
        "format": int(parts[0].header.get("vfxmodal/format", 1)),
        # the modes cover the whole plate at its resolution (no ROI, no downscale)
        "whole_plate": "vfxmodal/roi" not in parts[0].header
        and float(parts[0].header.get("vfxmodal/downscale", 1.0)) == 1.0,
    }


def _check_header(hdr: dict, where: str) -> None:
    fmt = hdr.get("vfxmodal/format", 1)
    if not isinstance(fmt, int) or fmt > FORMAT:
        raise ModeFileError(
            f"{where}: mode-file format {fmt!r} is newer than this vfxmodal reads ({FORMAT}); update it"
        )
    for key in ("frequency", "damping"):
        if not isinstance(hdr.get(key), float):
            raise ModeFileError(f"{where}: expected a float attribute '{key}'")
    if not (np.isfinite(hdr["frequency"]) and hdr["frequency"] > 0):
        raise ModeFileError(f"{where}: frequency must be a positive number of Hz, got {hdr['frequency']!r}")
    if not (np.isfinite(hdr["damping"]) and hdr["damping"] >= 0):
        raise ModeFileError(f"{where}: damping must be a ratio >= 0, got {hdr['damping']!r}")
    if hdr.get("vfxmodal/kind", "mode") not in KINDS:
        raise ModeFileError(f"{where}: vfxmodal/kind must be one of {', '.join(KINDS)}, got {hdr['vfxmodal/kind']!r}")


def _fps(hdr: dict, where: str) -> Fraction:
    fr = hdr.get("framesPerSecond")
    if fr is None:
        raise ModeFileError(f"{where}: no framesPerSecond attribute")
    fps = Fraction(int(fr[0]), int(fr[1])) if isinstance(fr, np.ndarray) else Fraction(fr)
    if fps <= 0:
        raise ModeFileError(f"{where}: framesPerSecond must be positive, got {fps}")
    return fps


#: per-mode quality figures: header attribute → Mode field
_QUALITY = {
    "vfxmodal/mpc": "mpc",
    "vfxmodal/snr": "snr_db",
    "vfxmodal/frequencyError": "frequency_error",
    "vfxmodal/dampingError": "damping_error",
}
_PER_MODE = {
    "vfxmodal/format",
    "vfxmodal/dampingResolved",
    "vfxmodal/power",
    "vfxmodal/roi",
    "vfxmodal/downscale",
    "vfxmodal/object",
    "vfxmodal/kind",
    *_QUALITY,
}
