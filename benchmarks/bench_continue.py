"""How far the basis predicts a real plate: ``python benchmarks/bench_continue.py [FOOTAGE]``.

The real 64 Hz tuning fork at 1000 fps rings down freely over its 3336 frames. The modes are measured
on the first half (frames 1–1668) and the plate's motion continued from that half alone
(``plate_motion`` past its last analysed frame: each mode rings on at its frequency and damping).
Against what the second half really does — the same shapes' coordinates read from a bank of the whole
clip — over the held-out 1.67 s: the predicted and measured amplitude (RMS of the coordinate over
each 0.1 s), their correlation, and the rendered tines (``warp`` of the rest frame by the predicted
motion) against the real frames on the tines' box (PSNR, every 8th frame).

FOOTAGE defaults to ../shared/data/real beside the checkout.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vfxmodal.analysis import bank_filter
from vfxmodal.graph.shot import build_shot
from vfxmodal.math.colour import linear_to_srgb
from vfxmodal.math.plate_motion import filtered_shapes, plate_coordinates

CLIP = "tuningfork_64hz_1000fps.mp4"
HALF, LAST = 1668, 3336
TINES = (40, 220, 240, 400)  # y0, y1, x0, x1 of the tines' box in the plate


def _graph(path: str, plate_frames: str, folder: Path):
    nodes = {
        "plate": {"op": "read", "params": {"path": path, "fps": 1000, "offset": 1000}},
        "flow": {"op": "flow", "inputs": {"plate": "plate"}, "params": {"plate_frames": plate_frames}},
        "bank": {"op": "mode_bank", "inputs": {"flow": "flow"}},
        "select": {"op": "selector", "inputs": {"bank": "bank"}, "params": {"fmin": 20, "count": 1}},
        "motion": {"op": "plate_motion", "inputs": {"bank": "bank", "modes": "select", "plate": "plate"}},
        "warp": {"op": "warp", "inputs": {"image": "plate", "modes": "select", "state": "motion"}},
    }
    doc = {"vfxmodal": 1, "shot": "continue", "frames": f"1001-{1000 + LAST}", "fps": 24, "nodes": nodes}
    return build_shot(doc, folder=folder, cache_dir=folder / "cache")


def main() -> None:
    footage = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "shared/data/real")
    path = str(footage / CLIP)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        fit = _graph(path, f"1-{HALF}", Path(tmp))
        whole = _graph(path, f"1-{LAST}", Path(tmp))
        modes = fit.evaluate("select", 1001)
        predicted = fit.evaluate("motion", 1001)
        bank = whole.evaluate("bank", 1001)
        print(
            f"analyses: {time.perf_counter() - t0:.0f} s; modes of the first half: "
            + ", ".join(f"{m.frequency:.3f} Hz (damping {m.damping:.2g})" for m in modes.modes)
        )
        shapes = filtered_shapes(modes.stacked(), bank_filter(bank).apply)
        q, offset = plate_coordinates(
            bank.volume, bank.weights, shapes, modes.frequencies, np.array([m.damping for m in modes.modes]), 1000.0
        )
        measured = (q + offset)[HALF:LAST, 0].real
        ours = np.array([predicted.q(1000 + f)[0].real for f in range(HALF + 1, LAST + 1)])
        m0, o0 = measured - measured.mean(), ours - ours.mean()
        win = 100  # 0.1 s
        rms_m = np.sqrt([np.mean(m0[i : i + win] ** 2) for i in range(0, len(m0) - win + 1, win)])
        rms_o = np.sqrt([np.mean(o0[i : i + win] ** 2) for i in range(0, len(o0) - win + 1, win)])
        ratio = rms_o / rms_m
        corr = float(np.corrcoef(m0, o0)[0, 1])
        print(
            f"held-out 1.67 s: predicted / measured amplitude per 0.1 s: {ratio.min():.3f}-{ratio.max():.3f} "
            f"(mean {ratio.mean():.3f}); whole: {np.sqrt(np.mean(o0**2) / np.mean(m0**2)):.3f}; correlation {corr:.3f}"
        )
        plate = fit.evaluate("plate", 1001)
        y0, y1, x0, x1 = TINES
        psnr = []
        for f in range(HALF + 1, LAST + 1, 8):
            rendered = np.clip(linear_to_srgb(fit.evaluate("warp", 1000 + f).rgba[y0:y1, x0:x1, :3]), 0, 1)
            real = plate.plate().read_rgb(f)[y0:y1, x0:x1]
            psnr.append(10 * np.log10(1 / max(float(((rendered - real) ** 2).mean()), 1e-12)))
        print(
            f"rendered tines vs the real frames over the held-out half: PSNR worst {min(psnr):.1f} dB, "
            f"median {np.median(psnr):.1f} dB ({len(psnr)} frames)"
        )


if __name__ == "__main__":
    main()
