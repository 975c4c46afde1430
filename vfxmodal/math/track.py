"""Point tracks: pyramidal Lucas–Kanade tracking with a forward–backward check.

Inside vfxmodal a track is in **plate pixels, origin top-left, y down, pixel centres on integers**
(the array convention), on shot frames; track files are :mod:`vfxmodal.io.track_file`.
"""

from __future__ import annotations

import cv2
import numpy as np

from vfxmodal.values import Track


def lk_track(
    frames: list[np.ndarray],
    start: np.ndarray,
    first_frame: int,
    window: int = 21,
    fb_threshold: float = 0.5,
) -> Track:
    """Track points through frames with pyramidal Lucas–Kanade against the first frame.

    Each frame is matched to the first one (no drift), starting from the previous position; a
    backward match must return within ``fb_threshold`` px or the point is lost from then on.

    Parameters
    ----------
    frames : list of ndarray of float32, shape (H, W)
        Luminance in [0, 1], the first being the reference.
    start : ndarray, shape (N, 2)
        Points to track in the first frame, px.
    first_frame : int
        Shot frame of ``frames[0]``.
    """
    start = np.asarray(start, np.float32).reshape(-1, 2)
    ref = np.clip(np.rint(frames[0] * 255), 0, 255).astype(np.uint8)
    n = len(start)
    pts = np.full((len(frames), n, 2), np.nan)
    conf = np.zeros((len(frames), n))
    pts[0], conf[0] = start, 1.0
    prev = start.copy()
    alive = np.ones(n, bool)
    params = dict(
        winSize=(window, window), maxLevel=3, criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 50, 1e-3)
    )
    for i in range(1, len(frames)):
        cur = np.clip(np.rint(frames[i] * 255), 0, 255).astype(np.uint8)
        fwd, ok, _ = cv2.calcOpticalFlowPyrLK(
            ref, cur, start, prev.copy(), flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **params
        )
        back, ok2, _ = cv2.calcOpticalFlowPyrLK(
            cur, ref, fwd, start.copy(), flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **params
        )
        fb = np.hypot(*(back - start).T)
        good = alive & ok.ravel().astype(bool) & ok2.ravel().astype(bool) & (fb < fb_threshold)
        alive &= good
        pts[i, alive] = fwd[alive]
        conf[i, alive] = np.clip(1 - fb[alive] / fb_threshold, 0, 1)
        prev = np.where(alive[:, None], fwd, prev)
    return Track(np.arange(first_frame, first_frame + len(frames)), pts, conf)


# --- files -------------------------------------------------------------------------------------
