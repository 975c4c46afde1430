"""Frame patterns, in one grammar: fileseq's (``####``, ``#`` per digit, ``@``, ``%04d``, ``$F4``).

Every part of vfxmodal that turns a pattern into file names (the plate reader, the EXR writer, the
cache's file fingerprints) goes through these functions, so ``plate.%04d.png``, ``plate.####.png``
and one file of the sequence (``plate.1001.png``) mean the same files everywhere.
"""

from __future__ import annotations

import os
from functools import lru_cache

import fileseq

from vfxmodal.errors import ParameterError


@lru_cache(maxsize=256)
def _sequence(path: str) -> fileseq.FileSequence | None:
    try:
        return fileseq.FileSequence(path, pad_style=fileseq.PAD_STYLE_HASH1)
    except Exception:  # fileseq's ParseException: not a pattern we know
        return None


def is_pattern(path: str) -> bool:
    """Whether ``path`` holds a frame pattern (not a frame number, not a plain file name)."""
    seq = _sequence(os.fspath(path))
    return seq is not None and bool(seq.padding()) and seq.frameSet() is None


def frame_path(pattern: str, frame: int) -> str:
    """The file name of ``frame`` in ``pattern``; raises ParameterError if it has no frame pattern."""
    if not is_pattern(pattern):
        raise ParameterError(f"expected a frame pattern like render.####.exr or render.%04d.exr, got {pattern!r}")
    return _sequence(pattern).frame(frame)


def as_pattern(path: str) -> str | None:
    """A pattern for ``path``: itself if it is one, the sequence of a numbered file (``a.1001.png``
    → ``a.####.png``), else None (a single file, a video)."""
    if is_pattern(path):
        return path
    seq = _sequence(os.fspath(path))
    if seq is None or seq.frameSet() is None:
        return None
    pad = "#" * seq.zfill()
    return (
        os.path.join(seq.dirname(), f"{seq.basename()}{pad}{seq.extension()}")
        if seq.dirname()
        else (f"{seq.basename()}{pad}{seq.extension()}")
    )


def files_on_disk(path: str) -> fileseq.FileSequence | None:
    """The sequence on disk that ``path`` (a pattern, or one numbered file) names; None if none."""
    pattern = as_pattern(path)
    if pattern is None:
        return None
    try:
        return fileseq.findSequenceOnDisk(pattern, pad_style=fileseq.PAD_STYLE_HASH1)
    except Exception:
        return None
