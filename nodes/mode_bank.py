"""mode_bank: the temporal spectrum of the filtered displacements (persisted in the disk cache)."""

from __future__ import annotations

import numpy as np

from vfxmodal.analysis import compute_mode_bank
from vfxmodal.graph import Input, NodeType
from vfxmodal.io.mask import read_objects
from vfxmodal.math.extract import with_objects


class ModeBankNode(NodeType):
    op = "mode_bank"
    doc = (
        "Streams the plate once: flow, filter, and the power spectrum inside the mask, or of each object of a "
        "label image (paper §4.1)."
    )
    inputs = {"flow": Input("flow", "how to measure the displacements")}
    output = "bank"
    version = 2  # 2: detection spectrum, noise floor, mask-aware filter (cache entries of 1 are not reused)
    persist = True

    def compute(self, ctx):
        spec = ctx.input("flow")
        plate = spec.clip.plate(spec.frame_range)
        masks = read_objects(spec.mask, plate) if spec.mask else []
        bank = compute_mode_bank(
            plate,
            np.max(masks, axis=0) if masks else None,
            method=spec.method,
            sigma=spec.sigma,
            levels=spec.levels,
            run_chunks=ctx.run_chunks,
        )
        return with_objects(bank, masks)


NODE = ModeBankNode
