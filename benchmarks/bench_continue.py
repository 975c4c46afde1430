"""How far the basis predicts a real plate: ``python benchmarks/bench_continue.py [FOOTAGE]``.

Two real clips that ring down freely: the 64 Hz tuning fork at 1000 fps (3336 frames) and the
guitar's three strings at 600 fps (300 frames). The modes are measured on the first half and the
plate's motion continued from that half alone (``plate_motion`` past its last analysed frame: each
mode rings on at its frequency and damping). Against what the second half really does — the same
shapes' coordinates read from a bank of the whole clip — over the held-out half: each mode's predicted
and measured amplitude (RMS of the coordinate over each 0.1 s, or 0.05 s on the guitar), their
correlation, and the render (``warp`` of the rest frame by the predicted motion) against the real
frames on the object's box (PSNR, every 8th frame).

FOOTAGE defaults to ../shared/data/real beside the checkout.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vfxmodal.analysis import filmed_motion
from vfxmodal.graph.shot import build_shot
from vfxmodal.math.colour import linear_to_srgb

#: clip, capture rate, frames, the selector's parameters, the object's box (y0, y1, x0, x1), window (s)
CASES = {
    "fork": ("tuningfork_64hz_1000fps.mp4", 1000.0, 3336, {"fmin": 20, "count": 1}, (40, 220, 240, 400), 0.1),
    "guitar": ("guitar.mp4", 600.0, 300, {"freqs": "76-86,103-114,137-149"}, (0, 192, 0, 432), 0.05),
}


def _graph(path: str, fps: float, last: int, plate_frames: str, select: dict, folder: Path):
    nodes = {
        "plate": {"op": "read", "params": {"path": path, "fps": fps, "offset": 1000}},
        "flow": {"op": "flow", "inputs": {"plate": "plate"}, "params": {"plate_frames": plate_frames}},
        "bank": {"op": "mode_bank", "inputs": {"flow": "flow"}},
        "select": {"op": "selector", "inputs": {"bank": "bank"}, "params": select},
        "motion": {"op": "plate_motion", "inputs": {"bank": "bank", "modes": "select", "plate": "plate"}},
        "warp": {"op": "warp", "inputs": {"image": "plate", "modes": "select", "state": "motion"}},
    }
    doc = {"vfxmodal": 1, "shot": "continue", "frames": f"1001-{1000 + last}", "fps": 24, "nodes": nodes}
    return build_shot(doc, folder=folder, cache_dir=folder / "cache")


def run(name: str, footage: Path, tmp: Path) -> None:
    clip, fps, last, select, box, window = CASES[name]
    half = last // 2
    path = str(footage / clip)
    t0 = time.perf_counter()
    fit = _graph(path, fps, last, f"1-{half}", select, tmp)
    whole = _graph(path, fps, last, f"1-{last}", select, tmp)
    modes = fit.evaluate("select", 1001)
    predicted = fit.evaluate("motion", 1001)
    bank = whole.evaluate("bank", 1001)
    print(
        f"{name}: analyses {time.perf_counter() - t0:.0f} s; modes of the first half: "
        + ", ".join(f"{m.frequency:.3f} Hz (damping {m.damping:.2g})" for m in modes.modes)
    )
    q, offset = filmed_motion(bank, modes)  # the first half's shapes read over the whole clip
    win = int(round(window * fps))
    for k, mode in enumerate(modes.modes):
        measured = (q + offset)[half:last, k].real
        ours = np.array([predicted.q(1000 + f)[k].real for f in range(half + 1, last + 1)])
        m0, o0 = measured - measured.mean(), ours - ours.mean()
        rms = lambda x: np.sqrt([np.mean(x[i : i + win] ** 2) for i in range(0, len(x) - win + 1, win)])  # noqa: E731
        ratio = rms(o0) / rms(m0)
        print(
            f"  {mode.frequency:.2f} Hz over the held-out {(last - half) / fps:.2f} s: predicted / measured "
            f"amplitude per {window:g} s {ratio.min():.3f}-{ratio.max():.3f} (mean {ratio.mean():.3f}), "
            f"correlation {float(np.corrcoef(m0, o0)[0, 1]):.3f}"
        )
    plate = fit.evaluate("plate", 1001)
    y0, y1, x0, x1 = box
    psnr = []
    for f in range(half + 1, last + 1, 8):
        rendered = np.clip(linear_to_srgb(fit.evaluate("warp", 1000 + f).rgba[y0:y1, x0:x1, :3]), 0, 1)
        real = plate.plate().read_rgb(f)[y0:y1, x0:x1]
        psnr.append(10 * np.log10(1 / max(float(((rendered - real) ** 2).mean()), 1e-12)))
    print(
        f"  the render vs the real frames over the held-out half: PSNR worst {min(psnr):.1f} dB, "
        f"median {np.median(psnr):.1f} dB ({len(psnr)} frames)"
    )


def main() -> None:
    footage = Path(sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "shared/data/real")
    with tempfile.TemporaryDirectory() as tmp:
        for name in CASES:
            run(name, footage, Path(tmp))


if __name__ == "__main__":
    main()
