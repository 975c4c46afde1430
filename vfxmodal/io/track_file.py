"""Track files: CSV and Nuke's ASCII curve export, converted to and from the internal convention.

Inside vfxmodal a track is in **plate pixels, origin top-left, y down, pixel centres on integers**
(the array convention), on shot frames. Files declare their own convention and are converted once
on import (and back on export):

* ``origin``: ``top-left`` (image rows) or ``bottom-left`` (Nuke: y up, the image's bottom edge at 0,
  pixel centres at .5);
* ``units``: ``pixels`` or ``normalised`` (0–1 across the frame);
* ``frame_base``: the file's frame number that is the shot's first frame.

CSV files have a header with ``frame,x,y`` (and optionally ``point``); Nuke files are the Curve
Editor's ASCII export of a Tracker's ``track1``: whitespace-separated ``frame x y`` rows.
"""

from __future__ import annotations

import csv
import os

import numpy as np

from vfxmodal.errors import ParameterError, VfxmodalError
from vfxmodal.values import Track

ORIGINS = ("top-left", "bottom-left")
UNITS = ("pixels", "normalised")


class TrackError(VfxmodalError):
    """A track file that cannot be read, or a point that was lost."""


def _to_internal(xy: np.ndarray, size: tuple[int, int], origin: str, units: str) -> np.ndarray:
    w, h = size
    if origin not in ORIGINS or units not in UNITS:
        raise ParameterError(f"origin must be one of {ORIGINS} and units one of {UNITS}")
    xy = np.array(xy, float)
    if units == "normalised":
        xy = xy * [w, h] - 0.5  # 0–1 across the frame's edges → pixel centres
    if origin == "bottom-left":
        if units == "pixels":
            xy = xy - 0.5  # Nuke pixel centres sit at .5
        xy[..., 1] = (h - 1) - xy[..., 1]
    return xy


def _from_internal(xy: np.ndarray, size: tuple[int, int], origin: str, units: str) -> np.ndarray:
    w, h = size
    xy = np.array(xy, float)
    if origin == "bottom-left":
        xy[..., 1] = (h - 1) - xy[..., 1]
        if units == "pixels":
            xy = xy + 0.5
    if units == "normalised":
        xy = (xy + 0.5) / [w, h]
    return xy


def read_track(
    path: str,
    size: tuple[int, int],
    shot_first: int,
    origin: str,
    units: str,
    frame_base: int | None = None,
    kind: str | None = None,
) -> Track:
    """Read a CSV or Nuke ASCII track file and convert it to the internal convention.

    Parameters
    ----------
    path : str
    size : (int, int)
        (width, height) of the plate the track belongs to.
    shot_first : int
        The shot's first frame; the file's ``frame_base`` maps onto it (default: the file's frames
        already are shot frames).
    kind : {"csv", "nuke"}, optional
        By extension when omitted (.csv is CSV, anything else Nuke ASCII).
    """
    if not os.path.exists(path):
        raise TrackError(f"{path}: no such track file")
    kind = kind or ("csv" if path.lower().endswith(".csv") else "nuke")
    rows: dict[int, dict[int, tuple[float, float]]] = {}
    try:
        if kind == "csv":
            with open(path, newline="") as f:
                reader = csv.DictReader(f)
                need = {"frame", "x", "y"}
                if not reader.fieldnames or not need <= set(reader.fieldnames):
                    raise TrackError(f"{path}: a CSV track needs the columns frame, x, y (found {reader.fieldnames})")
                for line, r in enumerate(reader, 2):
                    try:
                        fr, x, y = int(float(r["frame"])), float(r["x"]), float(r["y"])
                    except (TypeError, ValueError):
                        raise TrackError(f"{path} line {line}: expected numbers in frame, x, y") from None
                    rows.setdefault(int(r.get("point") or 0), {})[fr] = (x, y)
        else:
            with open(path) as f:
                for line, text in enumerate(f, 1):
                    text = text.split("#", 1)[0].strip()
                    if not text:
                        continue
                    parts = text.split()
                    try:
                        fr, x, y = int(float(parts[0])), float(parts[1]), float(parts[2])
                    except (IndexError, ValueError):
                        raise TrackError(f"{path} line {line}: expected 'frame x y', got {text!r}") from None
                    rows.setdefault(0, {})[fr] = (x, y)
    except UnicodeDecodeError:
        raise TrackError(f"{path}: not a text track file") from None
    if not rows:
        raise TrackError(f"{path}: the track file has no rows")
    all_frames = sorted({fr for p in rows.values() for fr in p})
    base = all_frames[0] if frame_base is None else frame_base
    span = range(all_frames[0], all_frames[-1] + 1)
    pts = np.full((len(span), len(rows), 2), np.nan)
    for j, key in enumerate(sorted(rows)):
        for fr, xy in rows[key].items():
            pts[fr - span.start, j] = xy
    pts = _to_internal(pts, size, origin, units)
    conf = np.where(np.isnan(pts[..., 0]), 0.0, 1.0)
    frames = np.arange(span.start, span.stop) - base + shot_first if frame_base is not None else np.array(span)
    return Track(frames, pts, conf)


def write_track(
    path: str,
    track: Track,
    size: tuple[int, int],
    origin: str,
    units: str,
    frame_base: int | None = None,
    kind: str | None = None,
) -> None:
    """Write a track as CSV or Nuke ASCII in the given convention (the inverse of :func:`read_track`)."""
    kind = kind or ("csv" if path.lower().endswith(".csv") else "nuke")
    xy = _from_internal(track.points, size, origin, units)
    shift = 0 if frame_base is None else frame_base - int(track.frames[0])
    with open(path, "w", newline="") as f:
        if kind == "csv":
            w = csv.writer(f)
            w.writerow(["frame", "x", "y", "point"])
            for i, fr in enumerate(track.frames):
                for j in range(xy.shape[1]):
                    if not np.isnan(xy[i, j, 0]):
                        w.writerow([int(fr) + shift, repr(float(xy[i, j, 0])), repr(float(xy[i, j, 1])), j])
        else:
            f.write("# frame x y  (Nuke Tracker track1, bottom-left origin)\n" if origin == "bottom-left" else "")
            for i, fr in enumerate(track.frames):
                if not np.isnan(xy[i, 0, 0]):
                    f.write(f"{int(fr) + shift} {float(xy[i, 0, 0])!r} {float(xy[i, 0, 1])!r}\n")
