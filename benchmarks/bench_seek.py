"""Random access into a video: ``python benchmarks/bench_seek.py``.

Writes 1000-frame 640x360 H.264 videos with keyframes every 1, 12 and 250 frames (intra-only, a
broadcast GOP, x264's default), then times, in this process and on the same files:

* one frame's decode (the median of sequential reads),
* the ``frame`` node at the last frame of a clip already open (as in a render: seek to the keyframe
  before frame 1000 and decode from there),
* the same from scratch (a new graph: opening and validating the video first),
* the baseline this replaces: decoding every frame up to the last one (OpenCV ``grab``).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import av
import cv2
import numpy as np

from vfxmodal.graph.kinds import Clip
from vfxmodal.testing import NodeHarness

FRAMES, W, H = 1000, 640, 360


def write(path: Path, gop: int) -> None:
    rng = np.random.default_rng(0)
    base = (rng.random((H, W, 3)) * 255).astype(np.uint8)
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=25, options={"crf": "20", "g": str(gop), "keyint_min": str(gop)})
        stream.width, stream.height, stream.pix_fmt = W, H, "yuv420p"
        for i in range(FRAMES):
            img = np.roll(base, i, axis=1)
            cv2.putText(img, str(i + 1), (20, 60), cv2.FONT_HERSHEY_SIMPLEX, 2, (255, 255, 255), 3)
            for pk in stream.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                out.mux(pk)
        for pk in stream.encode():
            out.mux(pk)


def timed(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        head = ("keyframe every", "one decode", "node @1000 open", "from scratch", "decode to 1000", "open/one")
        print(" ".join(f"{h:>16}" for h in head))
        for gop in (1, 12, 250):
            path = Path(tmp) / f"gop{gop}.mp4"
            write(path, gop)
            clip = Clip(str(path), 25.0, 0, "srgb")
            plate = clip.plate()
            t = []
            for n in range(1, 101):
                s = time.perf_counter()
                plate._read_video_frame(n)
                t.append(time.perf_counter() - s)
            one = statistics.median(t)
            h = NodeHarness("frame", inputs={"plate": clip}, frames=(1, 1000))

            def node_open(h=h):
                h.graph.frame_memory = type(h.graph.frame_memory)(0)  # forget the frame, keep the open clip
                h.evaluate(1)  # somewhere else in the clip first
                s = time.perf_counter()
                h.graph.evaluate(h.name, 1000)
                return time.perf_counter() - s

            def node_scratch(path=path):
                img = NodeHarness("frame", inputs={"plate": Clip(str(path), 25.0, 0, "srgb")}, frames=(1000, 1000))
                assert img.evaluate(1000).rgba.shape == (H, W, 4)

            def baseline(path=path):
                cap = cv2.VideoCapture(str(path))
                for _ in range(FRAMES - 1):
                    cap.grab()
                ok, _ = cap.read()
                cap.release()
                assert ok

            opened = min(node_open() for _ in range(3))
            scratch = timed(node_scratch)
            base = timed(baseline, 1)
            row = (f"{gop}", f"{1000 * one:.2f} ms", f"{1000 * opened:.1f} ms", f"{1000 * scratch:.0f} ms")
            row += (f"{1000 * base:.0f} ms", f"{opened / one:.1f}x")
            print(" ".join(f"{c:>16}" for c in row))


if __name__ == "__main__":
    main()
