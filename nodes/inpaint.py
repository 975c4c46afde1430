"""inpaint: fill the warp's holes (disocclusions) by OpenCV Telea or Navier–Stokes, or from a clean plate."""

from __future__ import annotations

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.synthesis import inpaint
from vfxmodal.values import Image


class Inpaint(NodeType):
    op = "inpaint"
    doc = (
        "Fills the holes.A pixels the warp left empty (alpha 0: over the rest frame or nothing; over the live "
        "plate the warp fills them from the object's clean plate); a clean input fills every hole from it. "
        "The layer is kept so comps can see what was uncovered."
    )
    inputs = {
        "image": Input("image", "a warped image with a holes layer"),
        "clean": Input("clip", "a clean plate (method clean)", optional=True),
    }
    params = {
        "method": Param("choice", "telea", "telea, ns (Navier–Stokes) or clean", choices=("telea", "ns", "clean")),
        "radius": Param("float", 3.0, "inpainting neighbourhood", units="px", min=0, above=True, max=100),
        "clean_plate_frame": Param(
            "int", None, "plate frame of the clean plate (default: the shot frame − offset, held at the ends)"
        ),
    }
    renamed = {"clean_frame": "clean_plate_frame"}
    output = "image"
    per_frame = True

    def check(self, chk):
        clean = chk.connected("clean")
        if chk.params["method"] == "clean" and not clean:
            chk.problem("method", "method clean needs the clean input connected")
        if clean and chk.params["method"] != "clean":
            chk.problem("method", f"a clean input is connected but method is {chk.params['method']} (use clean)")
        frame, plate = chk.params["clean_plate_frame"], chk.facts("clean")
        if plate and frame is not None and not plate.frame_range[0] <= frame <= plate.frame_range[1]:
            chk.problem(
                "clean_plate_frame",
                f"frame {frame} is outside the clean plate's frames {plate.frame_range[0]}-{plate.frame_range[1]}",
            )

    def compute(self, ctx):
        img = ctx.input("image")
        if "holes.A" not in img.layers:
            raise ParameterError("the input has no holes layer (connect a warp)")
        clean = None
        if ctx.value("method") == "clean":
            clip = ctx.input("clean")
            if clip is None:
                raise ParameterError("method clean needs the clean input connected")
            frame = ctx.value("clean_plate_frame")
            clean = clip.rgba(frame if frame is not None else clip.plate_frame(ctx.frame))
        holes = img.layers["holes.A"] > 0.5
        if clean is None:
            # a warp over the live plate has filled its holes from the object's clean plate already;
            # Telea would pull the moved object's colours back into them
            holes &= img.rgba[:, :, 3] <= 0
        filled = inpaint(img.rgba, holes, ctx.value("method"), ctx.value("radius"), clean)
        return Image(filled, dict(img.layers))


NODE = Inpaint
