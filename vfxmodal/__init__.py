"""vfxmodal: image-space modal bases from video (Davis, Chen & Durand, SIGGRAPH Asia 2015).

The public API::

    from vfxmodal import Plate, __version__, extract_modes, read_modes, write_modes

    plate = Plate("fork.mp4", fps=1000)          # the capture rate, not the container's
    analysis = extract_modes(plate, fmin=20, count=3)
    write_modes("modes.exr", analysis.modeset, version=__version__)
"""

__version__ = "0.1.0"

from vfxmodal.errors import VfxmodalError  # noqa: E402
from vfxmodal.io.mask import read_mask  # noqa: E402
from vfxmodal.io.modefile import read_modes, write_modes  # noqa: E402
from vfxmodal.io.plate import Plate  # noqa: E402
from vfxmodal.values import Mode, ModeBank, ModeSet, Roi  # noqa: E402

#: the analysis (and scipy.signal under it) is imported when first used, not by every command
#: (``vfxmodal render`` never needs it): name → module
_ANALYSIS = {
    "Analysis": "vfxmodal.math.extract",
    "compute_mode_bank": "vfxmodal.analysis",
    "extract_modes": "vfxmodal.analysis",
    "extract_shapes": "vfxmodal.math.extract",
    "select_peaks": "vfxmodal.math.extract",
}


def __getattr__(name: str):
    if name in _ANALYSIS:
        import importlib

        return getattr(importlib.import_module(_ANALYSIS[name]), name)
    raise AttributeError(f"module 'vfxmodal' has no attribute {name!r}")


__all__ = [
    "Analysis",
    "Mode",
    "ModeBank",
    "ModeSet",
    "Plate",
    "Roi",
    "VfxmodalError",
    "compute_mode_bank",
    "extract_modes",
    "extract_shapes",
    "read_mask",
    "read_modes",
    "select_peaks",
    "write_modes",
]
