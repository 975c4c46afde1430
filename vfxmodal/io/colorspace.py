"""Colour spaces of plates and renders: vfxmodal's own three names, and OpenColorIO for the rest.

The graph works in scene-linear Rec.709 (sRGB primaries, D65 white), which the OCIO built-in configs
call ``Linear Rec.709 (sRGB)``. A plate or a render names its colour space as

- ``auto``: an EXR as stored (scene-linear), anything else decoded from sRGB (reads only);
- ``srgb`` / ``linear``: the sRGB curve, or already linear Rec.709 — no OCIO needed;
- any colour space (or alias, or role) of the OCIO config: ``$OCIO`` when set, else OCIO's built-in
  studio config (``ocio://studio-config-latest``): ``"sRGB - Texture"``, ``"ACEScg"``,
  ``"Rec.1886 Rec.709 - Display"``, ``"ARRI LogC4"``, ... converted with OCIO's CPU processor.

``opencolorio`` is imported only when an OCIO name is used.
"""

from __future__ import annotations

import functools
import os

import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.math.colour import linear_to_srgb, srgb_to_linear

#: the graph's working space, by its name in the OCIO built-in configs
WORKING = "Linear Rec.709 (sRGB)"
#: names vfxmodal handles itself
NATIVE = ("auto", "srgb", "linear")
BUILTIN_CONFIG = "ocio://studio-config-latest"


def _ocio():
    try:
        import PyOpenColorIO
    except ImportError:
        raise ParameterError(
            "colour spaces other than auto, srgb and linear are OpenColorIO's: pip install opencolorio"
        ) from None
    return PyOpenColorIO


@functools.lru_cache(maxsize=4)
def _config(source: str):
    ocio = _ocio()
    try:
        return ocio.Config.CreateFromFile(source)
    except Exception as exc:  # OCIO raises its own Exception type
        raise ParameterError(f"cannot load the OCIO config {source} ({exc})") from None


def config():
    """The OCIO config in use: ``$OCIO``, else the built-in studio config."""
    return _config(os.environ.get("OCIO") or BUILTIN_CONFIG)


def config_name() -> str:
    return os.environ.get("OCIO") or BUILTIN_CONFIG


def check(name: str) -> str | None:
    """None when ``name`` is a colour space vfxmodal can use, else what is wrong (for validation)."""
    if name in NATIVE:
        return None
    if not name:
        return "expected a colour space name"
    try:
        cfg = config()
    except ParameterError as exc:
        return str(exc)
    if cfg.getColorSpace(name) is None:
        known = [cs.getName() for cs in cfg.getColorSpaces()]
        return (
            f"{name!r} is not a colour space of the OCIO config {config_name()} (it has: {', '.join(known[:12])}, ...)"
        )
    if cfg.getColorSpace(WORKING) is None:
        return f"the OCIO config {config_name()} has no {WORKING!r}, vfxmodal's working space"
    return None


@functools.lru_cache(maxsize=64)
def _processor(source: str, src: str, dst: str):
    return _config(source).getProcessor(src, dst).getDefaultCPUProcessor()


def _apply(rgb: np.ndarray, src: str, dst: str) -> np.ndarray:
    problem = check(src) or check(dst)
    if problem:
        raise ParameterError(f"colorspace: {problem}")
    proc = _processor(config_name(), src, dst)
    if proc.isNoOp():
        return rgb
    out = np.ascontiguousarray(rgb, np.float32).copy()
    proc.applyRGB(out)
    return out


def to_working(rgb: np.ndarray, name: str, *, exr: bool = False) -> np.ndarray:
    """Values as read, (H, W, 3) float32, in colour space ``name`` → the working space.

    ``auto`` keeps an EXR's values as stored (negatives and values above 1 survive) and decodes
    anything else from sRGB.
    """
    if name == "linear" or (name == "auto" and exr):
        return rgb
    if name in ("auto", "srgb"):
        return srgb_to_linear(rgb)
    return _apply(rgb, name, WORKING)


def from_working(rgb: np.ndarray, name: str) -> np.ndarray:
    """Working-space values → colour space ``name`` (``linear``: unchanged)."""
    if name in ("linear", "auto"):
        return rgb
    if name == "srgb":
        return linear_to_srgb(rgb)
    return _apply(rgb, WORKING, name)


def label(name: str) -> str:
    """The name a header records for the colour space ``name``."""
    return {"linear": WORKING, "auto": WORKING, "srgb": "sRGB Encoded Rec.709 (sRGB)"}.get(name, name)
