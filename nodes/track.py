"""track: points tracked through a plate (Lucas–Kanade), or imported from CSV / Nuke track1 files."""

from __future__ import annotations

import logging

import fileseq

from vfxmodal.errors import ParameterError, VfxmodalError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.io.track_file import ORIGINS, UNITS, read_track
from vfxmodal.math.track import lk_track

log = logging.getLogger("vfxmodal")


class TrackNode(NodeType):
    op = "track"
    doc = (
        "Tracks points through the plate over the shot's frames (pyramidal Lucas–Kanade against the first "
        "frame, forward–backward checked; a lost point is reported and stays lost), or imports a CSV or Nuke "
        "track1 export, converting its origin, units and frame base once."
    )
    inputs = {"plate": Input("clip", "the plate to track (source lk)", optional=True)}
    params = {
        "source": Param(
            "choice", "lk", "lk (track the plate), csv or nuke (import a file)", choices=("lk", "csv", "nuke")
        ),
        "points": Param(
            "points", None, "points to track at the shot's first frame, plate pixels (lk)", units="px", space="point"
        ),
        "path": Param("path", None, "track file (csv or nuke)"),
        "origin": Param("choice", "top-left", "origin of the file's coordinates (Nuke: bottom-left)", choices=ORIGINS),
        "units": Param("choice", "pixels", "units of the file's coordinates", choices=UNITS),
        "frame_base": Param(
            "int", None, "the file's frame number that is the shot's first frame (default: same numbers)"
        ),
        "window": Param("int", 21, "Lucas–Kanade window", units="px", min=5, max=201),
        "fb_threshold": Param(
            "float", 0.5, "forward–backward error beyond which a point is lost", units="px", min=0, above=True
        ),
    }
    output = "track"
    reads_shot = True

    def check(self, chk):
        p, source = chk.params, chk.params["source"]
        if not chk.connected("plate"):
            chk.problem(None, f"source {source} needs the plate input" + (" (for its size)" if source != "lk" else ""))
        if source == "lk" and not p["points"]:
            chk.problem("points", "source lk needs points to track")
        if source != "lk" and not p["path"]:
            chk.problem("path", f"source {source} needs a path")
        plate = chk.facts("plate")
        if plate and source != "lk" and p["path"]:
            frames = chk.shot.frames
            try:  # a track file is small: read it now, so a bad one fails validation
                read_track(p["path"], plate.size, frames[0], p["origin"], p["units"], p["frame_base"], source)
            except VfxmodalError as exc:
                chk.problem("path", str(exc))
        if plate and source == "lk":
            w, h = plate.size
            for x, y in p["points"] or []:
                if not (0 <= x < w and 0 <= y < h):
                    chk.problem("points", f"[{x:g}, {y:g}] is outside the {w}x{h} plate")
                    break

    def compute(self, ctx):
        shot = ctx.shot
        frames = list(range(shot.frames[0], shot.frames[-1] + 1))
        source = ctx.value("source")
        clip = ctx.input("plate")
        if source == "lk":
            if clip is None or not ctx.value("points"):
                raise ParameterError("source lk needs the plate input and points")
            plate = clip.plate(f"{frames[0] - clip.offset}-{frames[-1] - clip.offset}")
            track = lk_track(
                list(plate.iter_luma()), ctx.value("points"), frames[0], ctx.value("window"), ctx.value("fb_threshold")
            )
        else:
            if not ctx.value("path"):
                raise ParameterError(f"source {source} needs a path")
            if clip is None:
                raise ParameterError("importing a track needs the plate input (for its size)")
            plate = clip.plate()
            track = read_track(
                ctx.value("path"),
                (plate.width, plate.height),
                frames[0],
                ctx.value("origin"),
                ctx.value("units"),
                ctx.value("frame_base"),
                source,
            )
        for i in range(track.points.shape[1]):
            lost = track.lost(i)
            if lost:
                log.warning("%s: point %d is lost on frames %s", ctx.name, i, fileseq.FrameSet(lost))
        return track


NODE = TrackNode
