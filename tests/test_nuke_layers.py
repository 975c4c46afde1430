"""Renders as a Nuke comp reads them, checked through OpenImageIO: layer names, the STMap, the vectors.

forward/backward are the motion to the next/previous frame (y up, px), displacement the motion from
rest, stmap Nuke's normalised source position; holes.A and matte.A named layers.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import scipy.ndimage as ndi

from vfxmodal.graph.render_loop import render
from vfxmodal.graph.shot import load_shot
from vfxmodal.math.synthesis import clean_plate, over_clean

oiio = pytest.importorskip("OpenImageIO", reason="OpenImageIO reads the renders as a comp would (test extra)")

SHOT = """\
vfxmodal: 1
shot: nuke
frames: 1001-1030
fps: 60
nodes:
  plate: {{op: read, params: {{path: "{pattern}", fps: 60}}}}
  flow: {{op: flow, inputs: {{plate: plate}}, params: {{mask: "{mask}"}}}}
  bank: {{op: mode_bank, inputs: {{flow: flow}}}}
  modes: {{op: selector, inputs: {{bank: bank}}, params: {{count: 3}}}}
  pull:
    op: force_track
    params: {{kind: pull, point: [420, 135], direction: [0, 1], strength: {{keys: [[1001, 0], [1015, 6]]}},
             at: 1001, release: 1016}}
  sim: {{op: simulate, inputs: {{modes: modes, forces: [pull]}}}}
  warp: {{op: warp, inputs: {{image: plate, modes: modes, state: sim}}, params: {{background: {background}}}}}
  out: {{op: write, inputs: {{image: warp}}, params: {{path: "{out}/n.####.exr", pixel: float}}}}
"""


def _render(demo_plate, cache, tmp, background):
    folder, pattern, _ = demo_plate
    shot = tmp / f"{background}.yaml"
    out = tmp / background
    shot.write_text(SHOT.format(pattern=pattern, mask=folder / "plate" / "mask.png", out=out, background=background))
    graph = load_shot(shot, cache_dir=cache)
    result = render(graph)
    assert not result.failed
    return graph, out


@pytest.fixture(scope="module")
def rendered(demo_plate, view_cache, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("nuke")
    return {bg: _render(demo_plate, view_cache, tmp, bg) for bg in ("rest", "plate", "none")}


def read(path):
    """All channels of an EXR through OpenImageIO: {name: (H, W) float32}."""
    inp = oiio.ImageInput.open(str(path))
    assert inp, oiio.geterror()
    spec = inp.spec()
    pixels = inp.read_image(0, 0, 0, spec.nchannels, "float")
    inp.close()
    return {name: pixels[..., i] for i, name in enumerate(spec.channelnames)}, spec


def test_layers_are_named_as_documented(rendered):
    _, out = rendered["rest"]
    ch, spec = read(out / "n.1010.exr")
    assert list(spec.channelnames)[:4] == ["R", "G", "B", "A"]
    assert set(spec.channelnames) == {
        "R", "G", "B", "A", "forward.u", "forward.v", "backward.u", "backward.v",
        "displacement.x", "displacement.y", "stmap.u", "stmap.v", "holes.A", "matte.A",
    }  # fmt: skip
    assert spec.getattribute("smpte:TimeCode") is not None  # 1010 at 60 fps: 00:00:08:05, a comp's timecode
    # pulled down at the tip: y up, so the displacement there is negative
    assert ch["displacement.y"][135, 420] < -2


def test_the_stmap_redoes_the_warp(rendered, demo_plate):
    """cv2.remap of the rest frame through stmap.u/v gives the rendered colour: ≥ 40 dB outside the holes."""
    graph, out = rendered["rest"]
    rest = graph.evaluate("plate", 1001).rgba(1001)[..., :3]
    worst = 99.0
    for f in (1008, 1015, 1025):
        ch, _ = read(out / f"n.{f}.exr")
        h, w = ch["R"].shape
        # Nuke's STMap: sample at (u·W, v·H) in Nuke pixels (origin bottom left, centres at .5)
        mx = ch["stmap.u"] * w - 0.5
        my = (1 - ch["stmap.v"]) * h - 0.5
        redone = cv2.remap(rest, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        rendered_rgb = np.dstack([ch[c] for c in "RGB"])
        ok = ch["holes.A"] < 0.5
        mse = np.mean((redone[ok] - rendered_rgb[ok]) ** 2)
        worst = min(worst, 10 * np.log10(1 / mse))
    assert worst >= 90, f"STMap PSNR {worst:.1f} dB"  # measured > 99 dB (the issue asks 40)


def test_vectors_are_the_motion_to_the_next_and_previous_frame(rendered):
    """forward = D(n+1) − D(n) at the source pixel shown, y up (the issue asks 0.01 px); backward likewise,
    on the shot's first and last frames too, read back from the EXR."""
    from vfxmodal.math.synthesis import ModalBasis

    graph, out = rendered["rest"]
    basis = ModalBasis(graph.evaluate("modes", 1001))
    sim = graph.evaluate("sim", 1001)
    for f in (1001, 1005, 1016, 1022, 1030):  # the shot's first and last frames too
        ch, _ = read(out / f"n.{f}.exr")
        ys, xs = np.mgrid[120:150:3, 380:440:4]
        for name, other in (("forward", f + 1), ("backward", f - 1)):
            step = basis.displacement(sim.q(other)) - basis.displacement(sim.q(f))
            for y, x in zip(ys.ravel(), xs.ravel(), strict=True):
                if ch["holes.A"][y, x] > 0.5:
                    continue
                sx, sy = x - ch["displacement.x"][y, x], y + ch["displacement.y"][y, x]  # the source (y down)
                want = [ndi.map_coordinates(step[..., c], [[sy], [sx]], order=1)[0] for c in (0, 1)]
                got = np.array([ch[f"{name}.u"][y, x], -ch[f"{name}.v"][y, x]])
                assert np.abs(got - want).max() < 1e-4, (name, f, x, y, got, want)  # measured < 1e-6 px
    # the last frame's forward vectors are the motion that follows it (the simulation runs a frame on),
    # and the first frame's backward ones the motion from rest before it (the pull starts at 1001)
    ch, _ = read(out / "n.1030.exr")
    assert np.abs(ch["forward.u"]).max() > 0.01 and np.abs(ch["backward.v"]).max() > 0
    assert sim.frames[0] == 1000 and sim.frames[-1] == 1031 and not sim.state[0].any()


def test_the_element_has_its_own_alpha_over_the_live_plate(rendered):
    graph_p, plate_out = rendered["plate"]
    _, none_out = rendered["none"]
    f = 1020
    over, _ = read(plate_out / f"n.{f}.exr")
    elem, _ = read(none_out / f"n.{f}.exr")
    alpha = elem["A"]
    assert np.array_equal(alpha, elem["matte.A"])
    assert alpha[135, 300] == 1 and alpha[20, 20] == 0  # on the bar; far above it
    rgb = np.dstack([elem[c] for c in "RGB"])
    assert (rgb <= alpha[..., None] + 1e-6).all()  # premultiplied (colour in [0, 1])
    clip = graph_p.evaluate("plate", f)
    live = clip.rgba(f)
    # under the element: the live frame with the filmed object removed (the clean plate of its rest frame)
    modes = graph_p.evaluate("modes", f)
    rest = clip.rgba(clip.plate().first_frame)
    under = over_clean(live, *clean_plate(rest, (modes.objects > 0).astype(np.float32)))
    comp = np.dstack([over[c] for c in "RGB"])
    want = rgb + under[..., :3] * (1 - alpha[..., None])
    assert np.abs(comp - want).max() < 1e-6 and (over["A"] == 1).all()
    near = cv2.dilate(((modes.objects > 0) | (alpha > 0)).astype(np.uint8), np.ones((15, 15), np.uint8)) > 0
    assert np.array_equal(comp[~near], live[..., :3][~near])  # beyond the object's reach: the live plate itself
    assert not np.array_equal(comp[near], live[..., :3][near])  # the filmed bar does not show under the pulled one
