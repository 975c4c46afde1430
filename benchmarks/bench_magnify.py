"""Magnifying a plate's own motion: ``python benchmarks/bench_magnify.py``.

Synthetic ground truth with known motion (the demo bar struck once, 2.5/6.5/11 Hz, and the bar kicked
at random in three modes of 1:0.3:0.15 amplitude), written as an 8-bit PNG sequence. The truth's
magnified plate is the same scene rendered with every modal coordinate × α (the same texture, the
same sensor noise). Against it, at α = 10 and 30, in this one run:

* ours: ``plate_motion`` (gain α) → ``warp`` over the live plate (the shot graph as a user runs it);
* phase-based (Eulerian) magnification (Wadhwa, Rubinstein, Durand & Freeman 2013), the usual tool:
  pyrtools' complex steerable pyramid (height 4, 4 orientations) of each frame's luma, each
  coefficient's phase change since the rest frame multiplied by α, collapsed. No temporal band-pass
  (the truth magnifies all of the motion) and no phase denoising.

PSNR on the luma (sRGB, [0, 1]) over the box the magnified object sweeps (its mask at rest grown by
the truth's largest magnified displacement), worst frame and median over every 4th frame.
"""

from __future__ import annotations

import copy
import tempfile
import time
from pathlib import Path

import numpy as np

from vfxmodal.graph.shot import build_shot
from vfxmodal.io.synthetic_plates import write_sequence
from vfxmodal.math.colour import linear_to_srgb
from vfxmodal.math.synthetic import ambient_bar_scene, demo_scene

LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)
ALPHAS = (10, 30)


def _graph(pattern: str, folder: Path, fps: float, frames: int, gain: float):
    nodes = {
        "plate": {"op": "read", "params": {"path": pattern, "fps": fps}},
        "flow": {"op": "flow", "inputs": {"plate": "plate"}, "params": {"mask": str(folder / "mask.png")}},
        "bank": {"op": "mode_bank", "inputs": {"flow": "flow"}},
        "select": {"op": "selector", "inputs": {"bank": "bank"}, "params": {"count": 3}},
        "motion": {
            "op": "plate_motion",
            "inputs": {"bank": "bank", "modes": "select", "plate": "plate"},
            "params": {"gain": gain},
        },
        "warp": {"op": "warp", "inputs": {"image": "plate", "modes": "select", "state": "motion"}},
    }
    doc = {"vfxmodal": 1, "shot": "magnify", "frames": f"1001-{1000 + frames}", "fps": fps, "nodes": nodes}
    return build_shot(doc, folder=folder, cache_dir=folder / "cache")


def _eulerian(frames: list[np.ndarray], alpha: float) -> list[np.ndarray]:
    """Phase-based magnification of luma frames against the first: every coefficient's phase change × α."""
    import pyrtools as pt

    ref = pt.pyramids.SteerablePyramidFreq(frames[0], height=4, order=3, is_complex=True)
    out = []
    for img in frames:
        pyr = pt.pyramids.SteerablePyramidFreq(img, height=4, order=3, is_complex=True)
        for key, c in pyr.pyr_coeffs.items():
            if isinstance(key, tuple):
                dphi = np.angle(c * np.conj(ref.pyr_coeffs[key]))
                pyr.pyr_coeffs[key] = c * np.exp(1j * (alpha - 1) * dphi)
        out.append(np.real(pyr.recon_pyr()))
    return out


def _psnr(a: np.ndarray, b: np.ndarray, box) -> float:
    y0, y1, x0, x1 = box
    mse = float(((a[y0:y1, x0:x1] - b[y0:y1, x0:x1]) ** 2).mean())
    return 10 * np.log10(1 / max(mse, 1e-12))


def run(name: str, scene, root: Path) -> list[str]:
    folder = root / name
    pattern = write_sequence(folder, scene)
    step = range(0, scene.frames, 4)
    plate = [scene.render_u8(t).astype(np.float32) / 255 @ LUMA for t in step]
    rows = []
    for alpha in ALPHAS:
        truth_scene = copy.copy(scene)
        truth_scene.q = scene.q * alpha
        truth = [truth_scene.render_u8(t).astype(np.float32) / 255 @ LUMA for t in step]
        reach = float(np.abs(np.tensordot(truth_scene.q, truth_scene.shapes, axes=1)).max())
        ys, xs = np.nonzero(scene.mask > 0.5)
        r = int(np.ceil(reach)) + 2
        box = (max(0, ys.min() - r), ys.max() + r + 1, max(0, xs.min() - r), xs.max() + r + 1)
        t0 = time.perf_counter()
        graph = _graph(pattern, folder, scene.fps, scene.frames, alpha)
        ours = []
        for t in step:
            rgba = graph.evaluate("warp", 1001 + t).rgba
            ours.append(np.clip(linear_to_srgb(rgba[:, :, :3]), 0, 1) @ LUMA)
        t_ours = time.perf_counter() - t0
        t0 = time.perf_counter()
        euler = _eulerian(plate, alpha)
        t_euler = time.perf_counter() - t0
        p_ours = [_psnr(o, g, box) for o, g in zip(ours, truth, strict=True)]
        p_euler = [_psnr(e, g, box) for e, g in zip(euler, truth, strict=True)]
        p_plate = [_psnr(p, g, box) for p, g in zip(plate, truth, strict=True)]
        rows.append(
            f"| {name} | ×{alpha} | {min(p_ours):.1f} / {np.median(p_ours):.1f} | "
            f"{min(p_euler):.1f} / {np.median(p_euler):.1f} | {min(p_plate):.1f} / {np.median(p_plate):.1f} | "
            f"{t_ours:.1f} s / {t_euler:.1f} s |"
        )
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    print(
        "| scene | α | ours: worst / median dB | phase-based: worst / median dB | the plate unmagnified "
        "| time ours / phase |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        run("struck bar", demo_scene(), root)
        run("kicked bar", ambient_bar_scene(), root)


if __name__ == "__main__":
    main()
