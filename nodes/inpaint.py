"""inpaint: fill the warp's holes (disocclusions) by OpenCV Telea or Navier–Stokes, or from a clean plate."""

from __future__ import annotations

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.render import Image, inpaint


class Inpaint(NodeType):
    op = "inpaint"
    doc = "Fills pixels marked in the holes layer; the holes layer is kept so comps can see what was filled."
    inputs = {
        "image": Input("image", "a warped image with a holes layer"),
        "clean": Input("clip", "a clean plate (method clean)", optional=True),
    }
    params = {
        "method": Param("choice", "telea", "telea, ns (Navier–Stokes) or clean", choices=("telea", "ns", "clean")),
        "radius": Param("float", 3.0, "inpainting neighbourhood", units="px"),
        "clean_frame": Param("int", None, "plate frame of the clean plate (default: the shot frame − offset)"),
    }
    output = "image"
    per_frame = True

    def compute(self, ctx):
        img = ctx.input("image")
        if "holes" not in img.layers:
            raise ParameterError("the input has no holes layer (connect a warp)")
        clean = None
        if ctx.value("method") == "clean":
            clip = ctx.input("clean")
            if clip is None:
                raise ParameterError("method clean needs the clean input connected")
            frame = ctx.value("clean_frame")
            clean = clip.rgba(frame if frame is not None else ctx.frame - clip.offset)
        filled = inpaint(img.rgba, img.layers["holes"] > 0.5, ctx.value("method"), ctx.value("radius"), clean)
        return Image(filled, dict(img.layers))


NODE = Inpaint
