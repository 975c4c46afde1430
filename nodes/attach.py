"""attach: an RGBA element riding on the simulated object at p(t) + D(t, p(t))."""

from __future__ import annotations

import cv2
import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.colour import srgb_to_linear
from vfxmodal.math.synthesis import ModalBasis
from vfxmodal.values import Image


def load_element(path: str) -> np.ndarray:
    """An RGBA image (PNG with alpha, 8 or 16 bit) as premultiplied scene-linear float32 (h, w, 4)."""
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ParameterError(f"element: cannot read {path}")
    scale = 65535.0 if img.dtype == np.uint16 else 255.0
    img = img.astype(np.float32) / np.float32(scale)
    if img.ndim == 2:
        img = np.dstack([img] * 3 + [np.ones_like(img)])
    elif img.shape[2] == 3:
        img = np.dstack([img, np.ones(img.shape[:2], np.float32)])
    rgb = img[:, :, 2::-1]
    rgb = srgb_to_linear(rgb)
    a = img[:, :, 3:4]
    return np.ascontiguousarray(np.dstack([rgb * a, a]), np.float32)


def place(element: np.ndarray, anchor: np.ndarray, where: np.ndarray, angle: float, size: tuple[int, int]):
    """Element transformed so its anchor lands at ``where`` (sub-pixel), rotated by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    m = np.hstack([rot, (np.asarray(where) - rot @ np.asarray(anchor))[:, None]])
    return cv2.warpAffine(
        element, m, (size[1], size[0]), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
    )


class Attach(NodeType):
    op = "attach"
    doc = (
        "Composites an RGBA element (premultiplied over) so that it rides the object: its anchor sits at "
        "p(t) + D(t, p(t)), p(t) a path in rest-state coordinates (keyframed point, or a track). With rotate "
        "it follows the local slope of the deformed object. Give the rider weight with a force_track on the "
        "same path."
    )
    inputs = {
        "image": Input("image", "what the element is composited over (a warp)"),
        "modes": Input("modes", "the modal basis"),
        "state": Input("state", "the simulation"),
        "track": Input("track", "a path to follow instead of point", optional=True),
    }
    params = {
        "element": Param("path", doc="RGBA image (PNG with alpha)"),
        "point": Param(
            "vec2", None, "the path p(t) in rest-state plate pixels", units="px", keyframe=True, space="point"
        ),
        "anchor": Param(
            "vec2", None, "element pixel that sits on the path (default: middle of its bottom edge)", units="px"
        ),
        "rotate": Param("bool", False, "follow the local slope of the object along the path"),
        "start": Param("int", None, "first frame the element is shown (default: always)", units="frames"),
        "end": Param("int", None, "last frame the element is shown (default: always)", units="frames"),
    }
    output = "image"
    per_frame = True

    def check(self, chk):
        p = chk.params
        if p["point"] is None and not chk.connected("track"):
            chk.problem("point", "give a path (point) or connect a track")
        if p["start"] is not None and p["end"] is not None and p["end"] < p["start"]:
            chk.problem("end", f"frame {p['end']} is before start {p['start']}")
        if cv2.imread(p["element"], cv2.IMREAD_UNCHANGED) is None:
            chk.problem("element", f"{p['element']}: cannot read this image (an RGBA PNG)")

    def compute(self, ctx):
        bg = ctx.input("image")
        frame = ctx.frame
        start, end = ctx.value("start"), ctx.value("end")
        if (start is not None and frame < start) or (end is not None and frame > end):
            return bg
        element = ctx.memo(("element", ctx.node.params["element"]), lambda: load_element(ctx.value("element")))
        h, w = bg.shape
        basis = ctx.memo(("basis", ctx.input_hash("modes"), (h, w)), lambda: ModalBasis(ctx.input("modes"), (h, w)))
        track = ctx.input("track")
        if track is None and ctx.param("point") is None:
            raise ParameterError("point: give a path (point) or connect a track")

        def path(f):
            return np.asarray(track.position(f) if track is not None else ctx.curve("point")(f), float)

        q = ctx.input("state").q(frame)

        def displaced(p):
            return p + (q @ basis.at(*p)).real  # p + D(t, p) = p + Re Σ qᵢ φᵢ(p)

        p = path(frame)
        where = displaced(p)
        angle = 0.0
        if ctx.value("rotate"):
            t = path(frame + 0.5) - path(frame - 0.5)
            t = t / np.hypot(*t) if np.hypot(*t) > 1e-6 else np.array([1.0, 0.0])
            a, b = displaced(p - 3 * t), displaced(p + 3 * t)
            angle = float(np.arctan2(*(b - a)[::-1]) - np.arctan2(*t[::-1]))
        anchor = ctx.value("anchor")
        if anchor is None:
            anchor = [(element.shape[1] - 1) / 2, element.shape[0] - 1]
        fg = place(element, np.asarray(anchor, float), where, angle, (h, w))
        out = fg + bg.rgba * (1 - fg[:, :, 3:4])
        return Image(out.astype(np.float32), dict(bg.layers))


NODE = Attach
