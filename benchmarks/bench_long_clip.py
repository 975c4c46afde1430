"""A clip of the Ukulele's size, in bounded memory: ``python benchmarks/bench_long_clip.py [--dask-workers 2]``.

Writes a 12,418-frame 432×576 H.264 clip of a bar kicked at random (1000 fps, modes at 80, 230 and
410 Hz),
then runs ``vfxmodal modes`` on it as a user would (a separate process) and reports the wall time and
the peak resident memory of the whole process tree (psutil, sampled every 0.2 s), single-process and,
with ``--dask-workers N``, on a local Dask cluster (the client and its workers together).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from vfxmodal.io.synthetic_plates import write_video
from vfxmodal.math.synthetic import bar_scene

FRAMES, W, H, FPS = 12_418, 432, 576, 1000.0
MODES = [(80.0, 0.01, 0.8), (230.0, 0.01, 0.4), (410.0, 0.005, 0.3)]


def run(cmd: list[str]) -> tuple[float, float, int]:
    """Wall seconds, peak RSS of the process tree (bytes), exit status."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    root, peak = psutil.Process(proc.pid), 0
    while proc.poll() is None:
        try:
            tree = [root, *root.children(recursive=True)]
            peak = max(peak, sum(p.memory_info().rss for p in tree if p.is_running()))
        except psutil.Error:
            pass
        time.sleep(0.2)
    err = proc.stderr.read()
    if proc.returncode:
        print(err[-2000:], file=sys.stderr)
    return time.perf_counter() - t0, peak, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dask-workers", type=int, default=0, help="also run on a local Dask cluster of N workers")
    parser.add_argument("--keep", metavar="DIR", help="write the clip into DIR (reused if there)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        clip = folder / "long.mp4"
        if not clip.exists():
            t = time.perf_counter()
            # kicked at random all along (a single tap would ring for 0.5 s of the 12.4 s and leave
            # the rest still: the first run of this benchmark did that, and picked two codec lines)
            scene = bar_scene(width=W, height=H, frames=FRAMES, fps=FPS, modes=MODES, excitation="kicks")
            write_video(clip, scene, "h264-crf20")
            print(
                f"clip         {clip}: {FRAMES} frames {W}x{H} at {FPS:g} fps ({time.perf_counter() - t:.0f} s to make)"
            )
        base = [sys.executable, "-m", "vfxmodal", "-q", "modes", str(clip), "--fps", str(FPS), "--count", "3"]
        rows = [("single process", run([*base, "-o", str(folder / "m1.exr")]))]
        if args.dask_workers:
            rows.append(
                (
                    f"{args.dask_workers} Dask workers",
                    run([*base, "--dask-workers", str(args.dask_workers), "-o", str(folder / "m2.exr")]),
                )
            )
        print(f"{'':16} {'wall':>8} {'peak RSS':>10}  status")
        for name, (wall, rss, rc) in rows:
            print(f"{name:16} {wall:7.0f}s {rss / 2**30:9.2f}G  {rc}")
        from vfxmodal.io.modefile import read_modes

        for name in ("m1.exr", "m2.exr"):
            if (folder / name).exists():
                found = ", ".join(f"{m.frequency:.2f}" for m in read_modes(folder / name).modes)
                print(f"{name}: modes at {found} Hz (the bar's: {', '.join(f'{f:g}' for f, _, _ in MODES)})")


if __name__ == "__main__":
    main()
