"""Render throughput at 720p: ``python benchmarks/bench_render.py``.

For 6 and 34 modes (smooth random complex shapes over the whole 1280x720 frame, so every pixel
moves): synthesis D(t) = Σ Re{φq} as a render computes it (eight frames per pass over the basis),
against a plain numpy product of the pixel-major basis with one state per frame, and the forward
warp per frame, then a whole render through the
graph (simulate → warp → write RGBA half + forward.u/v + holes float, ZIP) against the EXR writer's
own speed on the same channels and compression, all in this process.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from vfxmodal.graph.render_loop import render
from vfxmodal.graph.shot import load_shot
from vfxmodal.io.exr import exr_channels, write_exr
from vfxmodal.io.modefile import write_modes
from vfxmodal.math.synthesis import LANES, ModalBasis, Motion, forward_warp
from vfxmodal.math.synthetic import smooth_modes

H, W, FRAMES = 720, 1280, 24

SHOT = """\
vfxmodal: 1
shot: bench
frames: 1001-{last}
fps: 24
nodes:
  plate: {{op: read, params: {{path: plate.####.png, fps: 24}}}}
  modes: {{op: modes, params: {{path: modes.exr}}}}
  poke: {{op: force_track, params: {{kind: impulse, point: [640, 360], strength: 40, at: 1001}}}}
  sim: {{op: simulate, inputs: {{modes: modes, forces: [poke]}}}}
  warp: {{op: warp, inputs: {{image: plate, modes: modes, state: sim}}}}
  out: {{op: write, inputs: {{image: warp}}, params: {{path: out/b.####.exr}}}}
"""


class _Trajectory:
    """Random modal states at frames 0..FRAMES-1 (what Motion reads of a simulation)."""

    def __init__(self, qs: np.ndarray) -> None:
        self.qs, self.frames = qs, list(range(len(qs)))

    def q(self, frame: int) -> np.ndarray:
        return self.qs[frame]


def main() -> None:
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:H, 0:W].astype(np.float32)
    rest = np.dstack([0.5 + 0.4 * np.sin(x / 7) * np.cos(y / 9)] * 3 + [np.ones((H, W))]).astype(np.float32)
    for k in (6, 34):
        modeset = smooth_modes(k, (H, W), rng, twist=0.2)
        basis = ModalBasis(modeset)
        qs = (rng.standard_normal((FRAMES, k)) + 1j * rng.standard_normal((FRAMES, k))) * 0.5
        traj = _Trajectory(qs)
        # the baseline: a plain numpy product of the pixel-major basis with one state per frame
        flat = modeset.stacked().reshape(k, -1)
        matrix = np.ascontiguousarray(np.concatenate([flat.real, flat.imag]).T, np.float32)
        forward_warp(rest, basis.displacement(qs[0]))  # warm-up (compiled kernels load)
        plain = 0.0
        for q in qs:
            t0 = time.perf_counter()
            (matrix @ np.concatenate([q.real, -q.imag]).astype(np.float32)).reshape(H, W, 2)
            plain += time.perf_counter() - t0
        for _lap in range(2):  # the first lap warms the threads and the allocator up; the second counts
            synth = warp = 0.0
            motion = Motion(basis, traj)
            for f in traj.frames:  # frame by frame, as a render does (8 frames per pass over the basis)
                t0 = time.perf_counter()
                d = motion.at(f)
                t1 = time.perf_counter()
                forward_warp(rest, d)
                synth += t1 - t0
                warp += time.perf_counter() - t1
        plain, synth, warp = plain / FRAMES, synth / FRAMES, warp / FRAMES
        print(f"\n{k} modes, {W}x{H}:")
        print(f"  numpy, one state per product (baseline)    {1000 * plain:6.1f} ms/frame")
        print(
            f"  D(t) = Σ Re{{φq}}, {LANES} frames per pass       {1000 * synth:6.1f} ms/frame "
            f"({plain / synth:.1f}x the baseline; basis {basis.nbytes / 1e6:.0f} MB)"
        )
        print(f"  forward warp (z-splat + bilinear sample)   {1000 * warp:6.1f} ms/frame")
        print(f"  synthesis + warp                           {1 / (synth + warp):6.1f} frames/s (target >= 60)")

        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            cv2.imwrite(str(root / "plate.0001.png"), (rest[:, :, :3] * 255).astype(np.uint8))
            write_modes(root / "modes.exr", modeset)
            (root / "shot.yaml").write_text(SHOT.format(last=1000 + FRAMES))
            graph = load_shot(root / "shot.yaml", cache_dir=root / "cache")
            for name in graph.shot_level():  # the simulation, outside the timing of frames
                graph.evaluate(name, 1001)
            t0 = time.perf_counter()
            result = render(graph)
            whole = (time.perf_counter() - t0) / FRAMES
            img = graph.evaluate("warp", 1010)
            chans = exr_channels(img.rgba, img.layers, half=True)
            t0 = time.perf_counter()
            for i in range(FRAMES):
                write_exr(str(root / f"w.{i:04d}.exr"), chans, {"owner": "vfxmodal"}, "zip")
            writer = (time.perf_counter() - t0) / FRAMES
            assert len(result.written) == FRAMES
        print(f"  EXR writer alone (RGBA half + 3 float, ZIP)  {1000 * writer:6.1f} ms/frame")
        print(
            f"  whole render (graph, 2 parallel writes)    {1000 * whole:6.1f} ms/frame -> "
            f"{writer / whole:.2f} of the writer's speed (target >= 0.7)"
        )


if __name__ == "__main__":
    main()
