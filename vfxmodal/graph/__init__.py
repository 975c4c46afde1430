"""The graph layer: node declarations and their evaluation (:mod:`.engine`), the kinds of value that
travel between nodes (:mod:`.kinds`), parameters (:mod:`.params`), shot files (:mod:`.shot`), the
cache (:mod:`.cache`, :mod:`.fingerprint`) and the render loop (:mod:`.render_loop`).

A node plugin needs only what is re-exported here::

    from vfxmodal.graph import Input, NodeType, Param
"""

from vfxmodal.graph.engine import (
    Check,
    Context,
    Graph,
    GraphError,
    NodeError,
    NodeInstance,
    NodeType,
    Shot,
    available_ops,
    load_op,
    node_folders,
    validate,
)
from vfxmodal.graph.params import ENABLED, PARAM_TYPES, REQUIRED, Input, Param

__all__ = [
    "ENABLED",
    "PARAM_TYPES",
    "REQUIRED",
    "Check",
    "Context",
    "Graph",
    "GraphError",
    "Input",
    "NodeError",
    "NodeInstance",
    "NodeType",
    "Param",
    "Shot",
    "available_ops",
    "load_op",
    "node_folders",
    "validate",
]
