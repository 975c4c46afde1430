"""Synthetic ground truth written as plates: lossy video (MPEG-4 or H.264 at a chosen quality), an
8-bit PNG sequence with its mask, and the demo's robot sprite.

The scenes themselves are drawn in :mod:`vfxmodal.math.synthetic` (arrays only); this module is
where they become files.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from vfxmodal.math.synthetic import SyntheticScene


def write_video(path: str | os.PathLike, scene: SyntheticScene, quality: str = "mp4v") -> str:
    """Encode the scene as lossy video (the compression real footage has).

    ``quality`` is an OpenCV fourcc (``"mp4v"``: MPEG-4 part 2, 12-frame GOP) or ``"h264-crfN"``:
    H.264 through PyAV's libx264 at constant rate factor N (18 is visually lossless, 23 is x264's
    default and a phone's or a web delivery's typical quality).
    """
    path = os.fspath(path)
    if quality.startswith("h264-crf"):
        return _write_h264(path, scene, int(quality[len("h264-crf") :]))
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*quality), scene.fps, (scene.width, scene.height))
    if not writer.isOpened():
        raise RuntimeError(f"{path}: OpenCV cannot encode {quality!r} video here")
    try:
        for t in range(scene.frames):
            writer.write(cv2.cvtColor(scene.render_u8(t), cv2.COLOR_RGB2BGR))
    finally:
        writer.release()
    return path


def _write_h264(path: str, scene: SyntheticScene, crf: int) -> str:
    import av

    with av.open(path, "w") as container:
        stream = container.add_stream("libx264", rate=int(round(scene.fps)))
        stream.width, stream.height, stream.pix_fmt = scene.width, scene.height, "yuv420p"
        stream.options = {"crf": str(crf), "preset": "medium"}
        for t in range(scene.frames):
            frame = av.VideoFrame.from_ndarray(scene.render_u8(t), format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return path


def write_sequence(folder: str | os.PathLike, scene: SyntheticScene, name: str = "plate", first: int = 1001) -> str:
    """Write the scene as an 8-bit PNG sequence ``name.####.png`` and a ``mask.png``; returns the pattern."""
    folder = os.fspath(folder)
    os.makedirs(folder, exist_ok=True)
    for t in range(scene.frames):
        cv2.imwrite(
            os.path.join(folder, f"{name}.{first + t:04d}.png"), cv2.cvtColor(scene.render_u8(t), cv2.COLOR_RGB2BGR)
        )
    cv2.imwrite(os.path.join(folder, "mask.png"), (scene.mask > 0.5).astype(np.uint8) * 255)
    return os.path.join(folder, f"{name}.####.png")


def robot_sprite(path: str | os.PathLike, size: int = 36) -> str:
    """Draw a small wheeled robot as an RGBA PNG (premultiplied on load), its wheels' contact at the
    middle of the bottom edge; returns the path."""
    img = np.zeros((size, size, 4), np.uint8)
    body = (70, 70, 210, 255)  # BGR + alpha: a red body
    cv2.rectangle(img, (6, 6), (size - 7, size - 12), body, -1, cv2.LINE_AA)
    cv2.rectangle(img, (10, 10), (size - 11, 16), (240, 240, 120, 255), -1, cv2.LINE_AA)  # visor
    cv2.line(img, (size // 2, 6), (size // 2, 1), (200, 200, 200, 255), 2, cv2.LINE_AA)  # antenna
    for cx in (11, size - 12):
        cv2.circle(img, (cx, size - 7), 6, (40, 40, 40, 255), -1, cv2.LINE_AA)
    cv2.imwrite(os.fspath(path), img)
    return os.fspath(path)
