"""frame: a plate's frame as an image (the live plate, or a held frame), with an optional matte."""

from __future__ import annotations

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.io.mask import matte_problem, read_matte
from vfxmodal.values import Image


class Frame(NodeType):
    op = "frame"
    doc = (
        "The plate at the shot frame (frame − offset, held at the plate's ends) or a held frame, as an image; "
        "a matte PNG sets its alpha."
    )
    inputs = {"plate": Input("clip", "the plate")}
    params = {
        "hold_plate_frame": Param("int", None, "plate frame to hold (default: follow the shot)"),
        "matte": Param("path", None, "PNG or EXR the size of the plate (its alpha, else grey): alpha"),
    }
    renamed = {"hold": "hold_plate_frame"}
    output = "image"
    per_frame = True

    def check(self, chk):
        plate = chk.facts("plate")
        hold = chk.params["hold_plate_frame"]
        if plate and hold is not None and not plate.frame_range[0] <= hold <= plate.frame_range[1]:
            chk.problem(
                "hold_plate_frame",
                f"frame {hold} is outside the plate's frames {plate.frame_range[0]}-{plate.frame_range[1]}",
            )
        if plate and chk.params["matte"]:
            _check_matte(chk, "matte", plate.size)

    def reads_frame(self, params: dict, frame: int) -> int | None:
        return params["hold_plate_frame"] if params["hold_plate_frame"] is not None else frame

    def compute(self, ctx):
        clip = ctx.input("plate")
        hold = ctx.value("hold_plate_frame")
        rgba = clip.rgba(hold if hold is not None else clip.plate_frame(ctx.frame))
        if ctx.value("matte"):
            matte = read_matte(ctx.value("matte"))
            if matte is None or matte.shape != rgba.shape[:2]:
                raise ParameterError(f"matte: {ctx.value('matte')} is missing or not the plate's size")
            rgba = rgba * matte[:, :, None]
        return Image(rgba)


def _check_matte(chk, name: str, size: tuple[int, int]) -> None:
    problem = matte_problem(chk.params[name], size)
    if problem:
        chk.problem(name, problem)


NODE = Frame
