"""modes: load a mode file written by `vfxmodal modes` (or anything following the contract)."""

from __future__ import annotations

from vfxmodal.errors import VfxmodalError
from vfxmodal.graph import NodeType, Param
from vfxmodal.io.modefile import read_mode_header, read_modes
from vfxmodal.values import Facts


class Modes(NodeType):
    op = "modes"
    doc = "An image-space modal basis from a mode file (multi-part EXR)."
    params = {"path": Param("path", doc="the mode file")}
    output = "modes"

    def facts(self, chk):
        try:
            header = read_mode_header(chk.params["path"])
        except VfxmodalError as exc:
            chk.problem("path", str(exc))
            return Facts()
        return Facts(
            count=header["count"],
            fps=float(header["fps"]),
            frequencies=tuple(header["frequencies"]),
            size=tuple(header["shape"][::-1]) if header["whole_plate"] else None,
        )

    def compute(self, ctx):
        return read_modes(ctx.value("path"))


NODE = Modes
