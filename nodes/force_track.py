"""force_track: a force, impulse or pull at a point of the object, with keyframed point and strength."""

from __future__ import annotations

from vfxmodal.errors import ParameterError
from vfxmodal.graph import NodeType, Param
from vfxmodal.simulate import ForceSource


class ForceTrack(NodeType):
    op = "force_track"
    doc = (
        "Forces at a point (paper §4.5, Eq. 14–17). kind force: a continuous push; impulse: a kick at the "
        "'at' frames; pull: hold the point displaced from at[0] until 'release', then let it ring."
    )
    params = {
        "kind": Param("choice", "force", "force, impulse or pull", choices=("force", "impulse", "pull")),
        "point": Param("vec2", doc="where the force acts, plate pixels [x, y] (y down)", units="px", keyframe=True),
        "direction": Param("vec2", [0.0, 1.0], "direction [dx, dy] (normalised; y down)", keyframe=True),
        "strength": Param("float", 1.0, "force: px/s² per unit mass; impulse: px/s; pull: px (or px/s)", keyframe=True),
        "at": Param("frames", None, "frame(s) of an impulse, or the first frame of a pull", units="frames"),
        "release": Param("int", None, "frame a pull lets go (default: never)", units="frames"),
        "maximize": Param(
            "choice",
            "displacement",
            "what a pull sets: displacement or velocity of the point",
            choices=("displacement", "velocity"),
        ),
    }
    output = "forces"

    def compute(self, ctx):
        kind = ctx.value("kind")
        if kind in ("impulse", "pull") and not ctx.value("at"):
            raise ParameterError(f"at: a {kind} needs the frame it happens at")
        return ForceSource(
            kind,
            ctx.curve("point"),
            ctx.curve("direction"),
            ctx.curve("strength"),
            ctx.value("at") or [],
            ctx.value("release"),
            ctx.value("maximize"),
        )


NODE = ForceTrack
