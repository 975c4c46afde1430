"""A family of randomised synthetic scenes with known modes, and how an analysis scores on them.

The accuracy benchmark (``benchmarks/bench_accuracy.py``) and its fast subset in the suite draw
scenes from :func:`draw_scene`, one seed each: one to three objects (cantilevers pointing any way,
tilted or not, and thin strings held at both ends, whose overtones are integer multiples), one to
three modes each with fundamentals from three cycles per clip up to 0.45× the frame rate, close
pairs 2 % apart on different objects, peak amplitudes from 0.06 to 2.5 px (30 dB), damping
0.3–3 %, struck, kicked at random or driven by broadband noise, sensor noise, H.264 at CRF 18–30
(4:2:0), a textured background, analysed with no mask, one mask round all objects, or one mask per
object; in a fifth of the moving scenes a running machine beside the bars (a block whirling on an
ellipse at a steady speed: an operating shape, its pixels out of phase); and, now and then, a still
scene where nothing moves.

:func:`score` compares what :func:`~vfxmodal.analysis.extract_modes` found with the truth:
which true modes (of at least :data:`COUNTED_PX` px) were found, which found modes are not modes of
anything, the frequency error in % and in bins, the MAC of each shape with the truth, the share of
its energy off every object, whether its damping bound contains the truth, and the same
estimator's best case (:func:`oracle`): the pole fit of the modal coordinate that the scene's true
shapes give from the measured displacements (the measurement's own noise, no picking, no shapes).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import cv2
import numpy as np

from vfxmodal.io.synthetic_plates import write_video
from vfxmodal.math.shapes import mac, rotate_to_real
from vfxmodal.math.synthetic import Bar, Machine, SyntheticScene, _bar_alpha, coverage, grown

#: true modes whose peak displacement is below this (px) are not counted as missed when not found
COUNTED_PX = 0.1
#: cantilever bending frequencies relative to the first (Euler–Bernoulli)
CANTILEVER_RATIOS = (1.0, 6.2669, 17.5475)
#: a found mode is some true mode when its frequency is this close (fraction, or bins if more)
MATCH_FRACTION, MATCH_BINS = 0.03, 2.0


@dataclass
class FamilyScene:
    """One drawn scene: the plate's truth, how it is encoded and how it is analysed."""

    seed: int
    scene: SyntheticScene
    crf: int
    #: "none", "one" (a mask round all objects) or "each" (a mask per object)
    masks: str
    #: px by which the masks are drawn wider than the objects
    pad: int
    description: str

    def write(self, folder: str | os.PathLike) -> str:
        """Encode the plate (H.264 at the scene's CRF); returns its path."""
        return write_video(os.path.join(os.fspath(folder), f"scene{self.seed}.mp4"), self.scene, f"h264-crf{self.crf}")

    def mask(self) -> np.ndarray | list[np.ndarray] | None:
        """The mask(s) the analysis is given, float32 (H, W) in {0, 1}."""
        if self.masks == "none":
            return None
        each = [grown(c, self.pad) for c in coverage(self.scene)]
        return each if self.masks == "each" and len(each) > 1 else np.max(np.stack(each), axis=0)


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _place(rng, size, support, others) -> Bar | None:
    """A bar of random orientation, length and thickness, inside the frame, clear of ``others``."""
    h, w = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    for _ in range(200):
        base = float(rng.choice([0.0, 180.0, -90.0, 90.0]))
        angle = base + (float(rng.uniform(-25, 25)) if rng.random() < 0.4 else 0.0)
        along = w if base in (0.0, 180.0) else h
        length = float(rng.uniform(0.45, 0.8)) * along
        thick = float(rng.uniform(2, 4)) if support == "string" else float(rng.uniform(5, 22))
        x0, y0 = float(rng.uniform(0, w)), float(rng.uniform(0, h))
        a = np.deg2rad(angle)
        ends = np.array([[x0, y0], [x0 + length * np.cos(a), y0 + length * np.sin(a)]])
        margin = thick / 2 + 8
        if ends[:, 0].min() < margin or ends[:, 0].max() > w - margin:
            continue
        if ends[:, 1].min() < margin or ends[:, 1].max() > h - margin:
            continue
        bar = Bar(x0, x0 + length, y0, thick, [], angle=angle, support=support)
        if _clear(rng, _bar_alpha(xx, yy, bar) > 0, others):
            return bar
    return None


def _clear(rng: np.random.Generator, cover: np.ndarray, others: list[np.ndarray]) -> bool:
    """Whether an object's cover, grown by a random 2–15 px gap, touches none of ``others``."""
    gap = int(rng.integers(2, 16))
    grown = cv2.dilate(cover.astype(np.uint8), np.ones((2 * gap + 1, 2 * gap + 1), np.uint8)) > 0
    return not any((grown & o).any() for o in others)


def draw_scene(seed: int, *, fast: bool = False) -> FamilyScene:
    """The scene of ``seed`` (the same scene for the same seed and ``fast``).

    ``fast`` draws smaller, shorter plates (224×144, at most 360 frames) for the suite.
    """
    rng = np.random.default_rng(seed)
    fps = float(rng.choice([30.0, 60.0, 120.0], p=[0.25, 0.5, 0.25]))
    duration = float(rng.uniform(4, 6 if fast else 10))
    frames = int(min(round(duration * fps), 360 if fast else 720))
    duration = frames / fps
    size = (144, 224) if fast else (192, 320)
    still = rng.random() < 0.07
    n_obj = int(rng.choice([1, 2, 3], p=[0.5, 0.3, 0.2]))
    top = 0.45 * fps
    bars: list[Bar] = []
    cover: list[np.ndarray] = []
    yy, xx = np.mgrid[0 : size[0], 0 : size[1]].astype(np.float64)
    for _ in range(n_obj):
        support = "string" if rng.random() < 0.25 else "cantilever"
        bar = _place(rng, size, support, cover)
        if bar is None:
            continue
        cover.append(_bar_alpha(xx, yy, bar) > 0)
        if not still:
            nm = int(rng.choice([1, 2, 3], p=[0.35, 0.4, 0.25]))
            if support == "string":
                inharmonic = float(rng.uniform(0, 0.002))
                ratios = [n * np.sqrt(1 + inharmonic * n * n) for n in (1, 2, 3)]
            else:
                ratios = list(CANTILEVER_RATIOS)
            f1 = _log_uniform(rng, 3.0 / duration, top)
            if bars and rng.random() < 0.15:  # a close pair: this object's fundamental 2 % from the first's
                f1 = bars[0].modes[0][0] * (1.02 if rng.random() < 0.5 else 0.98) if bars[0].modes else f1
            bar.modes = [
                (f1 * r, _log_uniform(rng, 0.003, 0.03), _log_uniform(rng, 0.06, 2.5))
                for r in ratios[:nm]
                if f1 * r < top
            ]
        bars.append(bar)
    excitation = str(rng.choice(["tap", "kicks", "ambient"], p=[0.3, 0.4, 0.3]))
    noise = float(rng.uniform(0.002, 0.008))
    crf = int(rng.integers(18, 31))
    masks = str(rng.choice(["none", "one", "each"], p=[0.4, 0.3, 0.3]))
    f1s = sorted(b.modes[0][0] for b in bars if b.modes)
    close = any(b / a - 1 < 0.03 for a, b in zip(f1s, f1s[1:], strict=False))
    if close and len(bars) > 1:
        masks = "each"  # two objects of one spectrum are told apart by their masks (the paper's fix)
    pad = int(rng.integers(0, 13))
    for bar in bars:
        bar.color = tuple(float(c) for c in rng.uniform(0.3, 1.0, 3))
    # now and then a running machine beside the bars, drawn from a stream of its own (the bars'
    # scenes stay as they were)
    machines = [] if still else _machines(np.random.default_rng((seed, 11)), size, cover, duration, top)
    scene = SyntheticScene(size[1], size[0], frames, fps, bars, noise, seed, excitation, machines=machines)
    parts = [
        f"{b.support} {b.angle:.0f}° {b.x1 - b.x0:.0f}×{b.thickness:.0f}px "
        + ("/".join(f"{f:.3g}Hz@{a:.2g}px" for f, _, a in b.modes) or "still")
        for b in bars
    ] + [
        f"machine {m.w:.0f}×{m.h:.0f}px {m.frequency:.3g}Hz@{m.amplitude[0]:.2g}/{m.amplitude[1]:.2g}px {m.phase:.0f}°"
        for m in machines
    ]
    desc = (
        f"{fps:g} fps {frames} frames, {excitation}, CRF {crf}, noise {noise:.3f}, "
        f"masks {masks}{f' +{pad}px' if masks != 'none' else ''}: " + "; ".join(parts)
    )
    return FamilyScene(seed, scene, crf, masks, pad, desc)


#: share of the family's moving scenes with a running machine
MACHINE_SHARE = 0.2


def _machines(rng: np.random.Generator, size: tuple[int, int], cover: list, duration: float, top: float) -> list:
    """A running machine (or none): a textured block 16–48 px on a side clear of the bars, whirling
    at 3 cycles per clip to 0.45·fps on an ellipse of 0.1–1.5 px, y 40–140° from x (an operating
    shape: its pixels are not in phase)."""
    if rng.random() >= MACHINE_SHARE:
        return []
    h, w = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    for _ in range(200):
        bw, bh = float(rng.uniform(16, 48)), float(rng.uniform(16, 48))
        x, y = float(rng.uniform(bw / 2 + 8, w - bw / 2 - 8)), float(rng.uniform(bh / 2 + 8, h - bh / 2 - 8))
        ax = _log_uniform(rng, 0.1, 1.5)
        m = Machine(
            x,
            y,
            bw,
            bh,
            _log_uniform(rng, 3.0 / duration, top),
            (ax, ax * float(rng.uniform(0.3, 1.0))) if rng.random() < 0.5 else (ax * float(rng.uniform(0.3, 1.0)), ax),
            float(rng.uniform(40, 140)) * float(rng.choice([-1, 1])),
            tuple(float(c) for c in rng.uniform(0.3, 1.0, 3)),
        )
        if _clear(rng, m.alpha(xx, yy) > 0, cover):
            return [m]
    return []


def oracle(bank, scene: SyntheticScene) -> list[tuple[float, float, float, bool]]:
    """The pole fit's best case on this plate: each true mode's coordinate from the measured
    displacements projected on the true shapes (the modal filter with perfect shapes), fitted around
    its true frequency. Returns (frequency, its error, damping, resolved) per true mode."""
    from vfxmodal.math.modal_fit import fit_mode, modal_coordinates
    from vfxmodal.math.object_shapes import fit_band

    freqs = np.concatenate([scene.frequencies, scene.operating_frequencies])
    if not len(freqs):
        return []
    gh, gw = bank.grid

    def on_grid(shape: np.ndarray) -> np.ndarray:
        planes = [np.ascontiguousarray(shape[:, :, c], np.float32) for c in (0, 1)]
        return np.concatenate([cv2.resize(p, (gw, gh), interpolation=cv2.INTER_AREA).reshape(-1) for p in planes])

    # a machine's coordinate on the real part of its shape (as the analysis reads one: rotated to real)
    truths = list(scene.shapes) + [rotate_to_real(s).real for s in scene.operating_shapes]
    shapes = np.stack([on_grid(s) for s in truths])
    weights = np.concatenate([bank.weights, bank.weights]).astype(np.float32)
    q = modal_coordinates(bank.volume, shapes, weights)
    out = []
    for k, f in enumerate(freqs):
        fit = fit_mode(q[:, k], bank.fps, float(f), fit_band(freqs, k, bank.resolution))
        if fit is None:
            out.append((np.nan, np.nan, np.nan, False))
        else:
            out.append((fit.frequency, fit.frequency_error, fit.damping, fit.damping_resolved))
    return out


def _peak_amplitude(scene: SyntheticScene, k: int) -> float:
    """Largest displacement mode ``k`` reaches on any pixel over the clip, px."""
    return float(np.abs(scene.q[:, k]).max() * np.abs(scene.shapes[k]).max())


def _rule(why: str) -> str:
    """The picking rule a drop reason names (its words up to the first figure)."""
    for key in (
        "not in phase",
        "below the strongest",
        "repeats",
        "keyframes",
        "second-order product",
        "harmonic",
        "alternate frames",
        "frame types",
        "no stable pole",
    ):
        if key in why:
            return key
    return why.split("(")[0].strip()


def score(drawn: FamilyScene, modes: list, bank=None, dropped: list | None = None) -> dict:
    """How the modes found on a drawn scene compare with its truth (see the module notes).

    Parameters
    ----------
    drawn : FamilyScene
    modes : list of Mode
        What the analysis reported (empty when it found none).
    bank : ModeBank, optional
        The analysis's bank, for the :func:`oracle`.

    Returns
    -------
    dict with ``true`` (per true mode: frequency, amplitude px, counted, found index or None, and
    the oracle's frequency), ``found`` (per found mode: frequency, matched true index or None, error %,
    bins, MAC, share of energy off every object, damping contained), and the counts ``tp``, ``fn``,
    ``fp``.
    """
    scene = drawn.scene
    duration = scene.frames / scene.fps  # s: a frequency difference times this is in bins
    covers = coverage(scene)
    cover = np.any(np.stack(covers) > 0, axis=0) if covers else np.zeros((scene.height, scene.width), bool)
    near = cv2.dilate(cover.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0
    truth = [
        {"frequency": float(f), "damping": float(z), "amplitude": _peak_amplitude(scene, k), "kind": "mode"}
        for k, (f, z) in enumerate(zip(scene.frequencies, scene.dampings, strict=True))
    ] + [
        # a machine runs at a steady speed: no decay
        {"frequency": float(m.frequency), "damping": 0.0, "amplitude": float(max(m.amplitude)), "kind": "operating"}
        for m in scene.machines
    ]
    true_shapes = list(scene.shapes.astype(np.complex64)) + list(scene.operating_shapes)
    for t in truth:
        t["counted"] = t["amplitude"] >= COUNTED_PX
        t["found"] = None
    if bank is not None:
        for t, (f, fe, z, res) in zip(truth, oracle(bank, scene), strict=True):
            t.update(oracle_frequency=f, oracle_error=fe, oracle_damping=z, oracle_resolved=res)
    found = []
    pairs = []
    for i, m in enumerate(modes):
        shape = np.asarray(m.shape)
        energy = (np.abs(shape) ** 2).sum(-1)
        off = float(energy[~near].sum() / max(float(energy.sum()), 1e-30))
        found.append({"frequency": float(m.frequency), "kind": m.kind, "true": None, "off": off, "mac": float("nan")})
        for k, t in enumerate(truth):
            tol = max(MATCH_FRACTION * t["frequency"], MATCH_BINS / duration)
            if abs(m.frequency - t["frequency"]) <= tol:
                pairs.append((mac(shape, true_shapes[k]), i, k))
    for mac_ik, i, k in sorted(pairs, reverse=True):
        if found[i]["true"] is None and truth[k]["found"] is None:
            found[i]["true"], truth[k]["found"] = k, i
            t, m = truth[k], modes[i]
            err = float(m.frequency) - t["frequency"]
            lo, hi = _damping_interval(m)
            found[i].update(
                mac=mac_ik,
                error_pct=100 * err / t["frequency"],
                error_bins=err * duration,
                damping=float(m.damping),
                damping_resolved=bool(m.damping_resolved),
                damping_contains=bool(lo <= t["damping"] <= hi),
            )
    # each candidate the picking dropped, and whether it was a true mode (not found otherwise)
    drops = []
    for f, db, why in dropped or []:
        k = min(range(len(truth)), key=lambda k: abs(truth[k]["frequency"] - f), default=None)
        real = (
            k is not None
            and abs(truth[k]["frequency"] - f) <= max(MATCH_FRACTION * truth[k]["frequency"], MATCH_BINS / duration)
            and truth[k]["counted"]
            and truth[k]["found"] is None
        )
        drops.append({"frequency": float(f), "snr_db": float(db), "rule": _rule(why), "true_mode": bool(real)})
    tp = sum(1 for f in found if f["true"] is not None and truth[f["true"]]["counted"])
    fp = sum(1 for f in found if f["true"] is None)
    fn = sum(1 for t in truth if t["counted"] and t["found"] is None)
    return {
        "seed": drawn.seed,
        "description": drawn.description,
        "fps": scene.fps,
        "frames": scene.frames,
        "crf": drawn.crf,
        "still": not len(truth),
        "true": truth,
        "found": found,
        "dropped": drops,
        "tp": tp,
        "fp": fp,
        "fn": fn,
    }


def _damping_interval(mode) -> tuple[float, float]:
    """The damping a mode's report allows: ζ ± 2 errors when resolved, [0, bound] when not."""
    z, e = float(mode.damping), float(mode.damping_error)
    if mode.damping_resolved and np.isfinite(e):
        return z - 2 * e, z + 2 * e
    return 0.0, z


#: MAC from which a found mode's shape is counted as its true mode's in ``recall_shaped``
SHAPED_MAC = 0.5


def summarise(results: list[dict]) -> dict:
    """The family's figures over many scored scenes: recall, precision, frequency error (median and
    90th percentile, % and bins; the oracle's median beside them), MAC (median, 10th percentile),
    energy off the objects (median, 90th percentile), damping contained, modes in still scenes.
    ``recall_shaped`` counts a true mode found only when its shape is its own too (MAC ≥
    :data:`SHAPED_MAC`): recall pairs by frequency alone, and a pick whose shape lies on another
    object counts there."""
    tp = sum(r["tp"] for r in results)
    fp = sum(r["fp"] for r in results)
    fn = sum(r["fn"] for r in results)
    matched = [f for r in results for f in r["found"] if f["true"] is not None and r["true"][f["true"]]["counted"]]
    err = np.abs([f["error_pct"] for f in matched]) if matched else np.array([np.nan])
    errb = np.abs([f["error_bins"] for f in matched]) if matched else np.array([np.nan])
    oracle_err = np.abs(
        [
            100 * (t["oracle_frequency"] - t["frequency"]) / t["frequency"]
            for r in results
            for t in r["true"]
            if t["counted"] and t["found"] is not None and "oracle_frequency" in t
        ]
    )
    macs = np.array([f["mac"] for f in matched]) if matched else np.array([np.nan])
    off = np.array([f["off"] for r in results for f in r["found"]]) if fp + tp else np.array([np.nan])
    contains = [f["damping_contains"] for f in matched]
    # the machines' operating shapes: how many were found, and how many of those were told operating
    machines = [(t, r["found"][t["found"]] if t["found"] is not None else None) for r in results for t in r["true"]]
    machines = [(t, f) for t, f in machines if t["kind"] == "operating" and t["counted"]]
    told = [f["kind"] == "operating" for t, f in machines if f is not None]
    # modes of bars reported as operating shapes
    misnamed = sum(1 for f in matched if f.get("kind") == "operating") - sum(told)
    rules: dict = {}
    for r in results:
        for d in r.get("dropped", []):
            real, other = rules.get(d["rule"], (0, 0))
            rules[d["rule"]] = (real + d["true_mode"], other + (not d["true_mode"]))
    return {
        "rules": rules,
        "scenes": len(results),
        "modes": tp + fn,
        "recall": tp / max(1, tp + fn),
        "recall_shaped": sum(1 for f in matched if f["mac"] >= SHAPED_MAC) / max(1, tp + fn),
        "precision": tp / max(1, tp + fp),
        "frequency_error_pct": (float(np.median(err)), float(np.percentile(err, 90))),
        "frequency_error_bins": (float(np.median(errb)), float(np.percentile(errb, 90))),
        "oracle_error_pct": float(np.nanmedian(oracle_err)) if oracle_err.size else float("nan"),
        "mac": (float(np.median(macs)), float(np.percentile(macs, 10))),
        "off_object": (float(np.median(off)), float(np.percentile(off, 90))),
        "damping_contained": float(np.mean(contains)) if contains else float("nan"),
        "still_modes": sum(len(r["found"]) for r in results if r["still"]),
        "operating": {
            "machines": len(machines),
            "found": len(told),
            "told_operating": sum(told),
            "modes_told_operating": misnamed,
        },
    }


def recall_by(results: list[dict]) -> dict[str, list[tuple[str, float, int]]]:
    """Recall of the counted true modes by peak amplitude (px), by cycles per clip and by the
    plate's CRF: ``{"amplitude": [(band, recall, modes), ...], ...}``, to see where modes are lost."""
    rows = []
    for r in results:
        rows += [
            (t["found"] is not None, t["amplitude"], t["frequency"] * r["frames"] / r["fps"], r["crf"])
            for t in r["true"]
            if t["counted"]
        ]
    bands = {
        "amplitude": (1, [(0.1, 0.2), (0.2, 0.5), (0.5, 1.0), (1.0, np.inf)], "{:g}-{:g} px"),
        "cycles": (2, [(0, 8), (8, 20), (20, 100), (100, np.inf)], "{:g}-{:g} cycles"),
        "crf": (3, [(18, 23), (23, 27), (27, 31)], "CRF {:g}-{:g}"),
    }
    out: dict = {}
    for name, (col, edges, label) in bands.items():
        out[name] = []
        for lo, hi in edges:
            sel = [row[0] for row in rows if lo <= row[col] < hi]
            out[name].append((label.format(lo, hi), float(np.mean(sel)) if sel else float("nan"), len(sel)))
    return out


def badness(result: dict) -> tuple:
    """How badly a scene went, for the worst-five list: misses and extras first, then the worst MAC."""
    macs = [f["mac"] for f in result["found"] if f["true"] is not None]
    return (result["fn"] + result["fp"], -min(macs, default=1.0))


def run_scene(drawn: FamilyScene, folder: str | os.PathLike, *, count: int = 10) -> dict:
    """Encode, analyse as a user would (default settings, ``count`` modes, the scene's masks) and
    score one drawn scene."""
    from vfxmodal.analysis import extract_modes
    from vfxmodal.errors import SelectionError
    from vfxmodal.io.plate import Plate

    path = drawn.write(folder)
    try:
        analysis = extract_modes(Plate(path, fps=drawn.scene.fps), mask=drawn.mask(), count=count)
        modes, bank, dropped = analysis.modeset.modes, analysis.bank, analysis.dropped
    except SelectionError as exc:
        analysis = getattr(exc, "analysis", None)
        modes, bank, dropped = [], getattr(analysis, "bank", None), getattr(analysis, "dropped", [])
    finally:
        os.remove(path)
    return score(drawn, modes, bank, dropped)


__all__ = [
    "FamilyScene",
    "badness",
    "draw_scene",
    "oracle",
    "recall_by",
    "run_scene",
    "score",
    "summarise",
]
