"""flow: how displacements are measured on a plate (the work happens in mode_bank, in one pass)."""

from __future__ import annotations

from dataclasses import dataclass

from vfxmodal.extract import DEFAULT_SIGMA
from vfxmodal.graph import Input, NodeType, Param


@dataclass
class FlowSpec:
    clip: object
    method: str
    sigma: float
    frames: str | None
    mask: str | None
    levels: int | None


class Flow(NodeType):
    op = "flow"
    doc = (
        "Displacement of every frame against the first: phase (complex steerable pyramid) or dis "
        "(OpenCV DIS), then the contrast-weighted filter. Streamed by mode_bank."
    )
    inputs = {"plate": Input("clip", "the footage to analyse")}
    params = {
        "method": Param("choice", "phase", "phase or dis", choices=("phase", "dis")),
        "sigma": Param("float", DEFAULT_SIGMA, "filter σ as a fraction of the larger frame side (0 = off)"),
        "frames": Param("str", None, "plate frames to analyse, e.g. 1-1000 (default: all)"),
        "mask": Param("path", None, "PNG the size of the plate, white on the object"),
        "levels": Param("int", None, "pyramid scales (phase; default: up to 4)"),
    }
    output = "flow"

    def compute(self, ctx):
        return FlowSpec(
            ctx.input("plate"),
            ctx.value("method"),
            ctx.value("sigma"),
            ctx.value("frames"),
            ctx.value("mask"),
            ctx.value("levels"),
        )


NODE = Flow
