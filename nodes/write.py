"""write: an EXR sequence; each frame written atomically; rendered frames can be skipped."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from vfxmodal import __version__
from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.io.exr import COMPRESSIONS, exr_channels, write_exr


def frame_path(pattern: str, frame: int) -> str:
    """``name.####.exr`` (one # per digit) or ``name.%04d.exr`` with the frame number filled in."""
    if re.search(r"%0?\d*d", pattern):
        return pattern % frame
    m = re.search(r"#+", pattern)
    if not m:
        raise ParameterError(f"path: expected a frame pattern like render.####.exr or render.%04d.exr, got {pattern!r}")
    return pattern[: m.start()] + f"{frame:0{len(m.group())}d}" + pattern[m.end() :]


@dataclass
class WriteJob:
    """One frame to write: the render loop runs these, possibly in parallel."""

    path: str
    channels: dict
    header: dict
    compression: str

    def run(self) -> str:
        write_exr(self.path, self.channels, self.header, self.compression)
        return self.path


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
    }
    output = "write"
    per_frame = True
    reads_shot = True

    def is_output(self) -> bool:
        return True

    def output_path(self, params: dict, frame: int) -> str:
        return frame_path(params["path"], frame)

    def compute(self, ctx):
        path = self.output_path(ctx.node.params, ctx.frame)
        img = ctx.input("image")
        from fractions import Fraction

        header = {
            "framesPerSecond": Fraction(ctx.shot.fps).limit_denominator(1001),
            "owner": "vfxmodal",
            "comments": f"shot {ctx.shot.name}, node {ctx.name}, frame {ctx.frame}",
            "vfxmodal/version": __version__,
            "vfxmodal/shot": ctx.shot.name,
            "vfxmodal/node": ctx.name,
            "vfxmodal/frame": int(ctx.frame),
        }
        chans = exr_channels(img.rgba, img.layers, half=ctx.value("pixel") == "half")
        return WriteJob(os.fspath(path), chans, header, ctx.value("compression"))


NODE = Write
