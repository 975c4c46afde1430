"""Benchmarks of the analysis: run with ``python benchmarks/bench_extract.py [--fork]``.

1. Our batched complex64 pyramid against pyrtools' SteerablePyramidFreq(is_complex=True) on the
   same 720p frames, in the same process (target: ≥ 5x).
2. Extraction of a Wireman-sized synthetic clip (349 frames, 720x1280, 60 fps, MPEG-4, with its
   mask, 3 modes) as a user runs it — ``vfxmodal modes`` in its own process — against the clip's
   own duration (5.8 s) and against pyrtools' pyramid alone of the same frames (issue 24: ≥ 20x);
   then stage by stage in this process.
3. With ``--fork``: the full 3336-frame 64 Hz fork clip, wall time and peak RSS (issue 24: ≤ 60 s,
   ≤ 1 GB).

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
from vfxmodal.io.synthetic_plates import write_video
from vfxmodal.math.pyramid import SteerablePyramid
from vfxmodal.math.synthetic import bar_scene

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


def bench_extraction(path: str, scene, folder: str, pyrtools_frame_s: float | None) -> None:
    """The whole process as a user runs it (``vfxmodal modes --mask --count 3``), then the same
    analysis in this process, stage by stage, for the profile."""
    import cv2

    mask = os.path.join(folder, "mask.png")
    cv2.imwrite(mask, (scene.mask > 0.5).astype(np.uint8) * 255)
    out = os.path.join(folder, "modes.exr")
    cmd = [sys.executable, "-m", "vfxmodal", "-q", "modes", path, "--fps", "60", "--mask", mask, "--count", "3"]
    t = time.perf_counter()
    subprocess.run([*cmd, "-o", out], check=True)
    whole = time.perf_counter() - t
    print(
        f"\n`vfxmodal modes --mask --count 3`, 349 frames 1280x720, whole process: {whole:.1f} s "
        f"(the clip plays in {scene.frames / 60:.1f} s)"
    )
    if pyrtools_frame_s:
        theirs = pyrtools_frame_s * scene.frames
        print(
            f"  pyrtools' pyramid alone of the same 349 frames: {theirs:.1f} s -> vfxmodal end to end is "
            f"{theirs / whole:.1f}x faster (issue 24: >= 20x)"
        )
    t0 = time.perf_counter()
    plate = Plate(path, fps=60.0)
    bank = compute_mode_bank(plate, mask=scene.mask)
    t1 = time.perf_counter()
    peaks = select_peaks(bank, count=3)
    t2 = time.perf_counter()
    modes = extract_shapes(bank, peaks)
    t3 = time.perf_counter()
    print(f"  in-process profile ({t3 - t0:.1f} s):")
    for k, v in bank.timings.items():
        if k == "shapes":
            continue
        print(f"  {k:<9} {v:7.2f} s   {1000 * v / plate.frame_count:6.1f} ms/frame")
    print(f"  {'select':<9} {t2 - t1:7.2f} s")
    print(f"  {'shapes':<9} {t3 - t2:7.2f} s")
    found = ", ".join(f"{m.frequency:.3f}" for m in modes.modes)
    print(f"  modes found: {found} Hz (true {', '.join(f'{f:g}' for f in scene.frequencies)})")


def bench_pyramid(path: str, n: int = 20) -> float | None:
    """Seconds per frame of pyrtools' pyramid (None without pyrtools), against ours."""
    try:
        import pyrtools as pt
    except ImportError:
        print("\npyrtools is not installed (pip install pyrtools): no baseline")
        return None

    plate = Plate(path, fps=60.0, frame_range=f"1-{n}")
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
    print(f"\ncomplex steerable pyramid, 4 levels x 4 orientations, 1280x720, one frame ({n} timed):")
    print(f"  pyrtools SteerablePyramidFreq {1000 * theirs:7.1f} ms")
    print(f"  vfxmodal SteerablePyramid     {1000 * ours:7.1f} ms   -> {theirs / ours:.1f}x faster (target >= 5x)")
    return theirs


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
        f"(issue 24: <= 60 s, <= 1 GB); modes {' '.join(out[:-2])}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fork", action="store_true", help="also run the full-length 64 Hz fork clip")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path, scene = wireman(tmp)
        theirs = bench_pyramid(path)
        bench_extraction(path, scene, tmp, theirs)
    if args.fork:
        bench_fork()
    print(f"\npeak RSS of this process: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GB")


if __name__ == "__main__":
    main()
