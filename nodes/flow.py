"""flow: how displacements are measured on a plate (the work happens in mode_bank, in one pass)."""

from __future__ import annotations

from dataclasses import replace

from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.graph.kinds import FlowSpec
from vfxmodal.math.defaults import DEFAULT_SIGMA
from vfxmodal.math.extract import MIN_FRAMES
from vfxmodal.values import Facts


class Flow(NodeType):
    op = "flow"
    doc = (
        "Displacement of every frame against the first: phase (complex steerable pyramid) or dis "
        "(OpenCV DIS), then the contrast-weighted filter. Streamed by mode_bank."
    )
    inputs = {"plate": Input("clip", "the footage to analyse")}
    params = {
        "method": Param("choice", "phase", "phase or dis", choices=("phase", "dis")),
        "sigma": Param(
            "float", DEFAULT_SIGMA, "filter σ as a fraction of the larger frame side (0 = off)", min=0, max=0.5
        ),
        "plate_frames": Param("str", None, "plate frames to analyse, e.g. 1-1000 (default: all)"),
        "mask": Param(
            "path",
            None,
            "PNG the size of the plate, white on the object; or a label image (0 background, 1..N one value per "
            "object), each object its own modes",
        ),
        "levels": Param("int", None, "pyramid scales (phase; default: up to 4)", min=1, max=8),
    }
    renamed = {"frames": "plate_frames"}
    output = "flow"

    def facts(self, chk):
        plate = chk.facts("plate")
        rng = chk.params["plate_frames"]
        if rng and plate:
            from vfxmodal.errors import VfxmodalError
            from vfxmodal.io.plate import parse_frame_range

            try:
                first, last = parse_frame_range(rng)
            except VfxmodalError as exc:
                chk.problem("plate_frames", str(exc).removeprefix("frames: "))
                return Facts()
            lo, hi = plate.frame_range
            if first < lo or last > hi:
                chk.problem("plate_frames", f"{first}-{last} is outside the plate's frames {lo}-{hi}")
                return Facts()
            return replace(plate, frame_range=(first, last))
        return plate

    def check(self, chk):
        facts = chk.own_facts()
        if not facts:
            return
        count = facts.frame_range[1] - facts.frame_range[0] + 1
        if count < MIN_FRAMES:
            chk.problem("plate_frames", f"{count} frames; modal analysis needs at least {MIN_FRAMES}")
        if chk.params["mask"]:
            from vfxmodal.io.mask import matte_problem

            problem = matte_problem(chk.params["mask"], facts.size)
            if problem:
                chk.problem("mask", problem)

    def compute(self, ctx):
        return FlowSpec(
            ctx.input("plate"),
            ctx.value("method"),
            ctx.value("sigma"),
            ctx.value("plate_frames"),
            ctx.value("mask"),
            ctx.value("levels"),
        )


NODE = Flow
