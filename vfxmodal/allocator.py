"""The C library's allocator, tuned for arrays of megabytes: two process-wide settings, each a no-op
where the C library is not glibc (nothing of vfxmodal is imported here)."""

from __future__ import annotations

import ctypes


def _libc(name: str):
    """The process's own C library function ``name``; None where it has none."""
    try:
        return getattr(ctypes.CDLL(None), name)
    except (OSError, AttributeError, TypeError):
        return None


_ALLOCATOR_SET = False


def reuse_freed_buffers() -> None:
    """Ask glibc's allocator to keep freed blocks of up to 32 MB for reuse instead of returning them
    to the system at once (once per process; :func:`vfxmodal.analysis.compute_mode_bank` asks):
    every frame of the analysis allocates and frees arrays of a few MB, and by default each one came
    back as fresh pages, zeroed by the kernel. On the 3336-frame fork that was 26 s of system time in a 59 s
    analysis (3.6 s after; docs/performance.md). Freed memory over 64 MB at the heap's top is still
    returned. With another C library nothing is changed."""
    global _ALLOCATOR_SET
    if _ALLOCATOR_SET:
        return
    _ALLOCATOR_SET = True
    mallopt = _libc("mallopt")
    if mallopt is None:
        return
    m_trim_threshold, m_mmap_threshold = -1, -3  # <malloc.h>
    mallopt(m_mmap_threshold, 32 << 20)
    mallopt(m_trim_threshold, 64 << 20)


def release_freed_memory() -> None:
    """Give memory freed by a burst of work back to the system now (glibc keeps it in per-thread
    arenas: under eight viewer clients clicking at once that was 230 MB that no click used any more)."""
    trim = _libc("malloc_trim")
    if trim is not None:
        trim(0)
