"""merge: A over B, premultiplied, optionally through a mask."""

from __future__ import annotations

import numpy as np

from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.values import Image


class Merge(NodeType):
    op = "merge"
    doc = "A over B (premultiplied): B·(1 − αA·m) + A·m, m the mask's alpha times mix. Data layers come from B."
    inputs = {
        "a": Input("image", "foreground"),
        "b": Input("image", "background"),
        "mask": Input("image", "limits A to the mask's alpha", optional=True),
    }
    params = {"mix": Param("float", 1.0, "strength of A (0–1)", keyframe=True, min=0, max=1)}
    output = "image"
    per_frame = True

    def compute(self, ctx):
        a, b, mask = ctx.input("a"), ctx.input("b"), ctx.input("mask")
        m = np.float32(ctx.value("mix"))
        m = mask.rgba[:, :, 3:4] * m if mask is not None else m
        fg = a.rgba * m
        return Image((fg + b.rgba * (1 - fg[:, :, 3:4])).astype(np.float32), dict(b.layers))


NODE = Merge
