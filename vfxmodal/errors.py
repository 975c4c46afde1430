"""The exception hierarchy: one root, typed leaves, messages written for people.

Every error a user can cause (a bad path, a wrong parameter, footage that is too short) is a
:class:`VfxmodalError`. The CLI prints its message and exits with status 2; anything else is a bug
and keeps its traceback.
"""

from __future__ import annotations


class VfxmodalError(Exception):
    """Root of every error vfxmodal raises on purpose."""

    exit_code = 2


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
