"""Benchmarks of the analysis: run with ``python benchmarks/bench_extract.py [--fork]``.

1. Extraction of a Wireman-sized synthetic clip (349 frames, 720x1280, 60 fps, MPEG-4), stage by
   stage (read → flow → filter → spectrum → selection/shapes), against the 60 s target.
2. Our batched complex64 pyramid against pyrtools' SteerablePyramidFreq(is_complex=True) on the
   same 720p frames, in the same process (target: ≥ 5x).
3. With ``--fork``: the full 3336-frame 64 Hz fork clip, wall time and peak RSS (target < 4 GB).

Figures drift ±30 % on shared machines: compare ratios from one run.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vfxmodal import Plate, compute_mode_bank, extract_shapes, select_peaks
from vfxmodal.math.pyramid import SteerablePyramid
from vfxmodal.math.synthetic import bar_scene, write_video

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"


def wireman(folder: str) -> tuple[str, object]:
    scene = bar_scene(
        width=1280,
        height=720,
        frames=349,
        fps=60.0,
        modes=[(5.0, 0.02, 0.9), (9.5, 0.015, 0.6), (14.0, 0.01, 0.5), (19.5, 0.01, 0.4)],
    )
    t = time.perf_counter()
    path = write_video(os.path.join(folder, "wireman.mp4"), scene)
    print(f"rendered and encoded the synthetic clip in {time.perf_counter() - t:.1f} s (not timed below)")
    return path, scene


def bench_extraction(path: str, scene) -> None:
    t0 = time.perf_counter()
    plate = Plate(path, fps=60.0)
    bank = compute_mode_bank(plate, mask=scene.mask)
    t1 = time.perf_counter()
    peaks = select_peaks(bank, count=4)
    t2 = time.perf_counter()
    modes = extract_shapes(bank, peaks)
    t3 = time.perf_counter()
    total = t3 - t0
    print(
        f"\nextraction of 349 frames 1280x720 (2 cores): {total:.1f} s total, target < 60 s ({60 / total:.2f}x margin)"
    )
    for k, v in bank.timings.items():
        if k == "shapes":
            continue
        print(f"  {k:<9} {v:7.2f} s   {1000 * v / plate.frames:6.1f} ms/frame")
    print(f"  {'select':<9} {t2 - t1:7.2f} s")
    print(f"  {'shapes':<9} {t3 - t2:7.2f} s")
    found = ", ".join(f"{m.frequency:.3f}" for m in modes.modes)
    print(f"  modes found: {found} Hz (true {', '.join(f'{f:g}' for f in scene.frequencies)})")


def bench_pyramid(path: str, n: int = 5) -> None:
    import pyrtools as pt

    plate = Plate(path, fps=60.0, frames=f"1-{n}")
    frames = list(plate.iter_luma())
    pyr = SteerablePyramid(frames[0].shape, levels=4)
    pyr.build(frames[0])  # warm-up (FFT plans)
    t = time.perf_counter()
    for f in frames:
        pyr.build(f)
    ours = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for f in frames:
        pt.pyramids.SteerablePyramidFreq(f.astype(np.float64), height=4, order=3, is_complex=True)
    theirs = (time.perf_counter() - t) / n
    print("\ncomplex steerable pyramid, 4 levels x 4 orientations, 1280x720, one frame:")
    print(f"  pyrtools SteerablePyramidFreq {1000 * theirs:7.1f} ms")
    print(f"  vfxmodal SteerablePyramid     {1000 * ours:7.1f} ms   -> {theirs / ours:.1f}x faster (target >= 5x)")


def bench_fork() -> None:
    clip = REAL / "tuningfork_64hz_1000fps.mp4"
    if not clip.exists():
        print(f"\n--fork: {clip} not found, skipped")
        return
    code = (
        "import resource, time; from vfxmodal import Plate, extract_modes; t=time.perf_counter(); "
        f"a=extract_modes(Plate({str(clip)!r}, fps=1000), fmin=20, count=3); "
        "print([round(m.frequency,3) for m in a.modeset.modes], round(time.perf_counter()-t,1), "
        "resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    rss_gb = int(out[-1]) / 2**20
    print(
        f"\nfull 64 Hz fork clip (3336 frames 640x420 at 1000 fps): {out[-2]} s, peak RSS {rss_gb:.2f} GB "
        f"(target < 4 GB); modes {' '.join(out[:-2])}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fork", action="store_true", help="also run the full-length 64 Hz fork clip")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path, scene = wireman(tmp)
        bench_pyramid(path)
        bench_extraction(path, scene)
    if args.fork:
        bench_fork()
    print(f"\npeak RSS of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GB")


if __name__ == "__main__":
    main()
