"""plate_motion: the filmed motion of the object in its modes, as a state a warp renders: magnified,
calmed, held at rest or carried on past the plate's last frame."""

from __future__ import annotations

import numpy as np

from vfxmodal.analysis import filmed_motion
from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.curves import Curve
from vfxmodal.math.plate_motion import free_damping
from vfxmodal.values import Trajectory


class PlateMotion(NodeType):
    op = "plate_motion"
    doc = (
        "The object's filmed motion in the modes (each mode's coordinate over the plate, read from the mode "
        "bank's displacements by the modal filter), scaled per mode by gain: 1 the plate's own "
        "motion, 10 magnified ten times, 0 the object held still at its mean position. Past the plate's last "
        "frame the modes ring on freely at their frequency and damping. A warp renders it; a simulate with "
        "it as its motion input adds forces on top."
    )
    inputs = {
        "bank": Input("bank", "the mode bank the modes were measured from"),
        "modes": Input("modes", "the modal basis (of that bank)"),
        "plate": Input("clip", "the plate (its offset maps shot frames to plate frames)"),
    }
    params = {
        "gain": Param(
            "floats",
            1.0,
            "gain on the filmed motion: one value or one per mode (keys of either, to change it over the shot)",
            min=0,
            max=1000,
            keyframe=True,
        ),
    }
    output = "state"
    reads_shot = True

    def check(self, chk):
        count = chk.facts("modes").count
        gain = chk.params["gain"]
        sizes = {k.value.size for k in gain.keys} if isinstance(gain, Curve) else {np.size(gain)}
        bad = [s for s in sizes if s not in (1, count)]
        if count is not None and bad:
            chk.problem("gain", f"expected one value or {count} (one per mode), got {bad[0]}")

    def compute(self, ctx):
        bank, modeset, clip = ctx.input("bank"), ctx.input("modes"), ctx.input("plate")
        k = len(modeset.modes)
        if modeset.shape != bank.mask.shape:
            raise ParameterError(
                f"the modes are {modeset.shape[1]}x{modeset.shape[0]} and the bank's plate "
                f"{bank.mask.shape[1]}x{bank.mask.shape[0]}: give the modes measured from this bank"
            )
        first = bank.plate.frame_numbers[0]
        # one frame either side of the shot, as simulate gives (the motion vectors of its ends)
        frames = list(range(ctx.shot.frames[0] - 1, ctx.shot.frames[-1] + 2))
        gain = np.stack([np.atleast_1d(np.asarray(ctx.value("gain", f), float)) for f in frames])
        if gain.shape[1] not in (1, k):
            raise ParameterError(f"gain: expected one value or {k} (one per mode), got {gain.shape[1]}")
        index = np.maximum(np.array(frames) - clip.offset - first, 0)
        after = max(0, int(index.max()) - bank.frame_count + 1)
        q, offset = filmed_motion(bank, modeset, after=after)
        c = q[index] * gain + offset[None]
        dampings = np.array([free_damping(m) for m in modeset.modes])
        omega = 2 * np.pi * modeset.frequencies / np.sqrt(1 - np.clip(dampings, 0, 0.999) ** 2)
        state = np.stack([c.real, -omega[None] * c.imag], axis=2)
        return Trajectory(frames, state, omega)


NODE = PlateMotion
