"""Rendering a shot's frames: one progress line per frame, parallel EXR writes, failures collected.

A render is idempotent and chunkable (``frames`` may be any subset of the shot): every frame is
written atomically, frames already on disk can be skipped, and a failed frame does not stop the
others; the failed frames come back as a re-runnable frame range.
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field

import fileseq

from vfxmodal.errors import ParameterError, VfxmodalError
from vfxmodal.graph.engine import Graph
from vfxmodal.progress import Progress

log = logging.getLogger("vfxmodal")


@dataclass
class RenderResult:
    """What a render did: files written, frames skipped, and failed frames with their errors."""

    written: list[str] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)
    #: the exception of each failed frame (its traceback is printed with --debug)
    errors: dict[int, BaseException] = field(default_factory=dict)

    @property
    def failed_range(self) -> str:
        """The failed frames as a frame range (``1005-1007,1010``) to pass to ``--frames``."""
        return str(fileseq.FrameSet(sorted(self.failed))) if self.failed else ""


def render(
    graph: Graph, frames: list[int] | None = None, *, skip_existing: bool = False, writer_threads: int = 2
) -> RenderResult:
    """Evaluate every writer of the shot at each frame and write the files.

    Parameters
    ----------
    graph : Graph
    frames : list of int, optional
        Frames to render (default: the shot's); must lie within the shot's range.
    skip_existing : bool
        Leave frames whose files all exist (complete, since writes are atomic).
    writer_threads : int
        Frames written in parallel while the next ones are computed.
    """
    shot = graph.shot
    frames = shot.frames if frames is None else frames
    outside = [f for f in frames if not shot.frames[0] <= f <= shot.frames[-1]]
    if outside:
        raise ParameterError(
            f"--frames: {fileseq.FrameSet(outside)} outside the shot's frames {shot.frames[0]}-{shot.frames[-1]}"
        )
    outputs = graph.outputs()
    if not outputs:
        raise ParameterError(f"{shot.path}: the shot has no enabled write node; nothing to render")
    # the analysis and the simulation once, up front: an error there is an error of every frame
    for name in graph.shot_level():
        graph.evaluate(name, frames[0])
    with _frame_threads(writer_threads):
        return _render_frames(graph, frames, outputs, skip_existing, writer_threads)


@contextmanager
def _frame_threads(writer_threads: int):
    """While frames are written on ``writer_threads`` threads, the per-frame kernels (numba's synthesis and
    warp, OpenCV's inpainting) use the other cores only: on 2 cores, numba's threads and the EXR writers oversubscribed
    them (a render of the demo took 1.4x as long). Results do not depend
    on the thread count."""
    import cv2
    import numba

    from vfxmodal.math.pyramid import CORES

    threads = max(1, CORES - max(1, writer_threads))
    before, before_cv = numba.get_num_threads(), cv2.getNumThreads()
    numba.set_num_threads(min(before, threads))
    cv2.setNumThreads(threads)  # OpenCV's inpainting and resampling too
    try:
        yield
    finally:
        numba.set_num_threads(before)
        cv2.setNumThreads(before_cv)


def _render_frames(graph: Graph, frames: list[int], outputs: list[str], skip_existing: bool, writer_threads: int):
    shot = graph.shot
    result = RenderResult()
    pending: deque = deque()
    total = len(frames)
    # one progress line every few seconds (a line per frame would be 180 for the demo); each frame's
    # files at debug level
    progress = Progress("render", total)

    def finish(item) -> None:
        frame, index, futures, start = item
        paths = []
        try:
            for fut in futures:
                paths.append(fut.result())
        except Exception as exc:  # a full disk, a bad EXR attribute: this frame fails, the others go on
            result.failed[frame] = f"{shot.label}: frame {frame}: writing failed: {type(exc).__name__}: {exc}"
            result.errors[frame] = exc
            log.error("frame %d (%d/%d): FAILED: writing: %s", frame, index, total, exc)
            progress.step()
            return
        result.written += paths
        log.debug(
            "frame %d (%d/%d): wrote %s (%.2f s)", frame, index, total, ", ".join(paths), time.perf_counter() - start
        )
        progress.step()

    with ThreadPoolExecutor(max_workers=max(1, writer_threads)) as pool:
        for index, frame in enumerate(frames, 1):
            start = time.perf_counter()
            todo = []
            for name in outputs:
                node = graph.nodes[name]
                path = node.type.output_path(node.params, frame)
                if not (skip_existing and path and os.path.exists(path)):
                    todo.append(name)
            if not todo:
                result.skipped.append(frame)
                log.debug("frame %d (%d/%d): exists, skipped", frame, index, total)
                progress.step()
                continue
            try:
                jobs = [graph.evaluate(name, frame) for name in todo]
            except Exception as exc:  # NodeError names the node; anything else is still this frame's
                message = str(exc) if isinstance(exc, VfxmodalError) else f"{type(exc).__name__}: {exc}"
                result.failed[frame] = message
                result.errors[frame] = exc
                log.error("frame %d (%d/%d): FAILED: %s", frame, index, total, message)
                progress.step()
                continue
            pending.append((frame, index, [pool.submit(job.run) for job in jobs], start))
            while len(pending) > 2 * max(1, writer_threads):
                finish(pending.popleft())
        while pending:
            finish(pending.popleft())
    return result
