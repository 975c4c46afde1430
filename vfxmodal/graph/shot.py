"""Shot files: YAML that wires nodes into a graph.

::

    vfxmodal: 1                 # schema version
    shot: demo
    frames: 1001-1120           # fileseq syntax: 1001-1100, 1001-1100x2, 1001,1005,1010-1020
    fps: 24                     # playback rate of the render
    nodes:
      poke:
        op: force_track
        params: {kind: impulse, point: [400, 135], direction: [0, 1], strength: 5, at: 1010}
      sim:
        op: simulate
        inputs: {modes: modes, forces: [poke]}

``${VAR}`` in any string is replaced from the given variables, then the environment;
``--set node.param=value`` overrides a parameter (the value is read as YAML). Relative paths are
resolved against the shot file's folder. Every problem (unknown op or parameter, wrong type,
missing or cyclic inputs, bad frame range) is collected and reported at once, each naming the node,
the parameter and the YAML line, before any work starts.
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path
from typing import Any

import fileseq
import numpy as np
import yaml

from vfxmodal.errors import ParameterError, VfxmodalError
from vfxmodal.graph import ENABLED, REQUIRED, Graph, GraphError, NodeInstance, NodeType, Shot, load_op, validate
from vfxmodal.graph.cache import default_cache_dir

log = logging.getLogger("vfxmodal")

SCHEMA = 1
#: most values a shot file may expand to (YAML aliases can make a small file huge)
MAX_VALUES = 100_000
#: most frames in a shot (over an hour at 24 fps)
MAX_FRAMES = 100_000
#: largest shot file read, bytes
MAX_BYTES = 4 * 2**20
_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


class ShotError(VfxmodalError):
    """A shot file with problems; ``problems`` lists them, one line each."""

    def __init__(self, path: str, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("\n".join(problems) if problems else f"{path}: invalid shot file")


#: a staggered range of fileseq's syntax, ``a-b:n`` (every frame of a..b, in n passes)
_STAGGERED = re.compile(r"(-?\d+)-(-?\d+):-?\d+")


def parse_frames(text: Any) -> list[int]:
    """Frames from ``1001-1100``, ``1001-1100x2`` or ``1001,1005,1010-1020`` (fileseq syntax)."""
    spec = str(text).replace(" ", "")
    # fileseq keeps plain and stepped ranges as ranges, but lists every frame of a staggered one as
    # it parses it (0.7 s and 74 MB for "329000-0:5000", only to be refused below): count those first
    staggered = sum(
        abs(int(m.group(2)) - int(m.group(1))) + 1
        for m in (_STAGGERED.fullmatch(part) for part in spec.split(","))
        if m
    )
    if staggered > MAX_FRAMES:
        raise ParameterError(
            f"the staggered ranges (a-b:n) of {text!r} hold {staggered} frames; a shot has at most {MAX_FRAMES} "
            "(split it into shots)"
        )
    try:
        fs = fileseq.FrameSet(spec)
        count = len(fs)
    except Exception:  # fileseq's parse and size errors
        fs, count = None, 0
    if not count or isinstance(text, bool):
        raise ParameterError(f"expected a frame range like 1001-1100, got {text!r}")
    if count > MAX_FRAMES:
        raise ParameterError(f"{count} frames; a shot has at most {MAX_FRAMES} (split it into shots)")
    return list(fs)


class _Loader:
    """YAML → Python values, keeping the line of every mapping key and scalar."""

    def __init__(self, name: str, variables: dict[str, str], problems: list[str]) -> None:
        self.name, self.variables, self.problems = name, variables, problems
        self.lines: dict[tuple, int] = {}
        self.count = 0

    def build(self, node: yaml.Node, path: tuple = ()) -> Any:
        self.count += 1
        if self.count > MAX_VALUES or len(path) > 64:
            raise ShotError(
                self.name,
                [
                    f"{self.name}: more than {MAX_VALUES} values or nesting deeper than 64 (YAML aliases expand "
                    f"to too much); refused (line {node.start_mark.line + 1})"
                ],
            )
        self.lines.setdefault(path, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            out = {}
            for k, v in node.value:
                if not isinstance(k, yaml.ScalarNode):
                    self.problems.append(
                        f"a mapping key must be a plain name ({self.name} line {k.start_mark.line + 1})"
                    )
                    continue
                key = k.value
                if key == "<<":
                    self.problems.append(
                        f"YAML merge keys (<<) are not supported ({self.name} line {k.start_mark.line + 1})"
                    )
                    continue
                if key in out:
                    where = ".".join(str(p) for p in path + (key,))
                    self.problems.append(
                        f"{where}: given twice (lines {self.lines[path + (key,)]} and {k.start_mark.line + 1}); "
                        f"each key may appear once ({self.name} line {k.start_mark.line + 1})"
                    )
                    continue
                self.lines[path + (key,)] = k.start_mark.line + 1
                out[key] = self.build(v, path + (key,))
            return out
        if isinstance(node, yaml.SequenceNode):
            return [self.build(v, path + (i,)) for i, v in enumerate(node.value)]
        try:
            value = yaml.constructor.SafeConstructor().construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            self.problems.append(f"{getattr(exc, 'problem', exc)} ({self.name} line {node.start_mark.line + 1})")
            return None
        if isinstance(value, str):
            value = self.substitute(value, node.start_mark.line + 1)
        return value

    def substitute(self, text: str, line: int) -> str:
        def repl(m: re.Match) -> str:
            var = m.group(1)
            if var in self.variables:
                return str(self.variables[var])
            if var in os.environ:
                return os.environ[var]
            self.problems.append(f"${{{var}}} is not set (give it in the environment) ({self.name} line {line})")
            return m.group(0)

        return _VAR.sub(repl, text)


def load_shot(
    path: str | os.PathLike,
    variables: dict[str, str] | None = None,
    sets: list[str] | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> Graph:
    """Read, validate and build the graph of a shot file; raises ShotError listing every problem."""
    path = Path(path)
    name = path.name
    if not path.exists():
        raise ShotError(str(path), [f"{path}: no such shot file"])
    problems: list[str] = []
    if path.is_dir():
        raise ShotError(str(path), [f"{path}: is a folder, expected a shot file (YAML)"])
    try:
        if path.stat().st_size > MAX_BYTES:
            raise ShotError(str(path), [f"{path}: {path.stat().st_size} bytes; a shot file is at most {MAX_BYTES}"])
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ShotError(str(path), [f"{path}: cannot read this shot file ({exc})"]) from None
    try:
        tree = yaml.compose(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" ({name} line {mark.line + 1})" if mark else ""
        raise ShotError(str(path), [f"{path}: not valid YAML: {getattr(exc, 'problem', exc)}{where}"]) from None
    if tree is None or not isinstance(tree, yaml.MappingNode):
        raise ShotError(str(path), [f"{path}: expected a mapping with vfxmodal, shot, frames, fps and nodes"])
    loader = _Loader(name, dict(variables or {}), problems)
    doc = loader.build(tree)
    return _build(doc, path, path.resolve().parent, loader, problems, sets, cache_dir)


def build_shot(doc: dict, *, folder: str | os.PathLike, cache_dir: str | os.PathLike | None = None) -> Graph:
    """Validate and build the graph of a shot given as data (what a shot file holds, as a dict):
    how an application makes a shot of its own without writing a file. Relative paths are read
    against ``folder``; errors name the shot by its ``shot`` name. Raises ShotError listing every
    problem."""
    name = str(doc.get("shot") or "shot")
    problems: list[str] = []
    loader = _Loader(name, {}, problems)
    return _build(dict(doc), None, Path(folder).resolve(), loader, problems, None, cache_dir)


def _build(doc: dict, path: Path | None, folder: Path, loader, problems: list[str], sets, cache_dir) -> Graph:
    name = path.name if path else loader.name
    where_named = str(path) if path else name
    lines = loader.lines

    def at(*keys: Any) -> str:
        for n in range(len(keys), -1, -1):
            if keys[:n] in lines:
                return f"({name} line {lines[keys[:n]]})"
        return f"({name})"

    for key in set(doc) - {"vfxmodal", "shot", "frames", "fps", "nodes", "coordinates"}:
        problems.append(
            f"unknown top-level key {key!r}; expected vfxmodal, shot, frames, fps, nodes, coordinates {at(key)}"
        )
    coordinates = doc.get("coordinates", "image")
    if coordinates not in COORDINATES:
        problems.append(f"coordinates: expected image or nuke, got {coordinates!r} {at('coordinates')}")
    if doc.get("vfxmodal") != SCHEMA:
        problems.append(f"vfxmodal: expected schema version {SCHEMA}, got {doc.get('vfxmodal')!r} {at('vfxmodal')}")
    shot_name = doc.get("shot")
    if not isinstance(shot_name, str) or not shot_name:
        problems.append(f"shot: expected a shot name, got {shot_name!r} {at('shot')}")
    frames: list[int] = []
    try:
        frames = parse_frames(doc.get("frames"))
    except ParameterError as exc:
        problems.append(f"frames: {exc} {at('frames')}")
    fps = doc.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps < 1e6:
        problems.append(f"fps: expected a positive frame rate, got {fps!r} {at('fps')}")
        fps = 24.0
    specs = doc.get("nodes")
    if not isinstance(specs, dict) or not specs:
        problems.append(f"nodes: expected a mapping of node names to nodes {at('nodes')}")
        specs = {}

    # --set overrides
    for item in sets or []:
        m = re.fullmatch(r"([A-Za-z0-9_]+)\.([A-Za-z0-9_]+)=(.*)", item)
        if not m:
            problems.append(f"--set {item!r}: expected node.param=value")
            continue
        node_name, param, raw = m.groups()
        if node_name not in specs or not isinstance(specs[node_name], dict):
            problems.append(f"--set {item!r}: no node {node_name!r} in {name}")
            continue
        try:
            value = yaml.safe_load(raw) if raw.strip() else ""
        except yaml.YAMLError:
            value = raw
        target = specs[node_name] if param == "enabled" else specs[node_name].setdefault("params", {})
        target[param] = loader.substitute(value, 0) if isinstance(value, str) else value

    shot = Shot(shot_name or "", frames, float(fps), folder, path.resolve() if path else None)
    instances: dict[str, NodeInstance] = {}
    for node_name, spec in specs.items():
        inst = _build_node(node_name, spec, shot, at, problems)
        if inst is not None:
            instances[node_name] = inst
    _check_inputs(instances, specs, at, problems)
    if not problems:
        _check_cycles(instances, at, problems)
    if problems:
        raise ShotError(where_named, problems)
    graph = Graph(shot, instances, Path(cache_dir) if cache_dir else default_cache_dir())
    if coordinates == "nuke":
        _from_nuke(graph, at, problems)
        if problems:
            raise ShotError(where_named, problems)
    for node_name, param, message in validate(graph):
        if param is None:
            problems.append(f"{node_name}: {message} {at('nodes', node_name)}")
        else:
            problems.append(f"{node_name}.{param}: {message} {at('nodes', node_name, 'params', param)}")
    if problems:
        raise ShotError(where_named, problems)
    for node_name, param, message in graph.warnings:
        where = at("nodes", node_name, "params", param) if param else at("nodes", node_name)
        log.warning("warning: %s%s: %s %s", node_name, f".{param}" if param else "", message, where)
    return graph


#: conventions of the positions and directions a shot file gives
COORDINATES = ("image", "nuke")


def _from_nuke(graph: Graph, at, problems: list[str]) -> None:
    """Positions and directions of a ``coordinates: nuke`` shot into image coordinates, in place.

    Nuke's viewer reads positions from the bottom-left corner, y up, with pixel centres at .5; the
    graph works top-left, y down, integer centres: (X, Y) → (X − 0.5, H − Y − 0.5), (dx, dy) → (dx, −dy),
    H the height of the shot's plate (its first read node).
    """
    from vfxmodal.math.curves import Curve, Key

    reads = [n for n, node in graph.nodes.items() if node.type.op == "read"]
    size = graph.facts(reads[0]).size if reads else None
    if size is None:
        problems.append(
            f"coordinates: nuke needs the plate's height: the shot has no readable read node {at('coordinates')}"
        )
        return
    height = size[1]

    def point(v):
        return [float(v[0]) - 0.5, height - float(v[1]) - 0.5]

    def direction(v):
        return [float(v[0]), -float(v[1])]

    for node in graph.nodes.values():
        for key, decl in node.type.params.items():
            value = node.params.get(key)
            if not decl.space or value is None:
                continue
            conv = point if decl.space == "point" else direction
            if isinstance(value, Curve):
                keys = [
                    Key(
                        k.frame,
                        np.asarray(conv(k.value), float),
                        k.interp,
                        None if k.slope is None else np.asarray(direction(k.slope), float),
                    )
                    for k in value.keys
                ]
                node.params[key] = Curve(keys, value.extrapolate)
            elif decl.type == "points":
                node.params[key] = [conv(p) for p in value]
            else:
                node.params[key] = conv(value)


def _build_node(name: str, spec: Any, shot: Shot, at, problems: list[str]) -> NodeInstance | None:
    if not isinstance(spec, dict) or "op" not in spec:
        problems.append(f"{name}: expected a mapping with an 'op' {at('nodes', name)}")
        return None
    for key in set(spec) - {"op", "inputs", "params", "enabled"}:
        problems.append(f"{name}: unknown key {key!r}; expected op, inputs, params, enabled {at('nodes', name, key)}")
    try:
        ntype = load_op(str(spec["op"]))
    except GraphError as exc:
        problems.append(f"{name}: {exc} {at('nodes', name, 'op')}")
        return None
    raw = spec.get("params") or {}
    if not isinstance(raw, dict):
        problems.append(f"{name}.params: expected a mapping {at('nodes', name, 'params')}")
        return None
    params, bad = coerce_params(ntype, raw, shot.folder)
    for key, message in bad:
        where = at("nodes", name, "params", key) if key in raw else at("nodes", name)
        problems.append(f"{name}.{key}: {message} {where}")
    enabled = spec.get("enabled", True)
    try:
        enabled = ENABLED.coerce(enabled)
    except ParameterError as exc:
        problems.append(f"{name}.enabled: {exc} {at('nodes', name, 'enabled')}")
        enabled = True
    ups = spec.get("inputs") or {}
    inputs: dict[str, list[str]] = {}
    if not isinstance(ups, dict):
        problems.append(f"{name}.inputs: expected a mapping of input names to node names {at('nodes', name, 'inputs')}")
        return None
    for key, value in ups.items():
        inputs[key] = value if isinstance(value, list) else [value]
    return NodeInstance(name, ntype, params, inputs, enabled)


def coerce_params(ntype: NodeType, raw: dict, folder: Path) -> tuple[dict[str, Any], list[tuple[str, str]]]:
    """A node's parameters from shot-file values: checked, converted, paths resolved against
    ``folder``, defaults filled in. Returns them and the problems as (parameter, message)."""
    params: dict[str, Any] = {}
    problems: list[tuple[str, str]] = []
    for old, new in ntype.renamed.items():  # the upgrade path of shots written before a rename
        if old in raw:
            if new in raw:
                problems.append((old, f"renamed {new}; give {new} only"))
                continue
            log.warning("%s: the parameter %s is now called %s (the old name still works)", ntype.op, old, new)
            raw = {new if k == old else k: v for k, v in raw.items()}
    for key, value in raw.items():
        if key not in ntype.params:
            known = f"expected one of {', '.join(ntype.params)}" if ntype.params else f"{ntype.op} has none"
            problems.append((key, f"unknown parameter of {ntype.op}; {known}"))
            continue
        decl = ntype.params[key]
        try:
            v = decl.coerce(value)
        except ParameterError as exc:
            problems.append((key, str(exc)))
            continue
        if decl.type == "path" and isinstance(v, str) and not os.path.isabs(v):
            v = str(Path(folder) / v)
        params[key] = v
    for key, decl in ntype.params.items():
        if key not in params and not any(k == key for k, _ in problems):
            if decl.default is REQUIRED:
                problems.append((key, f"required parameter of {ntype.op} is missing"))
            else:
                params[key] = decl.default
    return params, problems


def _check_inputs(instances: dict[str, NodeInstance], specs: dict, at, problems: list[str]) -> None:
    for name, inst in instances.items():
        decl = inst.type.inputs
        for key, ups in inst.inputs.items():
            where = at("nodes", name, "inputs", key)
            if key not in decl:
                expected = ", ".join(decl) or "none"
                problems.append(
                    f"{name}.inputs.{key}: {inst.type.op} has no input {key!r} (inputs: {expected}) {where}"
                )
                continue
            if len(ups) > 1 and not decl[key].many:
                problems.append(f"{name}.inputs.{key}: takes one node, got {len(ups)} {where}")
            for up in ups:
                if not isinstance(up, str) or up not in specs:
                    problems.append(f"{name}.inputs.{key}: no node named {up!r} in the shot {where}")
                elif up in instances and instances[up].type.output != decl[key].kind:
                    problems.append(
                        f"{name}.inputs.{key}: expects {decl[key].kind}, but {up} ({instances[up].type.op}) "
                        f"gives {instances[up].type.output} {where}"
                    )
        unknown = set(inst.inputs) - set(decl)
        for key, d in decl.items():
            if not d.optional and not inst.inputs.get(key) and not unknown:  # a misspelt input says it all
                problems.append(f"{name}.inputs.{key}: required input ({d.kind}) is not connected {at('nodes', name)}")
        if not inst.enabled and (not decl or not inst.inputs.get(next(iter(decl)))):
            problems.append(
                f"{name}.enabled: a disabled node passes its first input through, but it has none {at('nodes', name)}"
            )


def _check_cycles(instances: dict[str, NodeInstance], at, problems: list[str]) -> None:
    state: dict[str, int] = {}

    def visit(n: str, trail: list[str]) -> bool:
        if state.get(n) == 1:
            cycle = trail[trail.index(n) :] + [n]
            problems.append(f"{n}: inputs form a cycle: {' -> '.join(cycle)} {at('nodes', n)}")
            return True
        if state.get(n) == 2:
            return False
        state[n] = 1
        for ups in instances[n].inputs.values():
            for u in ups:
                if u in instances and visit(u, trail + [n]):
                    return True
        state[n] = 2
        return False

    for n in instances:
        if visit(n, []):
            return
