"""force_track: forces, impulses or pulls at points of the object, keyframed or driven by a track."""

from __future__ import annotations

import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.curves import Curve
from vfxmodal.values import Facts, ForceSource


class ForceTrack(NodeType):
    op = "force_track"
    doc = (
        "Forces at points (paper §4.5, Eq. 14–17). kind force: a push (from 'at' until 'release' if given, "
        "e.g. a rider's weight); impulse: a kick at the 'at' frames; pull: hold the point displaced from at[0] "
        "until 'release', then let it ring. With a track input, 'follow' makes the point ride the track "
        "(position) or makes direction and strength follow the track's displacement or velocity (ForceTree)."
    )
    inputs = {"track": Input("track", "a track to follow", optional=True)}
    params = {
        "kind": Param("choice", "force", "force, impulse or pull", choices=("force", "impulse", "pull")),
        "point": Param(
            "vec2", None, "where the force acts, plate pixels [x, y]", units="px", keyframe=True, space="point"
        ),
        "points": Param(
            "points", None, "several points sharing this force (instead of point)", units="px", space="point"
        ),
        "direction": Param(
            "vec2", [0.0, 1.0], "direction [dx, dy] (normalised)", keyframe=True, nonzero=True, space="direction"
        ),
        "strength": Param(
            "float",
            1.0,
            "force: the static deflection it causes at its point, px (units px), or px/s² per unit modal mass "
            "(units modal); impulse: px/s; pull: px (or px/s)",
            keyframe=True,
        ),
        "units": Param(
            "choice",
            "px",
            "a force's strength: px (the sag it causes where it acts, the same on any object) or modal",
            choices=("px", "modal"),
        ),
        "at": Param("frames", None, "frame(s) of an impulse, the first frame of a pull or of a force", units="frames"),
        "release": Param("int", None, "frame a pull lets go or a force stops (default: never)", units="frames"),
        "maximize": Param(
            "choice",
            "displacement",
            "what a pull sets: displacement or velocity of the point",
            choices=("displacement", "velocity"),
        ),
        "follow": Param(
            "choice",
            "none",
            "with a track: position (the point rides it), displacement or velocity "
            "(direction and strength follow the track's motion)",
            choices=("none", "position", "displacement", "velocity"),
        ),
        "gain": Param("float", 1.0, "strength per px (displacement) or per px/s (velocity) of the track", min=0),
        "smoothing": Param("float", 0.0, "Gaussian smoothing of the followed motion", units="frames", min=0, max=1000),
        "dead_zone": Param(
            "float",
            0.0,
            "followed motion below this magnitude gives no force (and is subtracted)",
            units="px or px/s",
            min=0,
        ),
        "reference_frame": Param("int", None, "frame the track's displacement is measured from (default: first)"),
    }
    output = "forces"

    def check(self, chk):
        p = chk.params
        if p["kind"] in ("impulse", "pull") and not p["at"]:
            chk.problem("at", f"{'an' if p['kind'] == 'impulse' else 'a'} {p['kind']} needs the frame it happens at")
        tracked = chk.connected("track")
        if (p["follow"] == "none") == tracked:
            chk.problem(
                "follow", "a track input needs follow position, displacement or velocity, and follow needs a track"
            )
        if p["follow"] != "position" and p["point"] is None and not p["points"]:
            chk.problem("point", "give point, points, or a track to follow (follow: position)")
        if p["point"] is not None and p["points"]:
            chk.problem("points", "give point or points, not both")
        if p["release"] is not None and p["at"] and p["release"] <= p["at"][0]:
            chk.problem("release", f"frame {p['release']} is not after the first 'at' frame {p['at'][0]}")
        frames = chk.shot.frames
        for f in p["at"] or []:
            if not frames[0] <= f <= frames[-1]:
                chk.problem(
                    "at", f"frame {f} is outside the shot's frames {frames[0]}-{frames[-1]} (it would never act)"
                )
                break

    def facts(self, chk):
        """The points it acts at, where they are known before a render (every key of a curve)."""
        p = chk.params
        points = []
        if p["point"] is not None:
            point = p["point"]
            points += [k.value for k in point.keys] if isinstance(point, Curve) else [point]
        points += list(p["points"] or [])
        return Facts(points=tuple((float(x), float(y)) for x, y in points))

    def compute(self, ctx):
        kind = ctx.value("kind")
        if kind in ("impulse", "pull") and not ctx.value("at"):
            raise ParameterError(f"at: {'an' if kind == 'impulse' else 'a'} {kind} needs the frame it happens at")
        follow, track = ctx.value("follow"), ctx.input("track")
        if (follow == "none") != (track is None):
            raise ParameterError("follow: a track input needs follow position, displacement or velocity, and back")
        direction, strength = ctx.curve("direction"), ctx.curve("strength")
        if follow in ("displacement", "velocity"):
            direction, strength = _follow(track, follow, ctx)
        if follow == "position":
            points = [lambda f, i=i: track.position(f, i) for i in range(track.points.shape[1])]
        elif ctx.value("points"):
            points = [lambda f, p=p: np.asarray(p) for p in ctx.value("points")]
        elif ctx.param("point") is not None:
            points = [ctx.curve("point")]
        else:
            raise ParameterError("point: give point, points, or a track to follow (follow: position)")
        return [
            ForceSource(
                kind,
                p,
                direction,
                strength,
                ctx.value("at") or [],
                ctx.value("release"),
                ctx.value("maximize"),
                ctx.value("units"),
                follow == "velocity",
            )
            for p in points
        ]


def _follow(track, mode: str, ctx):
    """Direction and strength curves from a track's (smoothed) displacement or velocity."""
    xy = track.points[:, 0].copy()
    if np.isnan(xy).any():  # lost: hold the last known position (no motion, no force)
        good = ~np.isnan(xy[:, 0])
        idx = np.maximum.accumulate(np.where(good, np.arange(len(xy)), 0))
        xy = xy[idx]
    sigma = ctx.value("smoothing")
    if sigma > 0:
        import scipy.ndimage as ndi  # on use: 0.1 s of a render's start-up otherwise

        xy = ndi.gaussian_filter1d(xy, sigma, axis=0, mode="nearest")
    if mode == "velocity":
        motion = np.gradient(xy, axis=0) * ctx.shot.fps  # px/s of playback (simulate converts to its seconds)
    else:
        ref = ctx.value("reference_frame")
        i = 0 if ref is None else int(np.clip(ref - track.frames[0], 0, len(xy) - 1))
        motion = xy - xy[i]
    mag = np.hypot(motion[:, 0], motion[:, 1])
    dead = ctx.value("dead_zone")
    amount = np.maximum(mag - dead, 0.0) * ctx.value("gain")
    unit = np.divide(motion, mag[:, None], out=np.zeros_like(motion), where=mag[:, None] > 0)
    frames = track.frames

    def at(values):
        def f(frame):
            k = int(np.clip(round(frame) - frames[0], 0, len(frames) - 1))
            return values[k]

        return f

    return at(unit), at(amount)


NODE = ForceTrack
