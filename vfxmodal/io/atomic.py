"""Writing a file atomically: the one way vfxmodal writes renders, mode files and movies."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def atomic_write(path: str | os.PathLike) -> Iterator[str]:
    """Yield a temporary path in ``path``'s folder (made if missing) to write; on success it is
    renamed to ``path`` with the permissions a new file gets under the umask, on any failure it is
    removed. A reader (or a killed render) sees the previous complete file or none, never half of
    one; leftover ``.tmp-*`` files are ignored and may be deleted."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=folder)
    os.close(fd)
    try:
        yield tmp
        share(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def share(path: str | os.PathLike, mode: int = 0o666) -> None:
    """Give a file (``0o666``) or folder (``0o777``) made by ``tempfile`` — private to its owner —
    the permissions the umask gives anything new: renders and caches are for the whole farm."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, mode & ~umask)
