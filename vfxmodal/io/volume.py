"""A displacement volume larger than memory should hold, kept in a ``.npy`` file and read a block at a time.

The analysis keeps every frame's filtered displacement (a ``(T, 2, N)`` float32 volume) because the
spectra, the shape tests and the modal fits all need the whole clip. On a long high-speed plate that
volume is gigabytes (12,418 frames on a 15,552-point grid: 1.5 GB). :class:`DiskVolume` keeps it in
a file instead: written one frame (or one chunk of frames) at a time, read by frame ranges or by
pixel columns, and mapped only while one block is copied in or out, so the process's resident memory
holds one block, never the volume (the pages stay in the operating system's file cache, which it
reclaims as it needs). The file is an ordinary ``.npy`` array, so the disk cache stores it as it
stores any other array.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from vfxmodal.errors import VfxmodalError


class DiskVolume:
    """A float array in a ``.npy`` file that behaves, for slicing, like the array.

    ``volume[a:b]`` and ``volume[:, :, pixels]`` return in-memory copies; ``volume[a:b] = block``
    writes through. ``np.asarray(volume)`` reads the whole of it (for tests and small volumes).

    Parameters
    ----------
    path : str or Path
        An existing ``.npy`` file (C order, no Python objects).
    writable : bool
        Open for writing too.
    """

    def __init__(self, path: str | os.PathLike, *, writable: bool = False) -> None:
        self.path = str(path)
        self.folder = os.path.dirname(self.path)
        # unbuffered: reads and writes go through pread/pwrite on its descriptor
        self._file = open(path, "r+b" if writable else "rb", buffering=0)  # noqa: SIM115 (held for the volume's life)
        self.writable = writable
        version = np.lib.format.read_magic(self._file)
        header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, fortran, dtype = header(self._file)
        if fortran or dtype.hasobject:
            self._file.close()
            raise ValueError(f"{path}: expected a C-ordered numeric array")
        self.shape, self.dtype, self._offset = tuple(shape), np.dtype(dtype), self._file.tell()

    @classmethod
    def create(cls, shape: tuple[int, ...], dtype=np.float32, *, folder: str | None = None) -> DiskVolume:
        """A new volume in a temporary file (in ``folder``, else the system's temporary folder).

        The file is unlinked at once: it lives as long as the volume object and leaves nothing
        behind when the process ends, however it ends."""
        fd, path = tempfile.mkstemp(prefix="vfxmodal-volume-", suffix=".npy", dir=folder)
        os.close(fd)
        try:
            np.lib.format.open_memmap(path, mode="w+", dtype=np.dtype(dtype), shape=tuple(shape))
            volume = cls(path, writable=True)
        finally:
            os.unlink(path)
        volume.path = None
        volume.folder = os.path.dirname(path)
        return volume

    # --- the array's look --------------------------------------------------------------------

    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    @property
    def nbytes(self) -> int:
        """Bytes of the data (on disk, not in memory)."""
        return self.size * self.dtype.itemsize

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"DiskVolume(shape={self.shape}, dtype={self.dtype}, {self.nbytes / 2**20:.0f} MB on disk)"

    def _map(self, mode: str) -> np.memmap:
        # a fresh map per access, unmapped when it goes out of scope (for keys other than frame
        # ranges and pixel columns: small volumes, tests)
        return np.memmap(self._file, dtype=self.dtype, mode=mode, offset=self._offset, shape=self.shape)

    def _frames(self, key) -> range | None:
        """The frames a key selects when it is a plain frame index or range (else None)."""
        if isinstance(key, int | np.integer):
            i = int(key) + (self.shape[0] if key < 0 else 0)
            return range(i, i + 1) if 0 <= i < self.shape[0] else None
        if isinstance(key, slice) and key.step in (None, 1):
            return range(*key.indices(self.shape[0]))
        return None

    def __getitem__(self, key) -> np.ndarray:
        # Reads go through pread, not a map: gathering a column from every frame through a map
        # faults in whole neighbourhoods of pages (fault-around, huge pages) and made the mapping
        # resident as a whole (1.5 GB on a 12,418-frame clip).
        fd, row = self._file.fileno(), self.size // self.shape[0] * self.dtype.itemsize
        frames = self._frames(key)
        if frames is not None:
            out = np.empty((len(frames), *self.shape[1:]), self.dtype)
            _pread(fd, out, self._offset + frames.start * row)
            return out[0] if isinstance(key, int | np.integer) else out
        if self.ndim == 3 and isinstance(key, tuple) and len(key) == 3 and key[:2] == (slice(None), slice(None)):
            cols = np.arange(self.shape[2])[key[2]]
            if cols.ndim != 1 or not len(cols):
                return np.array(self._map("r")[key])
            lo, hi = int(cols.min()), int(cols.max()) + 1
            t, c, n = self.shape
            size = self.dtype.itemsize
            out = np.empty((t, c, hi - lo), self.dtype)
            for i in range(t):
                for j in range(c):
                    _pread(fd, out[i, j], self._offset + ((i * c + j) * n + lo) * size)
            contiguous = hi - lo == len(cols) and bool(np.all(np.diff(cols) == 1))
            return out if contiguous else out[:, :, cols - lo]
        return np.array(self._map("r")[key])

    def __setitem__(self, key, value) -> None:
        if not self.writable:
            raise ValueError("this volume is read-only")
        frames = self._frames(key)
        if frames is not None:
            block = np.ascontiguousarray(np.broadcast_to(np.asarray(value, self.dtype), (len(frames), *self.shape[1:])))
            row = self.size // self.shape[0] * self.dtype.itemsize
            view = memoryview(block).cast("B")
            done = 0
            try:
                while done < len(view):
                    done += os.pwrite(self._file.fileno(), view[done:], self._offset + frames.start * row + done)
            except OSError as exc:  # a full disk: the user's to fix, not a bug
                raise VfxmodalError(
                    f"cannot write the {self.nbytes / 2**20:.0f} MB displacement volume to {self.folder} "
                    f"({exc.strerror}); free space there or point TMPDIR at a disk that has it"
                ) from None
            return
        mm = self._map("r+")
        mm[key] = value

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        out = self[...]
        return out if dtype is None else out.astype(dtype)

    def save(self, path: str | os.PathLike) -> None:
        """Copy the whole ``.npy`` file (header and data) to ``path``."""
        self._file.seek(0)
        with open(path, "wb") as out:
            shutil.copyfileobj(self._file, out, 16 * 2**20)

    def close(self) -> None:
        self._file.close()


def _pread(fd: int, out: np.ndarray, offset: int) -> None:
    """Fill the contiguous array ``out`` from the file at ``offset``."""
    view = memoryview(out).cast("B")
    done = 0
    while done < len(view):
        got = os.preadv(fd, [view[done:]], offset + done)
        if got <= 0:
            raise OSError(f"volume file ended at byte {offset + done}")
        done += got


#: arrays stored larger than this are opened as a :class:`DiskVolume` rather than read into memory
OPEN_ON_DISK_BYTES = 256 * 2**20


def load(path: str | os.PathLike) -> np.ndarray | DiskVolume:
    """A ``.npy`` array: in memory when small, as a read-only :class:`DiskVolume` when large."""
    if Path(path).stat().st_size > OPEN_ON_DISK_BYTES:
        return DiskVolume(path)
    return np.load(path, allow_pickle=False)
