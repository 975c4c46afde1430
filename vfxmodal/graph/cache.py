"""The one owner of cached node values: in memory (least recently used, bounded by bytes) and on
disk (data only, versioned, bounded by size).

On disk an entry is a folder ``<op>-<key>`` holding ``entry.json`` (format and version, the full
key, the node's op, version, output kind and code fingerprint, and the value's structure) and one
``.npy`` file per array. Nothing is unpickled: a value is rebuilt only from JSON and
``numpy.load(allow_pickle=False)``, and only into the types registered in :mod:`vfxmodal.graph.kinds`, so
an entry written by someone else on a shared farm cache can at worst be wrong data (and is then
rejected by its key), never code. An entry that is damaged, foreign, of another format version or
whose key does not match is ignored with a warning and recomputed.

The disk cache keeps at most ``VFXMODAL_CACHE_SIZE`` bytes (default 20G; suffixes K, M, G, T):
after each write the entries used least recently are removed. ``vfxmodal cache info`` and
``vfxmodal cache prune`` show and trim it.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import re
import shutil
import tempfile
import time
from collections import OrderedDict
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.graph import kinds
from vfxmodal.io.atomic import share
from vfxmodal.io.volume import DiskVolume
from vfxmodal.io.volume import load as load_array

log = logging.getLogger("vfxmodal")

FORMAT = "vfxmodal-cache"
FORMAT_VERSION = 1
ENTRY = "entry.json"
DEFAULT_DISK_BYTES = 20 * 2**30
DEFAULT_MEMORY_BYTES = 4 * 2**30


def default_cache_dir() -> Path:
    """``$VFXMODAL_CACHE``, else ``$XDG_CACHE_HOME/vfxmodal``, else ``~/.cache/vfxmodal``."""
    root = os.environ.get("VFXMODAL_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "vfxmodal"
    )
    return Path(root)


def parse_size(text: str | int | float, what: str = "size") -> int:
    """``"20G"``, ``"512M"``, ``"1.5T"`` or a number of bytes → bytes."""
    if isinstance(text, int | float) and not isinstance(text, bool):
        value = float(text)
    else:
        t = str(text).strip().upper().removesuffix("B").removesuffix("I")
        scale = 1
        if t and t[-1] in "KMGT":
            scale = 1024 ** ("KMGT".index(t[-1]) + 1)
            t = t[:-1]
        try:
            value = float(t) * scale
        except ValueError:
            value = float("nan")
    if not (math.isfinite(value) and value >= 0):
        raise ParameterError(f"{what}: expected a size like 20G, 512M or a number of bytes, got {text!r}")
    return int(value)


def format_size(n: float) -> str:
    """Bytes as people read them: ``512 B``, ``1.5 K``, ``20.0 G`` (the units :func:`parse_size` reads)."""
    for unit in ("B", "K", "M", "G"):
        if n < 1024:
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} T"


def _env_size(name: str, default: int) -> int:
    raw = os.environ.get(name)
    return parse_size(raw, name) if raw else default


# --- sizes -------------------------------------------------------------------------------------


def nbytes(value: Any, _depth: int = 0) -> int:
    """Approximate memory held by a value: its arrays, walked through dataclasses and containers."""
    if _depth > 8:
        return 64
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return 64 + sum(nbytes(getattr(value, f.name), _depth + 1) for f in dataclasses.fields(value))
    if isinstance(value, list | tuple):
        return 64 + sum(nbytes(v, _depth + 1) for v in value)
    if isinstance(value, dict):
        return 64 + sum(nbytes(v, _depth + 1) for v in value.values())
    return 64


class MemoryCache:
    """Values by key, least recently used dropped first once ``max_bytes`` is passed."""

    def __init__(self, max_bytes: int | None = None) -> None:
        self.max_bytes = _env_size("VFXMODAL_MEMORY_CACHE", DEFAULT_MEMORY_BYTES) if max_bytes is None else max_bytes
        self._items: OrderedDict[str, tuple[Any, int]] = OrderedDict()
        self.bytes = 0

    def __contains__(self, key: str) -> bool:
        return key in self._items

    def __len__(self) -> int:
        return len(self._items)

    def get(self, key: str, default: Any = None) -> Any:
        item = self._items.get(key)
        if item is None:
            return default
        self._items.move_to_end(key)
        return item[0]

    def put(self, key: str, value: Any) -> None:
        if key in self._items:
            self.bytes -= self._items.pop(key)[1]
        size = nbytes(value)
        self._items[key] = (value, size)
        self.bytes += size
        while self.bytes > self.max_bytes and len(self._items) > 1:
            _, (_, old) = self._items.popitem(last=False)
            self.bytes -= old


# --- values as data ----------------------------------------------------------------------------


class NotStorable(TypeError):
    """A value holds something that is not data (a function, an open file)."""


def _types() -> dict[str, type]:
    from vfxmodal.io.plate import Plate

    out = {t.__name__: t for k in kinds.KINDS.values() for t in k.types}
    out["Mode"] = kinds.Mode
    out["Plate"] = Plate
    return out


def encode(value: Any, arrays: list[np.ndarray]) -> Any:
    """A JSON-able tree for ``value``; its arrays are appended to ``arrays`` and referenced by index."""
    from vfxmodal.io.plate import Plate

    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else {"$float": repr(value)}
    if isinstance(value, np.ndarray | DiskVolume):
        if value.dtype.hasobject:
            raise NotStorable("an array of Python objects")
        arrays.append(value)
        return {"$array": len(arrays) - 1}
    if isinstance(value, Fraction):
        return {"$fraction": [value.numerator, value.denominator]}
    if isinstance(value, tuple):
        return {"$tuple": [encode(v, arrays) for v in value]}
    if isinstance(value, list):
        return [encode(v, arrays) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise NotStorable("a mapping with keys that are not strings")
        return {"$dict": {k: encode(v, arrays) for k, v in value.items()}}
    if isinstance(value, Plate):
        first, last = value.frame_numbers[0], value.frame_numbers[-1]
        state = {
            "path": value.path,
            "fps": value.fps,
            "frames": [first, last],
            "roi": str(value.roi) if value.roi else None,
        }
        state["downscale"] = value.downscale
        return {"$type": "Plate", "fields": state}
    name = type(value).__name__
    if dataclasses.is_dataclass(value) and _types().get(name) is type(value):
        fields = {f.name: encode(getattr(value, f.name), arrays) for f in dataclasses.fields(value) if f.init}
        return {"$type": name, "fields": fields}
    raise NotStorable(f"a {name}")


def decode(tree: Any, arrays: dict[int, np.ndarray]) -> Any:
    """The value :func:`encode` described; only registered types are built."""
    if isinstance(tree, list):
        return [decode(v, arrays) for v in tree]
    if not isinstance(tree, dict):
        return tree
    if "$array" in tree:
        return arrays[int(tree["$array"])]
    if "$float" in tree:
        return float(tree["$float"])
    if "$fraction" in tree:
        n, d = tree["$fraction"]
        return Fraction(int(n), int(d))
    if "$tuple" in tree:
        return tuple(decode(v, arrays) for v in tree["$tuple"])
    if "$dict" in tree:
        return {str(k): decode(v, arrays) for k, v in tree["$dict"].items()}
    if "$type" in tree:
        cls = _types().get(tree["$type"])
        if cls is None:
            raise ValueError(f"unknown type {tree['$type']!r}")
        fields = {k: decode(v, arrays) for k, v in tree["fields"].items()}
        if tree["$type"] == "Plate":
            return cls(
                fields["path"],
                fps=fields["fps"],
                frame_range=tuple(fields["frames"]),
                roi=fields["roi"],
                downscale=fields["downscale"],
            )
        return cls(**fields)
    raise ValueError("a mapping without a type tag")


# --- the disk cache ----------------------------------------------------------------------------


class DiskCache:
    """Entries of persisted node values under ``folder`` (see the module docstring)."""

    def __init__(self, folder: str | os.PathLike, max_bytes: int | None = None) -> None:
        self.folder = Path(folder)
        self.max_bytes = _env_size("VFXMODAL_CACHE_SIZE", DEFAULT_DISK_BYTES) if max_bytes is None else max_bytes

    def path(self, op: str, key: str) -> Path:
        return self.folder / f"{op}-{key[:32]}"

    def has(self, op: str, key: str) -> bool:
        return (self.path(op, key) / ENTRY).is_file()

    def get(self, op: str, key: str, kind: str) -> Any:
        """The stored value, or :data:`MISSING` (absent, or unusable: then a warning says why)."""
        folder = self.path(op, key)
        meta_path = folder / ENTRY
        if not meta_path.is_file():
            return MISSING
        try:
            meta = json.loads(meta_path.read_text())
            if meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
                raise ValueError(
                    f"format {meta.get('format')!r} version {meta.get('version')!r}, expected {FORMAT} {FORMAT_VERSION}"
                )
            if meta.get("key") != key or meta.get("op") != op or meta.get("kind") != kind:
                raise ValueError("its key, op or kind is not this node's (a foreign entry)")
            arrays = {i: load_array(folder / f"{i}.npy") for i in range(int(meta["arrays"]))}
            value = decode(meta["value"], arrays)
            problem = kinds.check(kind, value)
            if problem:
                raise ValueError(problem)
        except Exception as exc:  # damaged, truncated, foreign: recompute, never fail
            log.warning("cache entry %s is unusable (%s: %s); recomputing", folder, type(exc).__name__, exc)
            return MISSING
        os.utime(meta_path)  # last used, for pruning
        return value

    def put(self, op: str, key: str, kind: str, value: Any, info: dict | None = None) -> bool:
        """Store ``value``; False (with a note in the log) if it is not data or the disk refuses."""
        arrays: list[np.ndarray] = []
        try:
            tree = encode(value, arrays)
        except NotStorable as exc:
            log.warning("%s: its value holds %s; not cached on disk", op, exc)
            return False
        meta = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "key": key,
            "op": op,
            "kind": kind,
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "bytes": int(sum(a.nbytes for a in arrays)),
            "arrays": len(arrays),
            **(info or {}),
            "value": tree,
        }
        final = self.path(op, key)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=".tmp-", dir=self.folder))
            try:
                for i, a in enumerate(arrays):
                    if isinstance(a, DiskVolume):
                        a.save(tmp / f"{i}.npy")
                    else:
                        np.save(tmp / f"{i}.npy", np.ascontiguousarray(a), allow_pickle=False)
                (tmp / ENTRY).write_text(json.dumps(meta))
                share(tmp, 0o777)
                if final.exists():
                    shutil.rmtree(final, ignore_errors=True)
                os.replace(tmp, final)
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise
        except OSError as exc:
            log.warning("cannot write the cache entry %s (%s); going on without it", final, exc)
            return False
        self.prune(self.max_bytes, keep={final.name}, unusable=False)
        return True

    def entries(self) -> list[dict]:
        """What is ours in the folder: entry folders (``ok`` when of this format), leftovers of killed
        writes (``.tmp-*``) and pickles of older versions (``<op>-<key>.pkl``); anything else is left
        alone. Each with name, path, op, bytes and last use (s since the epoch)."""
        out = []
        if not self.folder.is_dir():
            return out
        for p in sorted(self.folder.iterdir()):
            legacy = p.is_file() and _LEGACY.fullmatch(p.name)
            meta_path = p / ENTRY
            if not (legacy or p.name.startswith(".tmp-") or (p.is_dir() and meta_path.is_file())):
                continue
            item = {
                "name": p.name,
                "path": p,
                "bytes": _tree_size(p),
                "used": p.stat().st_mtime,
                "op": None,
                "ok": False,
            }
            if meta_path.is_file() and not p.name.startswith(".tmp-"):
                item["used"] = meta_path.stat().st_mtime
                try:
                    meta = json.loads(meta_path.read_text())
                    item["op"] = meta.get("op")
                    item["ok"] = meta.get("format") == FORMAT and meta.get("version") == FORMAT_VERSION
                except (OSError, ValueError):
                    pass
            out.append(item)
        return out

    def prune(
        self,
        max_bytes: int | None = None,
        older_than: float | None = None,
        keep: set[str] = frozenset(),
        unusable: bool = True,
    ) -> list[dict]:
        """Remove (with ``unusable``) entries of other formats, old pickles and leftovers of writes
        killed over an hour ago; entries not used for ``older_than`` seconds; then the least
        recently used until at most ``max_bytes`` remain. Returns what was removed."""
        entries = self.entries()
        now = time.time()
        removed = []
        for e in entries:
            if e["name"] in keep:
                continue
            tmp = e["name"].startswith(".tmp-")
            if (tmp and now - e["used"] > 3600) or (unusable and not e["ok"] and not tmp):
                removed.append(e)
            elif e["ok"] and older_than is not None and now - e["used"] > older_than:
                removed.append(e)
        live = sorted((e for e in entries if e not in removed and e["ok"]), key=lambda e: e["used"])
        total = sum(e["bytes"] for e in live)
        if max_bytes is not None:
            for e in live:
                if total <= max_bytes:
                    break
                if e["name"] in keep:
                    continue
                removed.append(e)
                total -= e["bytes"]
        for e in removed:
            if e["path"].is_dir():
                shutil.rmtree(e["path"], ignore_errors=True)
            else:
                e["path"].unlink(missing_ok=True)
        return removed


def _tree_size(p: Path) -> int:
    if p.is_file():
        return p.stat().st_size
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())


MISSING = object()
#: the pickles of vfxmodal before the data-only format
_LEGACY = re.compile(r"[a-z_0-9]+-[0-9a-f]{24}\.pkl")
