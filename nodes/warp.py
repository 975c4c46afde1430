"""warp: D(t) = Σ Re{φ q} applied to the rest frame; larger motion in front; holes marked."""

from __future__ import annotations

import numpy as np

from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.graph.kinds import Image
from vfxmodal.math.synthesis import ModalBasis, forward_warp


class Warp(NodeType):
    op = "warp"
    doc = (
        "Warps the rest frame by the simulated displacement (Eq. 18). Outputs RGBA, forward.u / forward.v "
        "(the displacement shown at each pixel, px, y down) and holes (1 where nothing landed)."
    )
    inputs = {
        "image": Input("clip", "the plate; its rest frame is warped"),
        "modes": Input("modes", "the modal basis"),
        "state": Input("state", "the simulation"),
    }
    params = {
        "rest_frame": Param("int", None, "plate frame used as the rest state (default: the plate's first)"),
        "gain": Param("float", 1.0, "scales the displacement", keyframe=True),
    }
    output = "image"
    per_frame = True

    def check(self, chk):
        plate, rest = chk.facts("image"), chk.params["rest_frame"]
        if plate and rest is not None and not plate["frames"][0] <= rest <= plate["frames"][1]:
            chk.problem(
                "rest_frame", f"frame {rest} is outside the plate's frames {plate['frames'][0]}-{plate['frames'][1]}"
            )

    def compute(self, ctx):
        clip = ctx.input("image")
        rest_frame = ctx.value("rest_frame")
        rest = ctx.memo(
            ("rest", ctx.input_hash("image"), rest_frame),
            lambda: clip.rgba(rest_frame if rest_frame is not None else clip.plate().first_frame),
        )
        basis = ctx.memo(
            ("basis", ctx.input_hash("modes"), rest.shape[:2]), lambda: ModalBasis(ctx.input("modes"), rest.shape[:2])
        )
        d = basis.displacement(ctx.input("state").q(ctx.frame)) * np.float32(ctx.value("gain"))
        out, fwd, holes = forward_warp(rest, d)
        layers = {"forward.u": fwd[..., 0], "forward.v": fwd[..., 1], "holes": holes.astype(np.float32)}
        return Image(out, layers)


NODE = Warp
