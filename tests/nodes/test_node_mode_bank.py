"""mode_bank: the plate streamed once into spectra; persisted on disk as data and read back whole."""

import numpy as np

from vfxmodal.testing import NodeHarness
from vfxmodal.values import ModeBank


def test_the_spectrum_peaks_at_the_bar_modes(banked):
    scene, _, _, _, bank = banked
    assert isinstance(bank, ModeBank) and bank.fps == scene.fps and bank.frame_count == scene.frames
    top = bank.frequencies[np.argmax(bank.power[1:]) + 1]
    assert abs(top - 2.5) <= bank.resolution  # the strongest line is the 2.5 Hz mode, within a bin


def test_a_second_run_reads_the_disk_entry_back_identically(banked):
    _, spec, cache, first, bank = banked
    again = NodeHarness("mode_bank", inputs={"flow": spec}, cache_dir=cache)  # a new graph, the same inputs
    assert again.hash() == first.hash()
    value = again.evaluate()
    assert again.graph.stats["disk_hits"] == ["node"] and again.graph.stats["computed"] == []
    for name in ("frequencies", "power", "snr", "floor", "weights", "mask", "volume"):
        a, b = getattr(bank, name), getattr(value, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert value.grid == bank.grid and value.settings == bank.settings and value.plate.path == bank.plate.path
