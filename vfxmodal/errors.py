"""The exception hierarchy: one root, typed leaves, messages written for people.

Every error a user can cause (a bad path, a wrong parameter, footage that is too short) is a
:class:`VfxmodalError`. The CLI prints its message and exits with status 2; anything else is a bug
and keeps its traceback.
"""

from __future__ import annotations


class VfxmodalError(Exception):
    """Root of every error vfxmodal raises on purpose.

    ``param``: the parameter the error is about, when it is about one (a node's check reports it
    there); the message names it too, for a reader without the node.
    """

    exit_code = 2

    def __init__(self, *args, param: str | None = None) -> None:
        super().__init__(*args)
        self.param = param


class PlateError(VfxmodalError):
    """Footage that cannot be read, or is empty, too short or inconsistent."""


class MaskError(VfxmodalError):
    """A mask image that cannot be read or does not match the plate."""


class ParameterError(VfxmodalError, ValueError):
    """A parameter value that is out of range or malformed."""


class ModeFileError(VfxmodalError):
    """A mode file that cannot be read or does not follow the mode-file contract."""


class SelectionError(VfxmodalError):
    """No usable mode could be selected with the given settings."""


def renamed(old: str, new: str) -> None:
    """Say once per call site that ``old`` is now spelled ``new`` (the old spelling still works)."""
    import warnings

    warnings.warn(f"{old} is now {new} (the old spelling still works)", FutureWarning, stacklevel=3)
