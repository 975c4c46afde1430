"""mode_bank: the temporal spectrum of the filtered displacements (persisted in the disk cache)."""

from __future__ import annotations

from vfxmodal.graph import Input, NodeType
from vfxmodal.io.mask import read_mask
from vfxmodal.math.extract import compute_mode_bank


class ModeBankNode(NodeType):
    op = "mode_bank"
    doc = "Streams the plate once: flow, filter, and the power spectrum inside the mask (paper §4.1)."
    inputs = {"flow": Input("flow", "how to measure the displacements")}
    output = "bank"
    version = 2  # 2: detection spectrum, noise floor, mask-aware filter (cache entries of 1 are not reused)
    persist = True

    def compute(self, ctx):
        spec = ctx.input("flow")
        plate = spec.clip.plate(spec.frames)
        mask = read_mask(spec.mask, plate) if spec.mask else None
        return compute_mode_bank(
            plate, mask, method=spec.method, sigma=spec.sigma, levels=spec.levels, chunks=ctx.chunks
        )


NODE = ModeBankNode
