"""Looking at a render without an EXR viewer: an H.264 review movie and a plot of the motion.

``vfxmodal preview SHOT.yaml -o review.mp4 [--plot motion.png]`` reads the frames a shot's writer
made (render it first) and burns in the frame number and an arrow at every force while it acts;
``vfxmodal preview render.####.exr -o review.mp4`` does the same for any EXR sequence (no arrows).
The plot shows the simulated displacement at each force point over the shot's frames.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

import cv2
import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.io.atomic import atomic_write
from vfxmodal.math.colour import linear_to_srgb

log = logging.getLogger("vfxmodal")

#: an impulse's arrow stays this many frames, so it can be seen
IMPULSE_FRAMES = 6
ARROW_PX = 40


def read_display(path: str) -> np.ndarray:
    """An EXR frame's colour as 8-bit sRGB, (H, W, 3) uint8 RGB."""
    import OpenEXR

    try:
        ch = OpenEXR.File(path, separate_channels=True).channels()
    except Exception as exc:
        raise ParameterError(f"{path}: cannot read this EXR ({exc})") from None
    if not all(c in ch for c in "RGB"):
        raise ParameterError(f"{path}: no R, G, B channels to show")
    rgb = np.dstack([ch[c].pixels.astype(np.float32) for c in "RGB"])
    return (np.clip(linear_to_srgb(rgb), 0, 1) * 255 + 0.5).astype(np.uint8)


def write_movie(
    frames: list[tuple[int, str]],
    path: str,
    fps: float,
    arrows: Callable[[int], list[tuple[np.ndarray, np.ndarray]]] | None = None,
) -> str:
    """Encode (frame number, EXR path) pairs as H.264 (yuv420p, plays everywhere), frame numbers
    burnt in, ``arrows(frame)`` → [(point, unit direction)] drawn in red. Written atomically."""
    import imageio.v3 as iio

    if not frames:
        raise ParameterError(f"{path}: no frames to show")
    if not path.lower().endswith((".mp4", ".mov")):
        raise ParameterError(f"-o: a review movie is .mp4 or .mov; got {path!r}")
    with atomic_write(path) as tmp, iio.imopen(tmp, "w", plugin="pyav") as out:
        out.init_video_stream("libx264", fps=fps, pixel_format="yuv420p")
        for number, exr in frames:
            img = read_display(exr)
            h, w = img.shape[:2]
            img = np.ascontiguousarray(np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge"))
            for p, d in arrows(number) if arrows else []:
                tip = p + ARROW_PX * d
                cv2.arrowedLine(img, _pt(p), _pt(tip), (255, 40, 40), 2, cv2.LINE_AA, tipLength=0.3)
            label = f"{number}"
            cv2.putText(img, label, (7, 21), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
            cv2.putText(img, label, (7, 21), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
            out.write_frame(img)
    return path


def _pt(p: np.ndarray) -> tuple[int, int]:
    return int(round(float(p[0]))), int(round(float(p[1])))


def acting(src, frame: int) -> bool:
    """Whether a force source acts (or has just kicked, for an impulse) at ``frame``."""
    if src.kind == "impulse":
        return any(0 <= frame - a < IMPULSE_FRAMES for a in src.at)
    started = not src.at or frame >= src.at[0]
    return started and (src.release is None or frame < src.release)


def shot_preview(graph, path: str, plot: str | None = None, frames: list[int] | None = None) -> str:
    """The review movie of a rendered shot (its first enabled writer), with force arrows; and the
    motion plot.

    ``frames`` (default: the shot's frames that are rendered, the first run of them, with a warning
    naming those left out) must all be rendered; a ParameterError names the ones that are not."""
    import fileseq

    writers = graph.outputs()
    if not writers:
        raise ParameterError(f"{graph.shot.path}: the shot has no enabled write node")
    node = graph.nodes[writers[0]]
    asked = frames is not None
    paths = [(f, node.type.output_path(node.params, f)) for f in (frames if asked else graph.shot.frames)]
    missing = [f for f, p in paths if not os.path.exists(p)]
    if missing and (asked or len(missing) == len(paths)):
        raise ParameterError(
            f"{writers[0]}: frames {fileseq.FrameSet(missing)} are not rendered yet; run vfxmodal render first"
        )
    if missing:
        # what is rendered: the first unbroken run of frames (a movie has no gaps)
        have = [f for f, p in paths if os.path.exists(p)]
        run = [have[0]]
        for f in have[1:]:
            if f != run[-1] + 1:
                break
            run.append(f)
        left = sorted(set(graph.shot.frames) - set(run))
        log.warning(
            "%s: previewing the rendered frames %s (%s not rendered; --frames to choose)",
            writers[0],
            fileseq.FrameSet(run),
            fileseq.FrameSet(left),
        )
        paths = [(f, p) for f, p in paths if f in set(run)]
    frames = [f for f, _ in paths]
    sources = [
        s
        for name, n in graph.nodes.items()
        if n.enabled and n.type.output == "forces"
        for s in _as_list(graph.evaluate(name, graph.shot.frames[0]))
    ]

    def arrows(frame: int):
        out = []
        for src in sources:
            d = np.asarray(src.direction(frame), float)
            if acting(src, frame) and np.hypot(*d) > 0:
                out.append((np.asarray(src.point(frame), float), d / np.hypot(*d)))
        return out

    write_movie(paths, path, graph.shot.fps, arrows)
    if plot:
        motion_plot(graph, plot, frames)
    return path


def _as_list(v):
    return v if isinstance(v, list) else [v]


def motion_plot(graph, path: str, frames: list[int] | None = None) -> str:
    """Displacement (x and y, px) at each force point over the shot's frames (or ``frames``), per
    simulate node."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vfxmodal.math.synthesis import ModalBasis

    sims = [n for n, node in graph.nodes.items() if node.enabled and node.type.op == "simulate"]
    if not sims:
        raise ParameterError(f"{graph.shot.path}: no simulate node, so no motion to plot")
    frames = list(frames) if frames is not None else graph.shot.frames
    fig, axes = plt.subplots(len(sims), 1, figsize=(9, 3.2 * len(sims)), squeeze=False)
    for ax, name in zip(axes[:, 0], sims, strict=True):
        node = graph.nodes[name]
        modes = graph.evaluate(node.inputs["modes"][0], frames[0])
        state = graph.evaluate(name, frames[0])
        basis = ModalBasis(modes)
        for up in node.inputs.get("forces", []):
            for i, src in enumerate(_as_list(graph.evaluate(up, frames[0]))):
                p0 = np.asarray(src.point(frames[0]), float)
                d = np.array([(state.q(f) @ basis.at(*np.asarray(src.point(f), float))).real for f in frames])
                label = f"{up}[{i}] at ({p0[0]:.0f}, {p0[1]:.0f})"
                ax.plot(frames, d[:, 0], label=f"{label} x")
                ax.plot(frames, d[:, 1], "--", label=f"{label} y (down)")
                for a in src.at:
                    ax.axvline(a, color="0.7", lw=0.8)
        ax.set_title(f"{name}: displacement at the force points")
        ax.set_xlabel("shot frame")
        ax.set_ylabel("px")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def sequence_preview(pattern: str, path: str, fps: float | None) -> str:
    """The review movie of any EXR sequence (frame numbers from the file names)."""
    from vfxmodal.io.sequence import files_on_disk

    seq = files_on_disk(pattern)
    if seq is None:
        raise ParameterError(f"{pattern}: no files on disk match this pattern")
    frames = [(int(f), seq.frame(f)) for f in seq.frameSet()]
    if fps is None:
        import OpenEXR

        fr = OpenEXR.File(frames[0][1], header_only=True).header().get("framesPerSecond")
        if fr is None:
            raise ParameterError(f"{frames[0][1]}: no framesPerSecond in the header; pass --fps")
        fps = float(fr[0] / fr[1]) if isinstance(fr, np.ndarray) else float(fr)
    return write_movie(frames, path, fps)
