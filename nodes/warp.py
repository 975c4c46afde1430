"""warp: the object moved by the simulated displacement, as a comp element over the live plate.

Layers, in Nuke's meanings (px, x right, y up): ``forward.u/v`` the motion of each pixel to the next
shot frame and ``backward.u/v`` to the previous one (what VectorBlur, Kronos and VectorDistort read),
``displacement.x/y`` the displacement from the rest frame, ``stmap.u/v`` the normalised source
position for Nuke's STMap node, ``holes.A`` where the object uncovered what was behind it, and
``matte.A`` the object's matte, warped.
"""

from __future__ import annotations

import numpy as np

from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.synthesis import ELEMENT_PLANES, ModalBasis, Motion, clean_plate, element, over_clean, splat, support
from vfxmodal.values import Image

#: the layers a warp writes (EXR channel names)
LAYERS = ELEMENT_PLANES


class Warp(NodeType):
    op = "warp"
    doc = (
        "Warps the object of the rest frame by the simulated displacement (Eq. 18) and lays it, with its "
        "own premultiplied alpha (the matte, or where the modes move anything), over the live plate frame "
        "with the filmed object removed under it (background: plate), the rest frame (rest) or nothing "
        "(none: the element alone). Layers (px, y up, "
        "Nuke's meanings): forward.u/v and backward.u/v (motion to the next/previous frame), displacement.x/y "
        "(from rest), stmap.u/v (Nuke STMap), holes.A (uncovered), matte.A (the object)."
    )
    inputs = {
        "image": Input("clip", "the plate: its rest frame is warped, its live frames are the background"),
        "modes": Input("modes", "the modal basis"),
        "state": Input("state", "the simulation"),
    }
    params = {
        "rest_plate_frame": Param(
            "int", None, "plate frame of the rest state (default: the first frame the modes were measured on)"
        ),
        "gain": Param("float", 1.0, "scales the displacement", keyframe=True),
        "background": Param(
            "choice",
            "plate",
            "under the warped object: plate (the live plate frame, the filmed object removed from under the "
            "element), rest (the rest frame) or none",
            choices=("plate", "rest", "none"),
        ),
        "matte": Param(
            "path", None, "the object's matte at rest (PNG/EXR alpha; default: the objects the analysis found)"
        ),
    }
    renamed = {"rest_frame": "rest_plate_frame"}
    output = "image"
    per_frame = True

    def check(self, chk):
        plate, rest = chk.facts("image"), chk.params["rest_plate_frame"]
        if plate and rest is not None and not plate.frame_range[0] <= rest <= plate.frame_range[1]:
            chk.problem(
                "rest_plate_frame",
                f"frame {rest} is outside the plate's frames {plate.frame_range[0]}-{plate.frame_range[1]}",
            )
        if plate and chk.params["matte"]:
            from vfxmodal.io.mask import matte_problem

            problem = matte_problem(chk.params["matte"], plate.size)
            if problem:
                chk.problem("matte", problem)

    def compute(self, ctx):
        clip = ctx.input("image")
        modes = ctx.input("modes")
        rest_frame = ctx.value("rest_plate_frame")
        if rest_frame is None:
            rest_frame = reference_frame(modes, clip.plate())
        rest = ctx.memo(("rest", ctx.input_hash("image"), rest_frame), lambda: clip.rgba(rest_frame))
        size = rest.shape[:2]
        basis = ctx.memo(("basis", ctx.input_hash("modes"), size), lambda: ModalBasis(modes, size))
        matte_path = ctx.value("matte")
        matte = ctx.memo(
            ("matte", ctx.input_hash("modes"), matte_path, size),
            lambda: _matte(matte_path, clip) if matte_path else _object_matte(modes, basis),
        )
        state, frame = ctx.input("state"), ctx.frame
        # D at this frame and its neighbours, eight frames per pass over the basis (kept between frames)
        motion = ctx.memo(
            ("motion", ctx.input_hash("modes"), ctx.input_hash("state"), size), lambda: Motion(basis, state)
        )
        gain = np.float32(ctx.value("gain"))
        d = motion.at(frame) * gain
        fwd, holes = splat(d)
        # each target pixel reads from its source, in one pass: the colour, the source's motion to
        # the next and the previous frame (D is linear in q: D(q') − D(q) is the step) and the matte
        near = {
            name: (motion.at(other), ctx.value("gain", other)) if other in state.frames else None
            for name, other in (("following", frame + 1), ("preceding", frame - 1))
        }
        background = ctx.value("background")
        live = None
        if background == "plate":
            # under the element the filmed object is removed, so it never shows where the element left it
            clean, weight = ctx.memo(
                ("clean", ctx.input_hash("image"), rest_frame, ctx.input_hash("modes"), matte_path, size),
                lambda: clean_plate(rest, matte),
            )
            live = over_clean(clip.rgba(clip.plate_frame(frame)), clean, weight)
        rgba, planes = element(rest, d, fwd, holes, matte, **near, live=live, background=background)
        return Image(rgba, dict(zip(LAYERS, planes, strict=True)))


def reference_frame(modes, plate) -> int:
    """The plate frame the modes were measured against (the analysis's first), else the plate's first."""
    rng = str(modes.attributes.get("vfxmodal/frames", ""))
    first, _, _ = rng.partition("-")
    try:
        frame = int(first)
    except ValueError:
        return plate.first_frame
    lo, hi = plate.frame_numbers[0], plate.frame_numbers[-1]
    return frame if lo <= frame <= hi else plate.first_frame


def _object_matte(modes, basis) -> np.ndarray:
    """The objects the analysis found (the mode file's mattes), else where the modes move anything."""
    if modes.objects is not None and modes.objects.shape == basis.shapes.shape[1:3]:
        return (modes.objects > 0).astype(np.float32)
    return support(basis.shapes)


def _matte(path: str, clip) -> np.ndarray:
    from vfxmodal.io.mask import read_mask

    return read_mask(path, clip.plate())


NODE = Warp
