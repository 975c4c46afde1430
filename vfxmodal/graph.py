"""The node graph: node declarations as data, discovery, pull-based evaluation and caching.

A node type is a class in a file of a node folder (the built-in ``nodes/`` shipped as
``vfxmodal.nodes``, then each folder on ``VFXMODAL_NODE_PATH``); the file's name is the op and the
module's ``NODE`` is the class. Files are imported only when their op is used (or listed).

A node declares named :class:`Input`\\ s (by kind), typed :class:`Param`\\ s (default, units, doc,
keyframeable or not) and one output kind. ``compute(ctx)`` is a pure function of its parameters and
inputs at the context's frame. The engine evaluates on demand (pull), once per hash: the hash is
derived from the node type and version, its parameters (and the files they name), the hashes of its
inputs and the frame where it reads them. Nodes marked ``persist`` (the analysis) are also cached on
disk, so changing a force and rendering again does not redo the flow. Every node has ``enabled``;
a disabled node passes its first input through.
"""

from __future__ import annotations

import glob
import hashlib
import importlib
import importlib.util
import json
import logging
import os
import pickle
import tempfile
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .curves import Curve
from .errors import ParameterError, VfxmodalError

log = logging.getLogger("vfxmodal")

REQUIRED = object()
PARAM_TYPES = ("float", "int", "bool", "str", "path", "choice", "vec2", "points", "floats", "frames")


class GraphError(VfxmodalError):
    """A node could not be found, imported or evaluated; the message names the node and frame."""


@dataclass(frozen=True)
class Param:
    """A typed node parameter.

    ``type`` is one of float, int, bool, str, path (resolved against the shot file), choice (one of
    ``choices``), vec2 ([x, y]), points (a list of [x, y]), floats (a number, or a list of numbers:
    one per mode) and frames
    (a frame number or list of frame numbers). ``keyframe`` params also accept a curve.
    """

    type: str
    default: Any = REQUIRED
    doc: str = ""
    units: str = ""
    keyframe: bool = False
    choices: tuple = ()
    #: a path the node writes (not fingerprinted: its contents are the node's result, not its input)
    writes: bool = False

    def coerce(self, value: Any) -> Any:
        """Check and convert a shot-file value; raises ParameterError with what was expected."""
        if value is None and self.default is None:
            return None
        if self.keyframe and isinstance(value, dict):
            curve = Curve.parse(value)
            want = 2 if self.type == "vec2" else 0
            size = curve.keys[0].value.size if curve.keys[0].value.ndim else 0
            if size != want:
                raise ParameterError(f"expected keys with {'[x, y] values' if want else 'numbers'}")
            return curve
        t = self.type
        if t in ("float", "int"):
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
                raise ParameterError(f"expected {'an integer' if t == 'int' else 'a number'}, got {value!r}")
            if t == "int" and float(value) != int(value):
                raise ParameterError(f"expected an integer, got {value!r}")
            return int(value) if t == "int" else float(value)
        if t == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f"expected true or false, got {value!r}")
            return value
        if t in ("str", "path"):
            if not isinstance(value, str) or not value:
                raise ParameterError(f"expected a {'path' if t == 'path' else 'string'}, got {value!r}")
            return value
        if t == "choice":
            if value not in self.choices:
                raise ParameterError(f"expected one of {', '.join(map(str, self.choices))}, got {value!r}")
            return value
        if t == "vec2":
            if not (isinstance(value, list | tuple) and len(value) == 2 and all(_is_num(v) for v in value)):
                raise ParameterError(f"expected [x, y], got {value!r}")
            return [float(v) for v in value]
        if t == "points":
            ok = (
                isinstance(value, list)
                and value
                and all(isinstance(p, list | tuple) and len(p) == 2 and all(_is_num(v) for v in p) for p in value)
            )
            if not ok:
                raise ParameterError(f"expected a list of [x, y] points, got {value!r}")
            return [[float(v) for v in p] for p in value]
        if t == "floats":
            if _is_num(value):
                return float(value)
            if isinstance(value, list) and value and all(_is_num(v) for v in value):
                return [float(v) for v in value]
            raise ParameterError(f"expected a number or a list of numbers, got {value!r}")
        if t == "frames":
            vals = value if isinstance(value, list) else [value]
            if not vals or not all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
                raise ParameterError(f"expected a frame number or a list of them, got {value!r}")
            return list(vals)
        raise ParameterError(f"unknown parameter type {t!r}")


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and bool(np.isfinite(v))


@dataclass(frozen=True)
class Input:
    """A named input: the kind of value it takes (``image``, ``modes``, ``state``, ...)."""

    kind: str
    doc: str = ""
    optional: bool = False
    many: bool = False


class NodeType:
    """Base of every node type. Subclasses set the class attributes and implement ``compute``."""

    op: str = ""
    version: int = 1
    doc: str = ""
    inputs: dict[str, Input] = {}
    params: dict[str, Param] = {}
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

    def compute(self, ctx: Context) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def is_output(self) -> bool:
        """Whether rendering a shot evaluates this node at every frame (writers)."""
        return False

    def output_path(self, params: dict, frame: int) -> str | None:
        """The file a writer makes at ``frame`` (lets a render skip frames already written)."""
        return None


ENABLED = Param("bool", True, "when false the node passes its first input through")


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
            spec.loader.exec_module(module)
        node = module.NODE()
    except Exception as exc:
        raise GraphError(f"the node plugin {path} for op {op!r} failed to load: {type(exc).__name__}: {exc}") from exc
    if not isinstance(node, NodeType) or node.op != op:
        raise GraphError(f"{path}: NODE must be a NodeType subclass with op = {op!r}")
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

    def input_hash(self, name: str) -> str:
        """Hash of the (first) node connected to an input, at the context frame."""
        return self.graph.hash(self.node.inputs[name][0], self.frame)

    def memo(self, key: tuple, make):
        """Something derived from hashed inputs (put their hashes in ``key``), made once per graph."""
        return self.graph.memo(key, make)


class Graph:
    """A validated graph of node instances, evaluated per frame with caching.

    Parameters
    ----------
    shot : Shot
    nodes : dict of NodeInstance
    cache_dir : Path
        Folder of the on-disk cache for ``persist`` nodes.
    """

    def __init__(self, shot: Shot, nodes: dict[str, NodeInstance], cache_dir: Path) -> None:
        self.shot, self.nodes, self.cache_dir = shot, nodes, Path(cache_dir)
        self._hashes: dict[tuple[str, int | None], str] = {}
        self._shot_values: dict[str, Any] = {}
        self._frame_values: OrderedDict[str, Any] = OrderedDict()
        self.stats = {"computed": [], "disk_hits": [], "memory_hits": 0}
        self._memo: dict = {}
        self._per_frame: dict[str, bool] = {}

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
        """Hash of a node's output at a frame: type, version, params, files, inputs, frame read."""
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
                "params": {k: _jsonable(v) for k, v in sorted(node.params.items())},
                "files": {
                    k: _fingerprint(v)
                    for k, v in sorted(node.params.items())
                    if node.type.params[k].type == "path" and not node.type.params[k].writes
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

    # evaluation
    def evaluate(self, name: str, frame: int) -> Any:
        """The output of node ``name`` at shot frame ``frame`` (computed once per hash)."""
        node = self.nodes[name]
        h = self.hash(name, frame)
        store = self._frame_values if self.depends_on_frame(name) else self._shot_values
        if h in store:
            self.stats["memory_hits"] += 1
            return store[h]
        if not node.enabled:
            first = next(iter(node.type.inputs))
            value = self.evaluate(node.inputs[first][0], frame)
        else:
            value = self._disk_get(node, h) if node.type.persist else _MISSING
            if value is _MISSING:
                try:
                    value = node.type.compute(Context(self, node, frame))
                except GraphError:
                    raise
                except VfxmodalError as exc:
                    where = f"frame {frame}: " if self.depends_on_frame(name) else ""
                    raise GraphError(f"{name} ({node.type.op}): {where}{exc}") from None
                self.stats["computed"].append(name)
                if node.type.persist:
                    self._disk_put(node, h, value)
        store[h] = value
        if store is self._frame_values:
            while len(self._frame_values) > 16:
                self._frame_values.popitem(last=False)
        return value

    def _disk_path(self, node: NodeInstance, h: str) -> Path:
        return self.cache_dir / f"{node.type.op}-{h[:24]}.pkl"

    def _disk_get(self, node: NodeInstance, h: str) -> Any:
        path = self._disk_path(node, h)
        if not path.exists():
            return _MISSING
        try:
            with open(path, "rb") as f:
                value = pickle.load(f)
        except Exception as exc:  # a damaged cache entry is recomputed, not fatal
            log.warning("cache entry %s is unreadable (%s); recomputing", path, exc)
            return _MISSING
        log.info("cache hit: %s (%s %s)", node.name, node.type.op, h[:12])
        self.stats["disk_hits"].append(node.name)
        return value

    def _disk_put(self, node: NodeInstance, h: str, value: Any) -> None:
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", dir=self.cache_dir)
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, self._disk_path(node, h))
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def cached(self, name: str) -> bool:
        """Whether a persist node's result for this shot is already in the disk cache."""
        node = self.nodes[name]
        return node.type.persist and self._disk_path(node, self.hash(name, self.shot.frames[0])).exists()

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
        """Nodes the render reads whose value is the same at every frame (analysis, simulation)."""
        return [n for n in self.upstream(self.outputs()) if not self.depends_on_frame(n)]

    def outputs(self) -> list[str]:
        """The nodes a render evaluates at every frame (enabled writers)."""
        return [n for n, node in self.nodes.items() if node.type.is_output() and node.enabled]


_MISSING = object()


def _jsonable(v: Any) -> Any:
    if isinstance(v, Curve):
        return v.to_json()
    return v


def _fingerprint(path: Any) -> Any:
    """Size and modification time of the file(s) a path parameter names, so edits invalidate caches."""
    if not isinstance(path, str):
        return None
    pattern = path.replace("%04d", "####")
    files = sorted(glob.glob(pattern.replace("#", "[0-9]"))) if "#" in pattern else [path]
    stats = []
    for f in files:
        try:
            st = os.stat(f)
            stats.append([os.path.basename(f), st.st_size, st.st_mtime_ns])
        except OSError:
            stats.append([os.path.basename(f), None])
    return hashlib.sha256(json.dumps(stats).encode()).hexdigest()
