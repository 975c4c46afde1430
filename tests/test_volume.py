"""DiskVolume: a displacement volume in a file, sliced like the array, never resident as a whole."""

import os

import numpy as np
import pytest

from vfxmodal.errors import VfxmodalError
from vfxmodal.graph.cache import DiskCache
from vfxmodal.io import volume as volume_module
from vfxmodal.io.volume import DiskVolume, load
from vfxmodal.values import Track


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_it_reads_and_writes_as_the_array_does():
    rng = np.random.default_rng(1)
    ref = rng.standard_normal((90, 2, 37)).astype(np.float32)
    vol = DiskVolume.create(ref.shape)
    for start in (64, 0, 32):  # chunks arrive in any order (Dask)
        vol[start : start + 32] = ref[start : start + 32]
    assert vol.shape == ref.shape and vol.nbytes == ref.nbytes and len(vol) == 90
    pixels = np.array([0, 5, 6, 36])
    assert np.array_equal(vol[:, :, pixels], ref[:, :, pixels])
    assert np.array_equal(vol[10:20], ref[10:20]) and np.array_equal(np.asarray(vol), ref)
    assert vol.path is None  # unlinked at once: nothing is left behind


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="needs /proc to read resident memory")
def test_a_volume_larger_than_memory_should_hold_is_never_resident():
    """256 MB written a frame at a time and read back a pixel block at a time: the process's resident
    memory grows by a block (here 8 MB), not by the volume."""
    frames, pixels = 2048, 16384  # 2048 × 2 × 16384 × 4 bytes = 256 MB
    vol = DiskVolume.create((frames, 2, pixels))
    row = np.ones((2, pixels), np.float32)
    before = _rss()
    for i in range(frames):
        vol[i] = row * i
    total = 0.0
    for start in range(0, pixels, 256):
        total += float(vol[:, :, start : start + 256].sum(dtype=np.float64))
    grown = _rss() - before
    assert total == pytest.approx(2 * pixels * frames * (frames - 1) / 2)
    assert grown < 64 * 2**20, f"resident memory grew by {grown / 2**20:.0f} MB"  # measured: 4-9 MB


def test_the_disk_cache_keeps_a_disk_volume_as_a_file_and_opens_it_again(tmp_path, monkeypatch):
    ref = np.arange(3 * 2 * 50, dtype=np.float32).reshape(3, 2, 50)
    vol = DiskVolume.create(ref.shape)
    vol[:] = ref
    cache = DiskCache(tmp_path)
    value = Track(frames=np.arange(3), points=vol, confidence=np.ones((3, 2)))
    assert cache.put("op", "k" * 40, "track", value)
    monkeypatch.setattr(volume_module, "OPEN_ON_DISK_BYTES", 0)  # open, do not read, any array
    back = cache.get("op", "k" * 40, "track")
    assert isinstance(back.points, DiskVolume) and np.array_equal(np.asarray(back.points), ref)
    assert isinstance(load(next(tmp_path.glob("op-*/0.npy"))), DiskVolume)


def test_a_full_disk_is_one_clear_error_naming_the_folder(monkeypatch):
    vol = DiskVolume.create((4, 2, 8))

    def full(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(volume_module.os, "pwrite", full)
    with pytest.raises(VfxmodalError, match="No space left on device.*TMPDIR"):
        vol[0] = np.zeros((2, 8), np.float32)
