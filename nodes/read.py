"""read: a plate (video, image sequence or EXR sequence) as a clip other nodes pull frames from."""

from __future__ import annotations

from vfxmodal.graph import NodeType, Param
from vfxmodal.io import colorspace
from vfxmodal.io.plate import Clip
from vfxmodal.values import Facts


class Read(NodeType):
    op = "read"
    doc = "A plate: video (mp4/mov/avi), image sequence (plate.####.png) or EXR sequence."
    params = {
        "path": Param("path", doc="video file or sequence pattern (plate.####.png, plate.%04d.exr)"),
        "fps": Param("float", None, "capture frame rate (overrides the container's)", units="Hz", min=0, above=True),
        "offset": Param(
            "int", 0, "shot frame f shows plate frame f − offset (a video's first frame is 1)", units="frames"
        ),
        "colorspace": Param(
            "str",
            "auto",
            "the plate's colour space: auto (EXR as stored, scene-linear; video, PNG, TIFF decoded from sRGB), "
            "srgb, linear (Rec.709), or any OCIO colour space ($OCIO, else OCIO's studio config): "
            "'sRGB - Texture', 'ACEScg', 'ARRI LogC4', ...",
            check=colorspace.check,
        ),
    }
    output = "clip"

    def facts(self, chk):
        from vfxmodal.errors import VfxmodalError

        p = chk.params
        try:
            return Clip(p["path"], p["fps"], p["offset"], p["colorspace"]).facts()
        except VfxmodalError as exc:
            chk.problem("path", str(exc).removeprefix(f"{p['path']}: "))
            return Facts()

    def check(self, chk):
        p = chk.params
        if p["colorspace"] != "auto":
            return
        try:
            said = Clip(p["path"], p["fps"], p["offset"], p["colorspace"]).plate().video_colour
        except Exception:  # unreadable plates are reported by facts
            return
        if said:
            chk.warn(
                "colorspace",
                f"the video says it is {said}; auto decodes it as sRGB: name its colour space, e.g. "
                "'Rec.2100-HLG - Display' or 'Rec.2100-PQ - Display'",
            )

    def compute(self, ctx):
        clip = Clip(ctx.value("path"), ctx.value("fps"), ctx.value("offset"), ctx.value("colorspace"))
        clip.plate()  # open once here so a bad plate is reported by this node
        return clip


NODE = Read
