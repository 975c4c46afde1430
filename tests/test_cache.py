"""The cache: data only (never a pickle), keyed by what made the value, bounded, and robust to damage."""

import json
import logging
import os
import pickle
import subprocess
import sys
import time

import numpy as np
import pytest

from vfxmodal.graph import engine as graph
from vfxmodal.graph.cache import DiskCache, MemoryCache, decode, encode, nbytes, parse_size
from vfxmodal.io.modefile import Mode, ModeSet
from vfxmodal.testing import NodeHarness

PLUGIN = """
import os
import numpy as np
from vfxmodal.graph import NodeType, Param
from vfxmodal.values import Mode, ModeSet

class Slow(NodeType):
    op = "slow"
    params = {"f": Param("float", 3.0), "log": Param("str", "")}
    output = "modes"
    persist = True

    def compute(self, ctx):
        with open(ctx.value("log"), "a") as f:
            f.write("computed\\n")
        shape = np.full((6, 7, 2), 0.5 + 0.25j, np.complex64)
        return ModeSet([Mode(ctx.value("f"), 0.01, shape, mpc=0.99)], fps=60, attributes={"vfxmodal/x": "y"})

NODE = Slow
"""


@pytest.fixture
def slow(tmp_path, monkeypatch):
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "slow.py").write_text(PLUGIN)
    monkeypatch.setenv("VFXMODAL_NODE_PATH", str(folder))
    monkeypatch.setattr(graph, "_LOADED", {})
    log = tmp_path / "computed.log"
    cache = tmp_path / "cache"

    def run():
        h = NodeHarness("slow", params={"log": str(log)}, cache_dir=cache)
        value = h.evaluate()
        return value, log.read_text().count("computed") if log.exists() else 0

    return run, cache


def test_a_value_is_stored_as_data_and_read_back(slow):
    run, cache = slow
    first, n1 = run()
    second, n2 = run()
    assert (n1, n2) == (1, 1)  # the second run read the disk
    assert np.array_equal(first.modes[0].shape, second.modes[0].shape) and second.modes[0].mpc == 0.99
    assert second.fps == 60 and second.attributes == {"vfxmodal/x": "y"}
    files = [p.name for p in cache.rglob("*") if p.is_file()]
    assert files and all(f == "entry.json" or f.endswith(".npy") for f in files)
    for f in cache.rglob("*.npy"):
        np.load(f, allow_pickle=False)  # plain arrays, no objects


@pytest.mark.parametrize("damage", ["truncate-array", "garbage-json", "foreign-key", "newer-format", "bad-kind"])
def test_a_damaged_or_foreign_entry_is_ignored_with_a_warning_and_recomputed(slow, damage, caplog):
    run, cache = slow
    run()
    (entry,) = [p for p in cache.iterdir() if p.is_dir()]
    meta = json.loads((entry / "entry.json").read_text())
    if damage == "truncate-array":
        npy = next(entry.glob("*.npy"))
        npy.write_bytes(npy.read_bytes()[:40])
    elif damage == "garbage-json":
        (entry / "entry.json").write_text("{not json")
    else:
        key = {"foreign-key": "key", "newer-format": "version", "bad-kind": "kind"}[damage]
        meta[key] = {"key": "0" * 64, "version": 99, "kind": "image"}[key]
        (entry / "entry.json").write_text(json.dumps(meta))
    with caplog.at_level(logging.WARNING, logger="vfxmodal"):
        value, n = run()
    assert n == 2 and value.modes[0].frequency == 3.0
    assert any("is unusable" in r.message and "recomputing" in r.message for r in caplog.records)
    _, n = run()
    assert n == 2  # the recomputed entry replaced the bad one


def test_an_old_pickle_in_the_cache_is_never_loaded_and_prune_removes_it(slow, tmp_path):
    run, cache = slow
    cache.mkdir()
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    (cache / "slow-0123456789abcdef01234567.pkl").write_bytes(pickle.dumps(Evil()))
    run()
    run()
    assert not marker.exists()
    out = subprocess.run(
        [sys.executable, "-m", "vfxmodal", "cache", "info", "--cache", str(cache)], capture_output=True, text=True
    )
    assert out.returncode == 0 and "entries  1," in out.stdout and "unusable 1," in out.stdout, out.stdout
    out = subprocess.run(
        [sys.executable, "-m", "vfxmodal", "cache", "prune", "--cache", str(cache)], capture_output=True, text=True
    )
    assert out.returncode == 0 and "removed  1 entries" in out.stdout
    assert not list(cache.glob("*.pkl")) and len([p for p in cache.iterdir()]) == 1
    out = subprocess.run(
        [sys.executable, "-m", "vfxmodal", "cache", "prune", "--all", "--cache", str(cache)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0 and not list(cache.iterdir())


def test_the_disk_cache_keeps_under_its_cap_dropping_the_least_recently_used(tmp_path):
    disk = DiskCache(tmp_path, max_bytes=2_500_000)
    shape = np.zeros((500, 500, 2), np.complex64)  # 4 MB: over the cap alone, kept as the newest
    small = np.zeros((200, 250, 2), np.complex64)  # 0.8 MB each
    for i in range(3):
        disk.put("sel", str(i) * 64, "modes", ModeSet([Mode(1.0 + i, 0.0, small)], fps=30))
        time.sleep(0.02)
    os.utime(disk.path("sel", "0" * 64) / "entry.json")  # entry 0 read again: now the most recent
    disk.put("sel", "3" * 64, "modes", ModeSet([Mode(9.0, 0.0, small)], fps=30))
    kept = sorted(e["name"][-2:] for e in disk.entries())
    assert kept == ["00", "22", "33"]  # 1 was the least recently used
    total = sum(e["bytes"] for e in disk.entries())
    assert total <= 2_500_000 + 200_000  # the cap, plus the entries' JSON
    disk.put("sel", "f" * 64, "modes", ModeSet([Mode(9.0, 0.0, shape)], fps=30))
    assert [e["name"][-2:] for e in disk.entries()] == ["ff"]


def test_the_memory_cache_is_bounded_by_bytes():
    mem = MemoryCache(max_bytes=10_000_000)
    for i in range(10):
        mem.put(str(i), np.zeros(1_000_000, np.float32))  # 4 MB each
    assert len(mem) == 2 and mem.bytes <= 10_000_000 and "9" in mem and "0" not in mem
    assert mem.get("8") is not None
    mem.put("10", np.zeros(1_000_000, np.float32))
    assert "8" in mem and "9" not in mem  # 8 was used more recently than 9


def test_encoding_keeps_types_and_refuses_code():
    value = {"a": (1, 2.5, float("nan")), "b": [np.arange(3, dtype=np.int16)], "c": None}
    arrays = []
    back = decode(json.loads(json.dumps(encode(value, arrays))), dict(enumerate(arrays)))
    assert back["a"][:2] == (1, 2.5) and np.isnan(back["a"][2]) and back["b"][0].dtype == np.int16
    with pytest.raises(TypeError):
        encode({"f": lambda x: x}, [])
    with pytest.raises(ValueError, match="unknown type"):
        decode({"$type": "Popen", "fields": {}}, {})
    assert nbytes({"x": np.zeros(10, np.float64)}) >= 80


@pytest.mark.parametrize("text,value", [("20G", 20 * 2**30), ("512M", 512 * 2**20), ("1.5K", 1536), ("100", 100)])
def test_sizes_read_as_people_write_them(text, value):
    assert parse_size(text) == value
