"""The accuracy benchmark's fast subset (benchmarks/bench_accuracy.py --fast): scenes of the
randomised family, their seeds drawn each run and printed (``VFXMODAL_ACCURACY_SEED`` repeats a run).

The bounds sit under the distribution of the same figures over 10-scene draws of the family (see
``FIGURES``). They are far from the issue's goals (0.95): they guard what the analysis does today.
"""

from __future__ import annotations

import os
import secrets

import numpy as np
import pytest

from vfxmodal.math.synthetic import Bar, SyntheticScene
from vfxmodal.scene_family import draw_scene, run_scene, summarise

SCENES = 10
# the fast family over 70 seeds (586407..586476, 2026-12-24, after the picks' per-pixel statistic):
# recall 0.620, precision 0.886, median MAC 0.686 (2026-12-20's code: 0.558, 0.842, 0.667); over
# 2000 draws of 10 of those scenes: means 0.62, 0.89, 0.69, 0.5th percentiles 0.40, 0.67, 0.43,
# lowest 0.31, 0.62, 0.35. The bounds sit under the lowest, so that a run fails by chance well
# under once in a thousand (a CI failure blocks landing), and still fail a change that doubles the
# misses (recall 0.24) or gives back the last sessions' precision (0.685 on 2026-12-19's seeds
# 500..539, its lowest draw 0.33) or MAC (0.471, lowest 0.14)
FIGURES = {"recall": 0.28, "precision": 0.55, "mac": 0.3}


def test_scene_family_fast_subset(tmp_path):
    first = int(os.environ.get("VFXMODAL_ACCURACY_SEED", secrets.randbelow(10**6)))
    seeds = range(first, first + SCENES)
    print(f"accuracy seeds {first}..{first + SCENES - 1} (VFXMODAL_ACCURACY_SEED={first} repeats them)")
    results = [run_scene(draw_scene(seed, fast=True), tmp_path) for seed in seeds]
    s = summarise(results)
    print(s)
    where = f"seeds {first}..{first + SCENES - 1}"
    # the goal is none; measured: one mode in 9 still scenes of the 100-scene run (29.67 Hz at 120 fps,
    # the encoder's cadence at fps/4), one in the 6 of the 70-scene fast run (586431: 10.07 Hz at
    # 30 fps, 0.001 px, 9.8 dB over the floor; the code before the per-pixel statistic found it too)
    assert s["still_modes"] <= 1, where
    if s["modes"]:
        assert s["recall"] >= FIGURES["recall"], (where, s["recall"])
    assert s["precision"] >= FIGURES["precision"] or s["modes"] == 0, (where, s["precision"])
    if np.isfinite(s["mac"][0]):
        assert s["mac"][0] >= FIGURES["mac"], (where, s["mac"])


def test_scene_family_is_reproducible_and_varied():
    """The same seed draws the same scene; the family's draws cover what it promises."""
    a, b = draw_scene(11, fast=True), draw_scene(11, fast=True)
    assert a.description == b.description
    assert np.array_equal(a.scene.render_u8(7), b.scene.render_u8(7))
    draws = [draw_scene(s, fast=True) for s in range(60)]
    supports = {bar.support for d in draws for bar in d.scene.bars}
    tilted = {round(bar.angle) % 90 != 0 for d in draws for bar in d.scene.bars}
    assert supports == {"cantilever", "string"} and tilted == {True, False}
    assert {d.masks for d in draws} == {"none", "one", "each"}
    assert {d.scene.excitation for d in draws} == {"tap", "kicks", "ambient"}
    assert any(not len(d.scene.frequencies) for d in draws)  # still scenes
    assert {len(d.scene.bars) for d in draws} >= {1, 2, 3}


@pytest.mark.parametrize("angle, support", [(-90.0, "cantilever"), (30.0, "cantilever"), (0.0, "string")])
def test_a_turned_bar_moves_as_its_truth_says(angle, support):
    """The rendered bar moves by its true shape: inside the bar near its tip (a string: its middle)
    the picture is displaced by the true displacement (Lucas–Kanade over that stretch, iterated),
    to within 10 % (measured 0.4 % upright and along, 8 % at 30°, where the estimate blends a varying shape)."""
    import cv2

    bar = Bar(80, 180, 100, 16, [(2.0, 0.01, 1.0)], angle=angle, support=support)
    scene = SyntheticScene(260, 220, 4, 30.0, [bar], 0.0, 3, "tap")
    scene.q[:] = np.array([[0.0], [0.5], [0.0], [0.0]])
    a, b = scene.render(0).mean(-1), scene.render(1).mean(-1)
    yy, xx = np.mgrid[0:220, 0:260].astype(np.float64)
    u_along, v_across = bar.axes(xx, yy)
    s = (0.45, 0.55) if support == "string" else (0.8, 0.9)
    where = (u_along > s[0] * 100) & (u_along < s[1] * 100) & (np.abs(v_across) < 4)
    truth = scene.displacement(1)[:, where].mean(axis=1)
    gy, gx = np.gradient(a)
    d = np.zeros(2)
    for _ in range(4):  # sample frame 1 where frame 0's points went, until the residual stops moving
        back = cv2.remap(b, (xx + d[0]).astype(np.float32), (yy + d[1]).astype(np.float32), cv2.INTER_CUBIC)
        g = np.stack([gx[where], gy[where]], 1)
        d = d - np.linalg.lstsq(g, (back - a)[where], rcond=None)[0]
    assert np.hypot(*truth) > 0.3
    assert np.hypot(*(d - truth)) < 0.1 * np.hypot(*truth), (d, truth)


def test_scoring_pairs_found_modes_with_the_truth():
    """score(): a found mode at a true mode's frequency with its shape is a hit (MAC 1, error in %
    and bins), one at no true frequency is an extra, a true mode of >= 0.1 px not found is a miss;
    recall_by() puts each in its band."""
    from types import SimpleNamespace

    from vfxmodal.scene_family import recall_by, score

    drawn = draw_scene(11, fast=True)
    scene = drawn.scene
    assert len(scene.frequencies) >= 1
    k = int(np.argmax([np.abs(scene.q[:, i]).max() for i in range(len(scene.frequencies))]))
    hit = SimpleNamespace(
        frequency=scene.frequencies[k] * 1.002,
        shape=scene.shapes[k].astype(np.complex64),
        damping=scene.dampings[k],
        damping_error=0.1 * scene.dampings[k],
        damping_resolved=True,
        kind="mode",
    )
    extra = SimpleNamespace(
        frequency=0.47 * scene.fps,
        shape=scene.shapes[k].astype(np.complex64),
        damping=0.01,
        damping_error=0.001,
        damping_resolved=True,
        kind="mode",
    )
    r = score(drawn, [hit, extra])
    counted = sum(t["counted"] for t in r["true"])
    assert (r["tp"], r["fp"], r["fn"]) == (1, 1, counted - 1)
    found = r["found"][0]
    assert found["true"] == k and found["mac"] > 0.999 and abs(found["error_pct"] - 0.2) < 1e-6
    assert abs(found["error_bins"] - 0.002 * scene.frequencies[k] * scene.frames / scene.fps) < 1e-6
    assert found["damping_contains"] and found["off"] < 1e-6
    bands = recall_by([r])
    assert sum(n for _, _, n in bands["amplitude"]) == counted
