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


#: The package's floors, lowest first (docs/architecture.md). A module imports only from its own
#: floor and those below it (tests/test_floors.py); the values travel on the lowest.
FLOORS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("base", ("vfxmodal.allocator", "vfxmodal.errors", "vfxmodal.progress", "vfxmodal.values")),
    ("math", ("vfxmodal.math",)),
    ("io", ("vfxmodal.io",)),
    ("pipeline", ("vfxmodal.analysis", "vfxmodal.distributed", "vfxmodal.scene_family")),
    ("graph", ("vfxmodal.graph",)),
    ("app", ("vfxmodal.app", "vfxmodal.testing", "vfxmodal.__main__", "vfxmodal")),
    # the node types: the engine loads them by name, nothing imports them; they may use any floor
    ("nodes", ("vfxmodal.nodes",)),
)
#: floors whose code a node's computation runs: a node's fingerprint follows its imports into these
#: (and into other nodes' modules), never into the engine, the applications or the package facade
COMPUTATION_FLOORS = frozenset({"base", "math", "io", "pipeline", "nodes"})


def floor_of(module_name: str) -> str | None:
    """The floor a vfxmodal module is on (the longest matching prefix); None for other modules."""
    best, length = None, -1
    for name, prefixes in FLOORS:
        for p in prefixes:
            if (module_name == p or module_name.startswith(p + ".")) and len(p) > length:
                best, length = name, len(p)
    return best


@cache
def code_fingerprint(module_name: str, path: str | None = None) -> str:
    """The source of ``module_name`` (its file ``path`` when it is a plugin loaded from a file) and of
    every vfxmodal module of the computation floors (:data:`COMPUTATION_FLOORS`) it imports at run
    time, directly or through others (read from the import statements, including those inside
    functions; a name taken from a package's facade counts as the module that defines it).

    Not the engine, the applications or the package version: editing the render, the EXR writer or
    the CLI leaves a cached mode bank valid, and a release invalidates nothing by itself (a node
    that computes differently says so with its ``version``). Computed once per process
    (:func:`clear` forgets it, e.g. after editing a plugin in a session)."""
    files = sorted(_closure(module_name, path))
    h = hashlib.sha256()
    for f in files:
        h.update(f.encode())
        h.update(_read(f))
    return h.hexdigest()


def _read(path: str) -> bytes:
    return Path(path).read_bytes()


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
    first = True
    while todo:
        name, origin = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        origin = origin or _origin(name)
        if origin is None:
            continue
        if not first and floor_of(name) not in COMPUTATION_FLOORS:
            continue
        first = False
        files.add(origin)
        package = name if origin.endswith("__init__.py") else name.rpartition(".")[0]
        for dep in _imports(origin, package):
            if dep == "vfxmodal" or dep.startswith("vfxmodal."):
                todo.append((_defining_module(dep), None))
    return frozenset(files)


def _defining_module(name: str) -> str:
    """``name`` itself when it is a module; else, for ``module.attr``, the module that defines the
    attribute (``vfxmodal.Plate`` → ``vfxmodal.io.plate`` through the package's facade,
    ``vfxmodal.graph.kinds.Image`` → ``vfxmodal.values`` through the registry's re-export); else
    ``name``."""
    if _origin(name) is not None:
        return name
    parent, _, attr = name.rpartition(".")
    if attr.startswith("__") or _origin(parent) is None:
        return name
    try:
        value = getattr(importlib.import_module(parent), attr)
    except (ImportError, AttributeError):
        return name
    owner = getattr(value, "__module__", None)
    return owner if isinstance(owner, str) and owner.startswith("vfxmodal") else name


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


def runtime_imports(tree: ast.Module) -> list[ast.Import | ast.ImportFrom]:
    """The import statements of a module that run: all of them, in functions too, except those under
    ``if TYPE_CHECKING:`` (annotations only)."""
    out: list = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for sub in child.orelse:
                    visit_one(sub)
                continue
            visit_one(child)

    def visit_one(node: ast.AST) -> None:
        if isinstance(node, ast.Import | ast.ImportFrom):
            out.append(node)
        visit(node)

    visit(tree)
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imported_modules(node: ast.Import | ast.ImportFrom, package: str) -> list[str]:
    """The absolute names one import statement reads: ``import a.b`` → a.b; ``from m import x`` →
    m and m.x (x may be a module, or a name m defines)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if node.level:
        base = package.split(".")
        base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
        mod = ".".join(base + ([node.module] if node.module else []))
    else:
        mod = node.module or ""
    return [mod] + [f"{mod}.{a.name}" for a in node.names]


@cache
def _imports(path: str, package: str) -> frozenset[str]:
    tree = ast.parse(Path(path).read_text(), path)
    return frozenset(m for node in runtime_imports(tree) for m in imported_modules(node, package))
