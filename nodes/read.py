"""read: a plate (video, image sequence or EXR sequence) as a clip other nodes pull frames from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vfxmodal.graph import NodeType, Param
from vfxmodal.io.plate import Plate


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """Display-encoded (sRGB / Rec. 709 video) values to scene-linear."""
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)


@dataclass
class Clip:
    """A plate in the graph: frame ``f`` of the shot is plate frame ``f − offset``."""

    path: str
    fps: float | None
    offset: int
    colorspace: str

    def plate(self, frames: str | None = None) -> Plate:
        return Plate(self.path, fps=self.fps, frames=frames)

    def rgba(self, plate_frame: int) -> np.ndarray:
        """One plate frame as scene-linear premultiplied RGBA float32 (H, W, 4), alpha 1."""
        rgb = self.plate().read_rgb(plate_frame)
        if self.colorspace == "srgb":
            rgb = srgb_to_linear(rgb)
        return np.dstack([rgb, np.ones(rgb.shape[:2], np.float32)])


class Read(NodeType):
    op = "read"
    doc = "A plate: video (mp4/mov/avi), image sequence (plate.####.png) or EXR sequence."
    params = {
        "path": Param("path", doc="video file or sequence pattern (plate.####.png, plate.%04d.exr)"),
        "fps": Param("float", None, "capture frame rate (overrides the container's)", units="Hz"),
        "offset": Param(
            "int", 0, "shot frame f shows plate frame f − offset (a video's first frame is 1)", units="frames"
        ),
        "colorspace": Param(
            "choice",
            "srgb",
            "encoding of the plate's colour: srgb (video, PNG) or linear (EXR)",
            choices=("srgb", "linear"),
        ),
    }
    output = "clip"

    def compute(self, ctx):
        clip = Clip(ctx.value("path"), ctx.value("fps"), ctx.value("offset"), ctx.value("colorspace"))
        clip.plate()  # open once here so a bad plate is reported by this node
        return clip


NODE = Read
