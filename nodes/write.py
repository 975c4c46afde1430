"""write: an EXR sequence; each frame written atomically; rendered frames can be skipped."""

from __future__ import annotations

import os

import numpy as np

from vfxmodal import __version__
from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.graph.kinds import WriteJob
from vfxmodal.io import colorspace
from vfxmodal.io.colorspace import label
from vfxmodal.io.exr import COMPRESSIONS, exr_channels, timecode
from vfxmodal.io.plate import rational_fps
from vfxmodal.io.sequence import frame_path


class Write(NodeType):
    op = "write"
    doc = (
        "Writes an EXR sequence: R,G,B,A premultiplied (half or float) and the data layers as float32; "
        "framesPerSecond, owner and vfxmodal/* provenance in the header."
    )
    inputs = {"image": Input("image", "the frame to write")}
    params = {
        "path": Param("path", doc="output pattern, render.####.exr or render.%04d.exr", writes=True),
        "pixel": Param(
            "choice",
            "half",
            "colour channels as half or float (data layers are always float)",
            choices=("half", "float"),
        ),
        "compression": Param("choice", "zip", "EXR compression (lossless by default)", choices=COMPRESSIONS),
        "colorspace": Param(
            "str",
            "linear",
            "colour space of R, G, B: linear (the working space, scene-linear Rec.709, written as it is), srgb, "
            "or any OCIO colour space ('ACEScg', ...); recorded in the header (oiio:ColorSpace)",
            check=colorspace.check,
        ),
    }
    output = "write"
    per_frame = True
    reads_shot = True

    def check(self, chk):
        if not chk.params["path"].lower().endswith(".exr"):
            chk.problem("path", f"write makes EXR files; expected a name ending .exr, got {chk.params['path']!r}")
            return
        try:
            frame_path(chk.params["path"], chk.shot.frames[0])
        except ParameterError as exc:
            chk.problem("path", str(exc))

    def is_output(self) -> bool:
        return True

    def output_path(self, params: dict, frame: int) -> str:
        try:
            return frame_path(params["path"], frame)
        except ParameterError as exc:
            raise ParameterError(f"path: {exc}") from None

    def compute(self, ctx):
        path = self.output_path(ctx.node.params, ctx.frame)
        img = ctx.input("image")

        header = {
            "framesPerSecond": rational_fps(ctx.shot.fps),
            "timeCode": timecode(ctx.frame, ctx.shot.fps),
            "owner": "vfxmodal",
            "comments": f"shot {ctx.shot.name}, node {ctx.name}, frame {ctx.frame}",
            "vfxmodal/version": __version__,
            "vfxmodal/shot": ctx.shot.name,
            "vfxmodal/node": ctx.name,
            "vfxmodal/frame": int(ctx.frame),
        }
        space = ctx.value("colorspace")
        header["oiio:ColorSpace"] = label(space)
        chans = exr_channels(to_space(img.rgba, space), img.layers, half=ctx.value("pixel") == "half")
        return WriteJob(os.fspath(path), chans, header, ctx.value("compression"))


def to_space(rgba: np.ndarray, space: str) -> np.ndarray:
    """Premultiplied working-space RGBA in colour space ``space`` (converted unpremultiplied)."""
    from vfxmodal.io.colorspace import from_working

    if space in ("linear", "auto"):
        return rgba
    alpha = rgba[..., 3:4]
    safe = np.where(alpha > 0, alpha, 1).astype(np.float32)
    rgb = from_working(np.ascontiguousarray(rgba[..., :3] / safe), space) * np.where(alpha > 0, alpha, 0)
    return np.concatenate([rgb, alpha], axis=2).astype(np.float32)


NODE = Write
