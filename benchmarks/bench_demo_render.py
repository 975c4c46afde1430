"""The whole demo render as a user runs it, against the EXR writer alone: ``python benchmarks/bench_demo_render.py``.

Makes the demo's plate and mode file once (``vfxmodal demo``, untimed), then times, alternating,
``vfxmodal render scenes/demo.yaml`` as a fresh process (start-up, plate decoding, simulation,
warp, inpaint, EXR RGBA half + vectors, ZIP, 2 writer threads: 180 frames of 480x270) and OpenEXR
alone writing the same 180 frames with the same channels and compression on 2 threads. Besides the
wall clock it reports the render's own CPU a frame: the render process's CPU time (user + system)
minus OpenEXR's alone for the same files (issue 24 asks <= 10 ms).
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import OpenEXR

from vfxmodal.io.exr import write_exr

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "demo.yaml"


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        demo = Path(tmp) / "demo"
        subprocess.run([sys.executable, "-m", "vfxmodal", "-q", "demo", str(demo)], check=True, capture_output=True)
        frames = sorted((demo / "render").glob("demo.*.exr"))
        channels = []
        for f in frames:
            ch = OpenEXR.File(str(f), separate_channels=True).channels()
            channels.append({name: c.pixels for name, c in ch.items()})
        env = dict(os.environ, DEMO=str(demo))
        renders, writes, render_cpu, write_cpu = [], [], [], []
        for run in range(3):
            out = Path(tmp) / f"r{run}"
            t, c = time.perf_counter(), _cpu(resource.RUSAGE_CHILDREN)
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "vfxmodal",
                    "-q",
                    "render",
                    str(SCENE),
                    "--cache",
                    str(Path(tmp) / "cache"),
                    "--set",
                    f"out.path={out}/demo.####.exr",
                ],
                check=True,
                env=env,
            )
            renders.append(time.perf_counter() - t)
            render_cpu.append(_cpu(resource.RUSAGE_CHILDREN) - c)
            folder = Path(tmp) / f"w{run}"
            folder.mkdir()
            t, c = time.perf_counter(), _cpu(resource.RUSAGE_SELF)
            with ThreadPoolExecutor(2) as pool:
                list(
                    pool.map(
                        lambda i, folder=folder: write_exr(str(folder / f"w.{i:04d}.exr"), channels[i], {}, "zip"),
                        range(len(channels)),
                    )
                )
            writes.append(time.perf_counter() - t)
            write_cpu.append(_cpu(resource.RUSAGE_SELF) - c)
        r, w = statistics.median(renders), statistics.median(writes)
        print(f"frames                         {len(frames)} of 480x270")
        print(f"vfxmodal render (whole process) {r:.2f} s  (runs: {', '.join(f'{x:.2f}' for x in renders)})")
        print(f"OpenEXR alone, 2 threads        {w:.2f} s  (runs: {', '.join(f'{x:.2f}' for x in writes)})")
        print(f"render at {w / r:.2f} of the writer's speed (issue 12 asks >= 0.85)")
        rc, wc = statistics.median(render_cpu), statistics.median(write_cpu)
        own = 1000 * (rc - wc) / len(frames)
        print(f"CPU: render {rc:.2f} s, OpenEXR alone {wc:.2f} s")
        print(f"the render's own CPU {own:.1f} ms a frame (issue 24: <= 10)")


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


if __name__ == "__main__":
    main()
