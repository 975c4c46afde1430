"""modes: load a mode file written by `vfxmodal modes` (or anything following the contract)."""

from __future__ import annotations

from vfxmodal.graph import NodeType, Param
from vfxmodal.io.modefile import read_modes


class Modes(NodeType):
    op = "modes"
    doc = "An image-space modal basis from a mode file (multi-part EXR)."
    params = {"path": Param("path", doc="the mode file")}
    output = "modes"

    def compute(self, ctx):
        return read_modes(ctx.value("path"))


NODE = Modes
