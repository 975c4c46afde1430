"""Pictures of an analysis: the spectrum with its selected peaks, and a contact sheet of mode shapes.

Mode shapes are shown as in the paper's Fig. 2: phase → hue, magnitude → brightness, one tile for
the x component and one for y, over a dimmed rest frame.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass

import cv2
import numpy as np

from vfxmodal.math.extract import Analysis

log = logging.getLogger("vfxmodal")


def shape_to_rgb(component: np.ndarray, gain: float | None = None) -> np.ndarray:
    """Colour one complex component (H, W): hue = phase, value = |φ| / gain. Returns uint8 RGB."""
    mag = np.abs(component)
    gain = float(np.percentile(mag, 99.5)) if gain is None else gain
    hsv = np.empty(component.shape + (3,), np.float32)
    hsv[..., 0] = (np.angle(component) % (2 * np.pi)) * (180 / np.pi)  # OpenCV float hue in degrees
    hsv[..., 1] = 1.0
    hsv[..., 2] = np.clip(mag / max(gain, 1e-12), 0, 1)
    return (cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB) * 255).astype(np.uint8)


def contact_sheet(analysis: Analysis, rest: np.ndarray | None = None, tile_width: int = 360) -> np.ndarray:
    """One row per mode: the rest frame with the mask, the x shape and the y shape. uint8 RGB."""
    h, w = analysis.modeset.shape
    scale = tile_width / w
    th = max(1, round(h * scale))
    label_h = 26
    rows = []
    base = None
    if rest is not None:
        base = cv2.resize((np.clip(rest, 0, 1) * 255).astype(np.uint8), (tile_width, th), interpolation=cv2.INTER_AREA)
    for k, mode in enumerate(analysis.modeset.modes):
        gain = float(np.percentile(np.abs(mode.shape), 99.5))
        tiles = []
        for c, name in ((0, "x"), (1, "y")):
            rgb = cv2.resize(shape_to_rgb(mode.shape[:, :, c], gain), (tile_width, th), interpolation=cv2.INTER_AREA)
            if base is not None:
                rgb = np.maximum(rgb, (base * 0.25).astype(np.uint8))
            tiles.append(_label(rgb, f"{_kind(mode)} {k}  {mode.frequency:.4g} Hz  {name}", label_h))
        if base is not None:
            objects = analysis.modeset.objects
            if objects is not None:
                where, what = objects == mode.object, "rest + object"
            elif analysis.bank.masked:
                where, what = analysis.bank.mask > 0.5, "rest + mask"
            else:
                where, what = None, "rest"
            shown = base.copy()
            if where is not None:
                m = cv2.resize(where.astype(np.uint8), (tile_width, th), interpolation=cv2.INTER_NEAREST) > 0
                shown[~m] = (shown[~m] * 0.35).astype(np.uint8)
                edge = m & ~cv2.erode(m.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
                shown[edge] = (255, 210, 60)
            damp = f"xi {'<=' if not mode.damping_resolved else ''}{mode.damping:.3g}   MPC {mode.mpc:.2f}"
            tiles.insert(0, _label(shown, f"{what}   {damp}", label_h))
        rows.append(np.hstack(tiles))
    return np.vstack(rows)


def _kind(mode) -> str:
    """How a picture names a mode: ``mode``, or ``operating`` for an operating shape."""
    return "mode" if mode.kind == "mode" else "operating"


def _label(img: np.ndarray, text: str, height: int) -> np.ndarray:
    bar = np.full((height, img.shape[1], 3), 24, np.uint8)
    cv2.putText(bar, text, (6, height - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (235, 235, 235), 1, cv2.LINE_AA)
    return np.vstack([bar, img])


def spectrum_plot(analysis: Analysis, path: str) -> None:
    """Two panels as a PNG: the power in the mask (dB, px²) and the detection spectrum the peaks are
    picked on (dB over the noise floor of the pixels that move most, with the picking threshold), the
    selected modes marked and labelled on both."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vfxmodal.math.peaks import MIN_SNR_DB

    bank = analysis.bank
    f = bank.frequencies[1:]
    power_db = 10 * np.log10(np.maximum(bank.power[1:], 1e-300))
    snr_db = 10 * np.log10(np.maximum(bank.snr[1:], 1e-300))
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5), dpi=110, sharex=True)
    top.plot(f, power_db, lw=0.8, color="#2b6cb0")
    bottom.plot(f, snr_db, lw=0.8, color="#2f855a")
    bottom.axhline(MIN_SNR_DB, color="#718096", lw=0.8, ls="--")
    bottom.annotate(
        "picking threshold",
        (bank.fps / 2, MIN_SNR_DB),
        xytext=(-4, 3),
        textcoords="offset points",
        ha="right",
        fontsize=7,
        color="#718096",
    )
    for k, mode in enumerate(analysis.modeset.modes if analysis.modeset else []):
        i = int(round(mode.frequency / bank.resolution))
        for ax, curve in ((top, power_db), (bottom, snr_db)):
            y = float(curve[min(max(i - 1, 0), len(curve) - 1)])
            ax.plot([mode.frequency], [y], "v", color="#c53030", ms=7)
            ax.annotate(
                f"{k}: {mode.frequency:.4g} Hz" + ("" if mode.kind == "mode" else " (operating)"),
                (mode.frequency, y),
                textcoords="offset points",
                xytext=(4, 6),
                fontsize=8,
                color="#c53030",
            )
    bottom.set_xlabel(
        f"frequency (Hz)   —   {bank.fps:g} fps capture, {bank.frame_count} frames, resolution {bank.resolution:.3g} Hz"
    )
    top.set_ylabel(f"power {'in the mask' if bank.masked else 'over the frame'} (dB re 1 px²)")
    bottom.set_ylabel("over the noise floor (dB)")
    bottom.set_xlim(0, bank.fps / 2)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    top.set_title(os.path.basename(bank.plate.path))
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


#: the share of the clip the report's prediction check predicts from the rest
HELD_OUT = 1 / 3


def motion_plot(analysis: Analysis, path: str, csv_path: str) -> tuple[list[tuple[float, float]], Prediction]:
    """Each mode's filmed motion over the clip (its coordinate × its largest |φ|: px at the pixel that
    moves most) as a PNG, with the prediction check: the last third predicted from the first two thirds
    alone — the mode's frequency and damping fitted on them, its state at their end — as its free
    motion (the shapes are the whole clip's). Writes the coordinates to ``csv_path`` and returns
    (frequency, relative error of the prediction) per mode, and the prediction itself (for
    :func:`rendered_check`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from vfxmodal.analysis import filmed_motion
    from vfxmodal.errors import SelectionError
    from vfxmodal.math.extract import head_bank, select_peaks
    from vfxmodal.math.plate_motion import free_damping, predicted

    bank, modes = analysis.bank, analysis.modeset.modes
    q, offset = filmed_motion(bank, analysis.modeset)
    peak = np.array([float(np.abs(m.shape).max()) for m in modes])
    px = (q + offset[None]).real * peak[None]
    px_im = (q + offset[None]).imag * peak[None]
    t = np.arange(len(px)) / bank.fps
    split = int(round(len(px) * (1 - HELD_OUT)))
    fig, axes = plt.subplots(len(modes), 1, figsize=(10, 1.9 * len(modes) + 0.6), dpi=110, sharex=True, squeeze=False)
    errors = []
    guessed = np.zeros((len(px) - split, len(modes)), complex)
    head = head_bank(bank, split)
    for k, (mode, ax) in enumerate(zip(modes, axes[:, 0], strict=True)):
        # the mode's frequency and damping from the first two thirds alone (a peak near the mode's)
        half = max(3 * head.resolution, 0.02 * mode.frequency)
        try:
            fitted = select_peaks(head, freqs=[(mode.frequency - half, mode.frequency + half)])[0]
        except SelectionError:
            fitted = mode  # not found in the first part: the whole clip's (said in the title)
        guess, err = predicted(px[:, k], fitted.frequency, free_damping(fitted), bank.fps, split=split)
        errors.append((mode.frequency, err))
        # the Hilbert part goes on the same way (an operating shape renders through both)
        guess_im, _ = predicted(px_im[:, k], fitted.frequency, free_damping(fitted), bank.fps, split=split)
        guessed[:, k] = (guess + 1j * guess_im) / max(peak[k], 1e-30)
        ax.plot(t, px[:, k], lw=0.6, color="#2b6cb0", label="filmed")
        ax.plot(t[split:], guess, lw=0.6, color="#c53030", ls="--", label="predicted from the first two thirds")
        ax.axvline(t[split], color="#718096", lw=0.6)
        ax.set_ylabel("px")
        alone = "the whole clip's" if fitted is mode else f"{fitted.frequency:.4g} Hz, from the first two thirds"
        ax.set_title(
            f"{_kind(mode)} {k}: {mode.frequency:.4g} Hz — the last third predicted within {100 * err:.0f} % "
            f"(RMS) by its free motion at {alone}",
            fontsize=9,
        )
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time (s), at the pixel each mode moves most")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    header = "time_s," + ",".join(f"mode_{k}_px" for k in range(len(modes)))
    np.savetxt(csv_path, np.column_stack([t, px]), delimiter=",", header=header, comments="", fmt="%.7g")
    return errors, Prediction(split, guessed, (q + offset[None])[split:])


@dataclass
class Prediction:
    """The prediction check's coordinates over the held-out frames: ``split`` is the first of them
    (0-based in the clip), ``predicted`` and ``filmed`` (F, K) complex, against the rest frame."""

    split: int
    predicted: np.ndarray
    filmed: np.ndarray


#: frames of the held-out part the rendered check renders (evenly spaced), and the margin (px) of the
#: object's box it is scored over
RENDERED_FRAMES = 12
BOX_MARGIN = 8


def rendered_check(analysis: Analysis, prediction: Prediction, path: str) -> dict:
    """The prediction check in pictures: held-out frames rendered as a shot renders them (the rest
    frame warped by the modes' motion over the live plate, the filmed object taken out under it) from
    the predicted coordinates and from the filmed ones, each against the real frame on the object's
    box (PSNR of display-encoded RGB), beside the object held still at rest. The filmed coordinates'
    render says how far the basis itself reproduces the plate, the predicted one's how far it predicts
    it, and the still one what the plate's noise and the object's motion cost when nothing is
    predicted. Writes ``path``: the real frame, the prediction's render and their difference (×8) at
    the prediction's worst frame. Returns ``{"predicted": [dB...], "filmed": [...], "still": [...],
    "frames": [...]}`` (0-based clip frames)."""
    from vfxmodal.math.colour import linear_to_srgb
    from vfxmodal.math.synthesis import ModalBasis, clean_plate, element, over_clean, splat, support

    bank, modeset = analysis.bank, analysis.modeset
    plate = bank.plate
    numbers = plate.frame_numbers
    rest = plate.read_linear_rgb(numbers[0], alpha=True)
    basis = ModalBasis(modeset, rest.shape[:2])
    objects = modeset.objects
    matte = (objects > 0).astype(np.float32) if objects is not None else support(basis.shapes)
    clean, weight = clean_plate(rest, matte)
    ys, xs = np.nonzero(matte.any(axis=1))[0], np.nonzero(matte.any(axis=0))[0]
    h, w = matte.shape
    box = np.s_[
        max(0, ys[0] - BOX_MARGIN) : min(h, ys[-1] + 1 + BOX_MARGIN),
        max(0, xs[0] - BOX_MARGIN) : min(w, xs[-1] + 1 + BOX_MARGIN),
    ]
    held = len(prediction.predicted)
    picks = np.unique(np.linspace(0, held - 1, min(RENDERED_FRAMES, held)).round().astype(int))
    scores = {"predicted": [], "filmed": [], "still": [], "frames": [int(prediction.split + i) for i in picks]}
    zero = np.zeros(prediction.predicted.shape[1], complex)
    worst = None
    for i in picks:
        number = numbers[prediction.split + i]
        frame = plate.read_linear_rgb(number, alpha=True)
        real = np.clip(linear_to_srgb(frame[box][:, :, :3]), 0, 1)  # encoded as the renders are (one read)
        live = over_clean(frame, clean, weight)
        for name, q in (("predicted", prediction.predicted[i]), ("filmed", prediction.filmed[i]), ("still", zero)):
            d = basis.displacement(q)
            fwd, holes = splat(d)
            rgba, _ = element(rest, d, fwd, holes, matte, live=live, background="plate")
            shown = np.clip(linear_to_srgb(rgba[box][:, :, :3]), 0, 1)
            db = 10 * np.log10(1 / max(float(((shown - real) ** 2).mean()), 1e-12))
            scores[name].append(db)
            if name == "predicted" and (worst is None or db < worst[0]):
                worst = (db, real, shown)
    _, real, shown = worst
    diff = np.clip(np.abs(shown - real) * 8, 0, 1)
    strip = np.concatenate([real, shown, diff], axis=1)
    cv2.imwrite(path, cv2.cvtColor((strip * 255 + 0.5).astype(np.uint8), cv2.COLOR_RGB2BGR))
    return scores


def write_report(analysis: Analysis, folder: str) -> list[str]:
    """Write ``spectrum.png``, ``spectrum.csv``, ``candidates.csv`` (each mode and operating shape
    found, every candidate peak dropped and why), ``modes.png`` and ``motion.png`` / ``motion.csv``
    (the filmed motion of each mode and the prediction check, :func:`motion_plot`) into ``folder``;
    returns the paths.
    With no mode found (``modeset`` None) there is no ``modes.png``: the spectrum and the candidates
    say what the plate holds."""
    os.makedirs(folder, exist_ok=True)
    spec_png = os.path.join(folder, "spectrum.png")
    spectrum_plot(analysis, spec_png)
    csv = os.path.join(folder, "spectrum.csv")
    np.savetxt(
        csv,
        np.column_stack([analysis.bank.frequencies, analysis.bank.power, 10 * np.log10(analysis.bank.snr)]),
        delimiter=",",
        header="frequency_hz,power_px2,snr_db",
        comments="",
        fmt="%.9g",
    )
    cands = os.path.join(folder, "candidates.csv")
    with open(cands, "w", newline="") as f:
        import csv as csvlib

        out = csvlib.writer(f)
        out.writerow(["frequency_hz", "db_over_floor", "verdict"])
        for m in analysis.modeset.modes if analysis.modeset else []:
            out.writerow([f"{m.frequency:.6g}", f"{m.snr_db:.1f}", m.kind])
        for freq, db, why in analysis.dropped:
            out.writerow([f"{freq:.6g}", f"{db:.1f}", f"not a mode: {why}"])
    if not analysis.modeset or not analysis.modeset.modes:
        return [spec_png, csv, cands]
    sheet = os.path.join(folder, "modes.png")
    rest = analysis.bank.plate.read_rgb()
    cv2.imwrite(sheet, cv2.cvtColor(contact_sheet(analysis, rest), cv2.COLOR_RGB2BGR))
    motion, motion_csv = os.path.join(folder, "motion.png"), os.path.join(folder, "motion.csv")
    errors, prediction = motion_plot(analysis, motion, motion_csv)
    for freq, err in errors:
        log.info(
            "prediction check: %.5g Hz, the last third of the clip predicted within %.0f %% (RMS)", freq, 100 * err
        )
    rendered = os.path.join(folder, "prediction.png")
    scores = rendered_check(analysis, prediction, rendered)
    log.info(
        "prediction check: the last third rendered from the prediction is the real frames' on the object's box "
        "within %.1f dB PSNR (worst frame), %.1f dB (median); rendered from the filmed motion %.1f / %.1f dB; "
        "the object held still %.1f / %.1f dB",
        *(f(scores[k]) for k in ("predicted", "filmed", "still") for f in (min, np.median)),
    )
    return [spec_png, csv, cands, sheet, motion, motion_csv, rendered]
