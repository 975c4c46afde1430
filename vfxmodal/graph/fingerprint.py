"""Fingerprints of what a node reads besides its parameters: the files it names and its own code.

A node's hash (:meth:`vfxmodal.graph.engine.Graph.hash`) includes both, so editing a plate, re-rendering
a sequence or fixing a bug in the flow all invalidate exactly the cached values they affect.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import json
import os
import sys
from functools import cache
from pathlib import Path

from vfxmodal import __version__
from vfxmodal.io.sequence import files_on_disk


def file_fingerprint(path: str | None) -> str | None:
    """Names, sizes and modification times of the file(s) ``path`` names: one file, or every file of
    a sequence it names (``plate.####.png``, ``plate.%04d.png``, or one file of the sequence)."""
    if not isinstance(path, str):
        return None
    seq = files_on_disk(path)
    files = list(seq) if seq is not None else [path]
    stats = []
    for f in files:
        try:
            st = os.stat(f)
            stats.append([os.path.basename(f), st.st_size, st.st_mtime_ns])
        except OSError:
            stats.append([os.path.basename(f), None])
    return hashlib.sha256(json.dumps(stats).encode()).hexdigest()


@cache
def code_fingerprint(module_name: str, path: str | None = None) -> str:
    """The package version and the source of ``module_name`` (its file ``path`` when it is a plugin
    loaded from a file) and of every vfxmodal module it imports, directly or through others (read
    from the import statements, including those inside functions).

    Computed once per process (:func:`clear` forgets it, e.g. after editing a plugin in a session)."""
    files = sorted(_closure(module_name, path))
    h = hashlib.sha256(__version__.encode())
    for f in files:
        h.update(f.encode())
        h.update(Path(f).read_bytes())
    return h.hexdigest()


def clear() -> None:
    """Forget the fingerprints computed so far."""
    code_fingerprint.cache_clear()
    _closure.cache_clear()
    _imports.cache_clear()


@cache
def _closure(module_name: str, path: str | None = None) -> frozenset[str]:
    seen: set[str] = set()
    todo: list[tuple[str, str | None]] = [(module_name, path)]
    files: set[str] = set()
    while todo:
        name, origin = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        origin = origin or _origin(name)
        if origin is None:
            continue
        files.add(origin)
        package = name if origin.endswith("__init__.py") else name.rpartition(".")[0]
        for dep in _imports(origin, package):
            if dep == "vfxmodal" or dep.startswith("vfxmodal."):
                todo.append((dep, None))
    return frozenset(files)


def _origin(name: str) -> str | None:
    module = sys.modules.get(name)
    origin = getattr(module, "__file__", None)
    if origin is None:
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            return None
        origin = spec.origin if spec else None
    return origin if origin and origin.endswith(".py") else None


@cache
def _imports(path: str, package: str) -> frozenset[str]:
    tree = ast.parse(Path(path).read_text(), path)
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)  # `from . import x` may name a module
    return frozenset(out)
