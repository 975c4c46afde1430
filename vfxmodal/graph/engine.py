"""The node graph: node declarations as data, discovery, validation, pull-based evaluation and caching.

A node type is a class in a file of a node folder (the built-in ``nodes/`` shipped as
``vfxmodal.nodes``, then each folder on ``VFXMODAL_NODE_PATH``); the file's name is the op and the
module's ``NODE`` is the class. Files are imported only when their op is used (or listed).

A node declares named :class:`Input`\\ s (by kind, :mod:`vfxmodal.graph.kinds`), typed :class:`Param`\\ s
(default, units, doc, constraints, keyframeable or not) and one output kind. ``check(chk)`` reports
what is wrong with its parameters before anything is computed (:func:`validate`); ``compute(ctx)``
is a pure function of its parameters and inputs at the context's frame. The engine evaluates on
demand (pull), once per hash: the hash is derived from the node type, its version and its code
(:func:`vfxmodal.graph.fingerprint.code_fingerprint`), its parameters (and the files they name), the
hashes of its inputs and the frame where it reads them. Values are kept in memory (least recently
used, bounded by bytes) and, for nodes marked ``persist`` (the analysis), on disk as data
(:mod:`vfxmodal.graph.cache`), so changing a force and rendering again does not redo the flow. Every
output is checked against its declared kind; any exception inside a node comes out as a
:class:`NodeError` naming the shot, the node and the frame. Every node has ``enabled``; a disabled
node passes its first input through.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import json
import logging
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vfxmodal.errors import VfxmodalError
from vfxmodal.graph import kinds
from vfxmodal.graph.cache import MISSING, DiskCache, MemoryCache
from vfxmodal.graph.fingerprint import code_fingerprint, file_fingerprint
from vfxmodal.graph.params import PARAM_TYPES, Input, Param
from vfxmodal.math.curves import Curve
from vfxmodal.values import Facts

log = logging.getLogger("vfxmodal")

#: the memory for per-frame values (images of the frames being rendered), bytes
FRAME_MEMORY_BYTES = 256 * 2**20


def _reads_path(decl) -> bool:
    """Whether a parameter names a file the node reads (its contents are part of the hash)."""
    return decl.type == "path" and not decl.writes


class GraphError(VfxmodalError):
    """A node could not be found, imported or evaluated; the message names the node and frame."""


class NodeError(GraphError):
    """An exception inside a node's compute, with the shot, node and frame it happened at.

    ``internal`` is true when the cause was not a :class:`VfxmodalError` (a bug, not a user mistake);
    the original exception is the ``__cause__`` (shown with ``--debug``).
    """

    def __init__(self, message: str, frame: int | None = None, internal: bool = False) -> None:
        super().__init__(message)
        self.frame, self.internal = frame, internal


class NodeType:
    """Base of every node type. Subclasses set the class attributes and implement ``compute``."""

    op: str = ""
    version: int = 1
    doc: str = ""
    inputs: dict[str, Input] = {}
    params: dict[str, Param] = {}
    #: parameters renamed since schema 1 (old name → new): the old name is still read, with a warning
    renamed: dict[str, str] = {}
    output: str = ""
    #: whether the output depends on the frame (per-frame images) or is one value for the shot
    per_frame: bool = False
    #: cache the result on disk (expensive analysis)
    persist: bool = False
    #: the output depends on the shot's name, fps or frame range (simulation, writers)
    reads_shot: bool = False

    def reads_frame(self, params: dict, frame: int) -> int | None:
        """The frame this node reads at shot frame ``frame`` (None: the same value for every frame)."""
        return frame if self.per_frame else None

    def check(self, chk: Check) -> None:
        """Report problems of this node's parameters with ``chk.problem`` (cheap checks only)."""

    def facts(self, chk: Check) -> Facts:
        """What validation can know of the output without computing it (frame rate, mode count...).

        The default passes on the facts of the first connected input.
        """
        for name in self.inputs:
            if chk.connected(name):
                return chk.facts(name)
        return Facts()

    def compute(self, ctx: Context) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def is_output(self) -> bool:
        """Whether rendering a shot evaluates this node at every frame (writers)."""
        return False

    def output_path(self, params: dict, frame: int) -> str | None:
        """The file a writer makes at ``frame`` (lets a render skip frames already written)."""
        return None


# --- discovery ---------------------------------------------------------------------------------


def node_folders() -> list[Path]:
    """The built-in node folder, then the folders on VFXMODAL_NODE_PATH."""
    spec = importlib.util.find_spec("vfxmodal.nodes")
    folders = [Path(p) for p in (spec.submodule_search_locations or [])] if spec else []
    for entry in os.environ.get("VFXMODAL_NODE_PATH", "").split(os.pathsep):
        if entry:
            folders.append(Path(entry))
    return folders


def available_ops() -> dict[str, Path]:
    """Op name → file, without importing anything (a later folder does not override a built-in)."""
    ops: dict[str, Path] = {}
    for folder in node_folders():
        for f in sorted(folder.glob("*.py")):
            if not f.name.startswith("_"):
                ops.setdefault(f.stem, f)
    return ops


_LOADED: dict[str, NodeType] = {}


def load_op(op: str) -> NodeType:
    """Import the node type for ``op`` (once). Unknown op and broken plugin are different errors."""
    if op in _LOADED:
        return _LOADED[op]
    ops = available_ops()
    if op not in ops:
        raise GraphError(f"unknown op {op!r}; available: {', '.join(sorted(ops))}")
    path = ops[op]
    try:
        if path.parent == node_folders()[0]:  # built-in
            module = importlib.import_module(f"vfxmodal.nodes.{op}")
        else:
            spec = importlib.util.spec_from_file_location(f"vfxmodal_plugin_{op}", path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module  # so its code can be fingerprinted like a built-in's
            spec.loader.exec_module(module)
        node = module.NODE()
    except Exception as exc:
        raise GraphError(f"the node plugin {path} for op {op!r} failed to load: {type(exc).__name__}: {exc}") from exc
    if not isinstance(node, NodeType) or node.op != op:
        raise GraphError(f"{path}: NODE must be a NodeType subclass with op = {op!r}")
    declared = {"output": node.output, **{f"input {k}": i.kind for k, i in node.inputs.items()}}
    for what, kind in declared.items():
        if kind not in kinds.KINDS:
            raise GraphError(
                f"{path}: op {op!r}: {what} has kind {kind!r}, which is not registered "
                f"(known: {', '.join(sorted(kinds.KINDS))}; a plugin registers its own: vfxmodal.graph.kinds.register)"
            )
    for pname, param in node.params.items():
        if param.type not in PARAM_TYPES:
            raise GraphError(f"{path}: op {op!r}: parameter {pname!r} has unknown type {param.type!r}")
    _LOADED[op] = node
    return node


# --- the graph ---------------------------------------------------------------------------------


@dataclass
class Shot:
    """Shot-level context: name, frames to render, playback fps and the shot file's folder."""

    name: str
    frames: list[int]
    fps: float
    folder: Path
    path: Path | None = None

    @property
    def label(self) -> str:
        """How errors name the shot: its file, else its name."""
        return self.path.name if self.path else self.name


@dataclass
class NodeInstance:
    name: str
    type: NodeType
    params: dict[str, Any]
    inputs: dict[str, list[str]]
    enabled: bool = True
    lines: dict[str, int] = field(default_factory=dict)


class Context:
    """What a node's ``compute`` sees: its parameters, its inputs and the frame."""

    def __init__(self, graph: Graph, node: NodeInstance, frame: int) -> None:
        self.graph, self.node, self.frame, self.shot = graph, node, frame, graph.shot
        self.name = node.name

    def param(self, name: str) -> Any:
        """A parameter as declared (a Curve for keyframed values)."""
        return self.node.params[name]

    def value(self, name: str, frame: float | None = None) -> Any:
        """A parameter's value at ``frame`` (default: the context frame), curves evaluated."""
        v = self.node.params[name]
        if isinstance(v, Curve):
            return v(self.frame if frame is None else frame)
        return v

    def curve(self, name: str) -> Curve:
        """A keyframeable parameter as a curve (constants become flat curves)."""
        v = self.node.params[name]
        return v if isinstance(v, Curve) else Curve.constant(v)

    def input(self, name: str, frame: int | None = None) -> Any:
        """The value of an input (a list for ``many`` inputs, None for a missing optional one)."""
        frame = self.frame if frame is None else frame
        ups = self.node.inputs.get(name, [])
        values = [self.graph.evaluate(u, frame) for u in ups]
        if self.node.type.inputs[name].many:
            return values
        return values[0] if values else None

    @property
    def run_chunks(self):
        """Where analysis measures frames (:attr:`Graph.run_chunks`): pass it on to ``compute_mode_bank``."""
        return self.graph.run_chunks

    def input_hash(self, name: str) -> str:
        """Hash of the (first) node connected to an input, at the context frame."""
        return self.graph.hash(self.node.inputs[name][0], self.frame)

    def memo(self, key: tuple, make):
        """Something derived from hashed inputs (put their hashes in ``key``), made once per graph."""
        return self.graph.memo(key, make)


class Check:
    """What a node type's ``check`` and ``facts`` see: its parameters, the shot, its inputs' facts."""

    def __init__(self, graph: Graph, node: NodeInstance, problems: list[tuple[str, str | None, str]]) -> None:
        self.graph, self.node, self.shot, self.params = graph, node, graph.shot, node.params
        self._problems = problems

    def problem(self, param: str | None, message: str) -> None:
        """Report a problem with ``param`` (None: with the node as a whole)."""
        self._problems.append((self.node.name, param, message))

    def warn(self, param: str | None, message: str) -> None:
        """Something legal that is probably not what the user wants (logged, not an error)."""
        item = (self.node.name, param, message)
        if item not in self.graph.warnings:
            self.graph.warnings.append(item)

    def connected(self, name: str) -> bool:
        return bool(self.node.inputs.get(name))

    def own_facts(self) -> Facts:
        """This node's own facts (computed once; their problems are reported once)."""
        return self.graph.facts(self.node.name)

    def facts(self, name: str) -> Facts:
        """Facts of the (first) node on input ``name`` (empty when unknown or not connected)."""
        ups = self.node.inputs.get(name) or []
        return self.graph.facts(ups[0]) if ups else Facts()

    def all_facts(self, name: str) -> list[tuple[str, Facts]]:
        """(node name, facts) of every node on input ``name`` (a list input: several forces)."""
        return [(up, self.graph.facts(up)) for up in self.node.inputs.get(name) or []]


class Graph:
    """A validated graph of node instances, evaluated per frame with caching.

    Parameters
    ----------
    shot : Shot
    nodes : dict of NodeInstance
    cache_dir : Path
        Folder of the on-disk cache for ``persist`` nodes.
    """

    def __init__(self, shot: Shot, nodes: dict[str, NodeInstance], cache_dir: Path | str) -> None:
        self.shot, self.nodes, self.cache_dir = shot, nodes, Path(cache_dir)
        self.disk = DiskCache(self.cache_dir)
        self.memory = MemoryCache()  # shot-level values: the modes, the simulation
        #: per-frame values are used for a frame or two: a small cache lets their memory be reused
        self.frame_memory = MemoryCache(FRAME_MEMORY_BYTES)
        self._hashes: dict[tuple[str, int | None], str] = {}
        self.stats = {"computed": [], "disk_hits": [], "memory_hits": 0}
        self._memo: dict = {}
        self._per_frame: dict[str, bool] = {}
        self._facts: dict[str, Facts] = {}
        self._fact_problems: list[tuple[str, str | None, str]] = []
        #: (node, parameter, message) of what validation found legal but suspicious
        self.warnings: list[tuple[str, str | None, str]] = []
        #: where shot-level analysis measures its frames: a ``run_chunks`` of
        #: :func:`vfxmodal.analysis.compute_mode_bank` (``render --dask-workers/--scheduler``: a Dask
        #: cluster's) or None (this process). Not in any hash: the result is the same bit for bit.
        self.run_chunks = None

    def memo(self, key: tuple, make):
        """A value derived from hashed inputs, made once per graph (e.g. a layout of the mode shapes)."""
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    # hashing
    def _frame_key(self, name: str, frame: int) -> int | None:
        node = self.nodes[name]
        return node.type.reads_frame(node.params, frame)

    def hash(self, name: str, frame: int) -> str:
        """Hash of a node's output at a frame: type, version, code, params, files, inputs, frame read."""
        node = self.nodes[name]
        key = (name, frame if self.depends_on_frame(name) else None)
        if key in self._hashes:
            return self._hashes[key]
        if not node.enabled:
            first = next(iter(node.type.inputs))
            h = self.hash(node.inputs[first][0], frame)
        else:
            record = {
                "op": node.type.op,
                "version": node.type.version,
                "code": code_fingerprint(type(node.type).__module__),
                # a file read is named by its real path: the same plate through a symlink or another
                # folder's relative path is the same analysis
                "params": {
                    k: os.path.realpath(v) if isinstance(v, str) and _reads_path(node.type.params[k]) else _jsonable(v)
                    for k, v in sorted(node.params.items())
                },
                "files": {
                    k: file_fingerprint(v) for k, v in sorted(node.params.items()) if _reads_path(node.type.params[k])
                },
                "inputs": {k: [self.hash(u, frame) for u in ups] for k, ups in sorted(node.inputs.items())},
                "frame": self._frame_key(name, frame),
                "shot": [self.shot.name, self.shot.fps, self.shot.frames[0], self.shot.frames[-1]]
                if node.type.reads_shot
                else None,
            }
            h = hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()
        self._hashes[key] = h
        return h

    def depends_on_frame(self, name: str) -> bool:
        """Whether a node's value changes with the frame (it or something it reads is per frame)."""
        if name not in self._per_frame:
            node = self.nodes[name]
            self._per_frame[name] = node.type.per_frame or any(
                self.depends_on_frame(u) for ups in node.inputs.values() for u in ups
            )
        return self._per_frame[name]

    # validation
    def facts(self, name: str) -> Facts:
        """What validation knows of a node's output (see :meth:`NodeType.facts`); empty when unknown."""
        if name not in self._facts:
            self._facts[name] = Facts()  # a cycle or a failure reads as "unknown"
            node = self.nodes[name]
            if not node.enabled:  # passes its first input through
                ups = node.inputs.get(next(iter(node.type.inputs), ""), [])
                self._facts[name] = self.facts(ups[0]) if ups else Facts()
                return self._facts[name]
            chk = Check(self, node, self._fact_problems)
            try:
                facts = node.type.facts(chk)
            except VfxmodalError as exc:
                chk.problem(None, str(exc))
            else:
                if isinstance(facts, Facts):
                    self._facts[name] = facts
                else:
                    chk.problem(None, f"facts returned {type(facts).__name__}, not vfxmodal.values.Facts")
        return self._facts[name]

    # evaluation
    def evaluate(self, name: str, frame: int) -> Any:
        """The output of node ``name`` at shot frame ``frame`` (computed once per hash)."""
        node = self.nodes[name]
        h = self.hash(name, frame)
        memory = self.frame_memory if self.depends_on_frame(name) else self.memory
        value = memory.get(h, MISSING)
        if value is not MISSING:
            self.stats["memory_hits"] += 1
            return value
        if not node.enabled:
            first = next(iter(node.type.inputs))
            value = self.evaluate(node.inputs[first][0], frame)
        else:
            value = self.disk.get(node.type.op, h, node.type.output) if node.type.persist else MISSING
            if value is not MISSING:
                log.info("cache hit: %s (%s %s)", node.name, node.type.op, h[:12])
                self.stats["disk_hits"].append(node.name)
            else:
                value = self._compute(node, frame)
                self.stats["computed"].append(name)
                if node.type.persist:
                    info = {"node": name, "node_version": node.type.version, "shot": self.shot.label}
                    self.disk.put(node.type.op, h, node.type.output, value, info)
        memory.put(h, value)
        return value

    def _compute(self, node: NodeInstance, frame: int) -> Any:
        where = f"{self.shot.label}: {node.name} ({node.type.op})"
        at = f": frame {frame}" if self.depends_on_frame(node.name) else ""
        try:
            value = node.type.compute(Context(self, node, frame))
        except NodeError:
            raise
        except VfxmodalError as exc:
            raise NodeError(f"{where}{at}: {exc}", frame) from exc
        except MemoryError as exc:
            raise NodeError(f"{where}{at}: out of memory", frame, internal=True) from exc
        except Exception as exc:  # a bug in a node: keep the context, the traceback is for --debug
            raise NodeError(f"{where}{at}: internal error: {type(exc).__name__}: {exc}", frame, internal=True) from exc
        problem = kinds.check(node.type.output, value)
        if problem:
            raise NodeError(f"{where}{at}: {problem}", frame, internal=True)
        return value

    def cached(self, name: str) -> bool:
        """Whether a persist node's result for this shot is already in the disk cache."""
        node = self.nodes[name]
        return node.type.persist and self.disk.has(node.type.op, self.hash(name, self.shot.frames[0]))

    def upstream(self, names: list[str]) -> list[str]:
        """Every node the given nodes read, inputs before the nodes that read them."""
        order: list[str] = []

        def visit(n: str) -> None:
            if n in order:
                return
            for ups in self.nodes[n].inputs.values():
                for u in ups:
                    visit(u)
            order.append(n)

        for n in names:
            visit(n)
        return order

    def shot_level(self) -> list[str]:
        """The values a render needs that are the same at every frame (the selected modes, the
        simulation): shot-level nodes read by per-frame ones. What they read themselves (the flow,
        the mode bank) is pulled only if they are not cached."""
        needed = self.upstream(self.outputs())
        return [
            n
            for n in needed
            if not self.depends_on_frame(n)
            and any(self.depends_on_frame(m) and n in ups for m in needed for ups in self.nodes[m].inputs.values())
        ]

    def outputs(self) -> list[str]:
        """The nodes a render evaluates at every frame (enabled writers)."""
        return [n for n, node in self.nodes.items() if node.type.is_output() and node.enabled]


def validate(graph: Graph) -> list[tuple[str, str | None, str]]:
    """Every problem the node types' checks find, as (node, parameter or None, message).

    Runs each enabled node's :meth:`NodeType.check` (and the ``facts`` it asks of its inputs:
    opening a plate, reading a mode file's header) and the checks of path parameters; computes
    nothing heavy.
    """
    problems: list[tuple[str, str | None, str]] = []
    for name, node in graph.nodes.items():
        for pname, decl in node.type.params.items():
            value = node.params.get(pname)
            if node.enabled and decl.type == "path" and isinstance(value, str):
                problem = _check_path(value, decl.writes)
                if problem:
                    problems.append((name, pname, problem))
                    graph._facts[name] = Facts()  # unknown: its checks, and those reading it, would only repeat this
    for name, node in graph.nodes.items():
        if not node.enabled or any(n == name for n, _, _ in problems):
            continue
        graph.facts(name)
        chk = Check(graph, node, problems)
        try:
            node.type.check(chk)
        except VfxmodalError as exc:
            chk.problem(None, str(exc))
    writers: dict[str, str] = {}
    for name in graph.outputs():
        node = graph.nodes[name]
        try:
            path = os.path.abspath(node.type.output_path(node.params, graph.shot.frames[0]) or "")
        except VfxmodalError:
            continue
        if path in writers:
            problems.append((name, "path", f"{writers[path]} writes the same files"))
        writers[path] = name
    for item in graph._fact_problems:
        if item not in problems:
            problems.append(item)
    return problems


def _check_path(path: str, writes: bool) -> str | None:
    from vfxmodal.io.sequence import files_on_disk, is_pattern

    if writes:
        folder = os.path.dirname(os.path.abspath(path))
        probe = folder
        while probe and not os.path.exists(probe):
            probe = os.path.dirname(probe)
        if probe and not os.path.isdir(probe):
            return f"{path}: cannot write here: {probe} is a file, not a folder"
        if probe and not os.access(probe, os.W_OK):
            return f"{path}: cannot write here: {probe} is not writable"
        return None
    if is_pattern(path):
        return None if files_on_disk(path) is not None else f"{path}: no files on disk match this pattern"
    if os.path.isdir(path):
        return f"{path}: is a folder, expected a file"
    if not os.path.exists(path):
        return f"{path}: no such file"
    if not os.access(path, os.R_OK):
        return f"{path}: not readable"
    return None


def _jsonable(v: Any) -> Any:
    if isinstance(v, Curve):
        return v.to_json()
    return v
