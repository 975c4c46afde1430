"""Unit-testing one node type without a shot file: the harness for built-in and plugin nodes.

::

    from vfxmodal.testing import NodeHarness

    h = NodeHarness("merge", inputs={"a": fg, "b": bg}, params={"mix": 0.5})
    out = h.evaluate(1001)          # the node's output at frame 1001 (an Image)
    h.problems()                    # what `vfxmodal validate` would say about these params

Inputs are given as values of the input's kind (they are fed by stand-in nodes); parameters are
checked and converted exactly as a shot file's are (constraints, defaults, paths resolved against
``folder``), and the node's own checks run before it is evaluated. A plugin node on
``VFXMODAL_NODE_PATH`` is tested the same way, by its op name.
"""

from __future__ import annotations

import hashlib
import json
import os
import uuid
from pathlib import Path
from typing import Any

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Graph, Input, NodeInstance, NodeType, Param, Shot, load_op, validate
from vfxmodal.graph.params import ENABLED
from vfxmodal.values import Facts


class _Given(NodeType):
    """Stands in for an upstream node: outputs the value it was given."""

    op = "_given"
    params = {"token": Param("str", doc="a hash of the value")}

    def __init__(self, kind: str, value: Any, per_frame: bool) -> None:
        self.output, self.value, self.per_frame = kind, value, per_frame

    def facts(self, chk) -> Facts:
        facts = getattr(self.value, "facts", None)
        return facts() if self.output in ("modes", "bank", "clip") and facts else Facts()

    def compute(self, ctx):
        return self.value


def _content_hash(value: Any) -> str:
    """A hash of a value's data (so equal inputs hash equal across harnesses); unique if it is not data."""
    from vfxmodal.graph.cache import NotStorable, encode

    arrays: list = []
    try:
        tree = encode(value, arrays)
    except NotStorable:
        return uuid.uuid4().hex
    h = hashlib.sha256(json.dumps(tree, sort_keys=True).encode())
    for a in arrays:
        h.update(str((a.dtype, a.shape)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


class NodeHarness:
    """One node of type ``op`` wired to given input values, in a shot of its own.

    Parameters
    ----------
    op : str
        The node type (built-in or plugin).
    inputs : dict, optional
        Input name → value (a list of values for a ``many`` input).
    params : dict, optional
        Parameter values as a shot file would give them; unspecified ones take their defaults.
    frames : (int, int)
        The shot's first and last frame.
    fps : float
        The shot's playback rate.
    folder : path, optional
        Where relative paths resolve (default: the working directory).
    cache_dir : path, optional
        The disk cache for ``persist`` nodes (default: a folder the harness makes and leaves empty
        of anything but this node's entries).
    per_frame_inputs : set of str
        Inputs whose values count as changing with the frame (for hashing).
    """

    def __init__(
        self,
        op: str,
        *,
        inputs: dict[str, Any] | None = None,
        params: dict[str, Any] | None = None,
        frames: tuple[int, int] = (1001, 1010),
        fps: float = 24.0,
        folder: str | os.PathLike | None = None,
        cache_dir: str | os.PathLike | None = None,
        per_frame_inputs: set[str] = frozenset(),
        enabled: bool = True,
        name: str = "node",
    ) -> None:
        from vfxmodal.graph.shot import coerce_params

        self.type = load_op(op)
        folder = Path(folder or os.getcwd()).resolve()
        values, problems = coerce_params(self.type, dict(params or {}), folder)
        if problems:
            raise ParameterError("; ".join(f"{name}.{k}: {m}" for k, m in problems))
        nodes: dict[str, NodeInstance] = {}
        wired: dict[str, list[str]] = {}
        for key, value in (inputs or {}).items():
            decl: Input | None = self.type.inputs.get(key)
            if decl is None:
                raise ParameterError(f"{op} has no input {key!r} (inputs: {', '.join(self.type.inputs) or 'none'})")
            items = value if decl.many and isinstance(value, list) else [value]
            wired[key] = []
            for i, item in enumerate(items):
                up = f"{key}_{i}"
                token = _content_hash(item)
                nodes[up] = NodeInstance(up, _Given(decl.kind, item, key in per_frame_inputs), {"token": token}, {})
                wired[key].append(up)
        nodes[name] = NodeInstance(name, self.type, values, wired, ENABLED.coerce(enabled))
        self.name = name
        shot = Shot("test", list(range(frames[0], frames[1] + 1)), float(fps), folder, None)
        if cache_dir is None:
            import tempfile

            cache_dir = tempfile.mkdtemp(prefix="vfxmodal-harness-")
        self.graph = Graph(shot, nodes, Path(cache_dir))

    @property
    def node(self) -> NodeInstance:
        return self.graph.nodes[self.name]

    def problems(self) -> list[str]:
        """What validation says about this node: ``name.param: message`` lines (empty when fine)."""
        return [f"{n}.{p}: {m}" if p else f"{n}: {m}" for n, p, m in validate(self.graph) if n == self.name]

    def evaluate(self, frame: int | None = None) -> Any:
        """The node's output at ``frame`` (default: the shot's first); raises ParameterError when
        validation finds problems, :class:`vfxmodal.graph.engine.NodeError` when the compute fails."""
        problems = self.problems()
        if problems:
            raise ParameterError("; ".join(problems))
        return self.graph.evaluate(self.name, self.graph.shot.frames[0] if frame is None else frame)

    def hash(self, frame: int | None = None) -> str:
        """The node's output hash at ``frame`` (what the caches are keyed by)."""
        return self.graph.hash(self.name, self.graph.shot.frames[0] if frame is None else frame)
