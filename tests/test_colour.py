"""Colour through OpenColorIO: plates and renders name their colour spaces; EXR values survive as stored."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import OpenEXR
import pytest

from vfxmodal.graph.render_loop import render
from vfxmodal.graph.shot import ShotError, load_shot
from vfxmodal.math.colour import srgb_to_linear

pytest.importorskip("PyOpenColorIO", reason="OpenColorIO (pip install opencolorio)")

SHOT = """\
vfxmodal: 1
shot: c
frames: 1-2
fps: {fps}
nodes:
  plate: {{op: read, params: {{path: "{plate}", fps: {fps}, colorspace: "{cin}"}}}}
  frame: {{op: frame, inputs: {{plate: plate}}}}
  out: {{op: write, inputs: {{image: frame}}, params: {{path: "{out}", pixel: float, colorspace: "{cout}"}}}}
"""


@pytest.fixture(scope="module")
def exr_plate(tmp_path_factory) -> tuple[Path, np.ndarray]:
    """A 2-frame EXR plate with negatives and values far above 1 (what a CG or log-converted plate holds)."""
    folder = tmp_path_factory.mktemp("exr")
    rng = np.random.default_rng(4)
    rgb = rng.uniform(-0.5, 8.0, size=(24, 32, 3)).astype(np.float32)
    rgb[0, 0] = [-0.25, 0.18, 40.0]
    for f in (1, 2):
        chans = {c: np.ascontiguousarray(rgb[..., i]) for i, c in enumerate("RGB")}
        OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION}, chans).write(str(folder / f"p.{f:04d}.exr"))
    return folder, rgb


def _run(tmp_path, plate, cin, cout, fps=24):
    shot = tmp_path / "c.yaml"
    out = tmp_path / "out" / f"{cin}-{cout}.####.exr".replace(" ", "_")
    shot.write_text(SHOT.format(plate=plate, cin=cin, cout=cout, out=out, fps=fps))
    graph = load_shot(shot, cache_dir=tmp_path / "cache")
    assert not render(graph).failed
    f = OpenEXR.File(str(out).replace("####", "0001"), separate_channels=True)
    return np.dstack([f.channels()[c].pixels for c in "RGB"]), f.header()


def test_a_linear_exr_round_trips_bit_exactly(exr_plate, tmp_path):
    folder, rgb = exr_plate
    for cin, cout in (("auto", "linear"), ("Linear Rec.709 (sRGB)", "Linear Rec.709 (sRGB)")):
        got, hdr = _run(tmp_path, folder / "p.####.exr", cin, cout)
        assert np.array_equal(got, rgb), (cin, cout)  # negatives and 40.0 kept, no encode/decode
        assert hdr["oiio:ColorSpace"] == "Linear Rec.709 (sRGB)"


def test_acescg_in_and_out_is_the_identity_within_float_precision(exr_plate, tmp_path):
    folder, rgb = exr_plate
    got, hdr = _run(tmp_path, folder / "p.####.exr", "ACEScg", "ACEScg")
    assert hdr["oiio:ColorSpace"] == "ACEScg"
    np.testing.assert_allclose(got, rgb, rtol=2e-5, atol=2e-6)
    # and into the working space it is a real conversion (AP1 → Rec.709 primaries): red grows past 1
    lin, _ = _run(tmp_path, folder / "p.####.exr", "ACEScg", "linear")
    assert np.abs(lin - rgb).max() > 0.1


def test_ocio_srgb_agrees_with_the_native_curve(tmp_path):
    folder = tmp_path / "png"
    folder.mkdir()
    img = (np.random.default_rng(5).random((16, 16, 3)) * 255).astype(np.uint8)
    for f in (1, 2):
        cv2.imwrite(str(folder / f"p.{f:04d}.png"), img)
    native, _ = _run(tmp_path, folder / "p.####.png", "srgb", "linear")
    ocio, _ = _run(tmp_path, folder / "p.####.png", "sRGB - Texture", "linear")
    np.testing.assert_allclose(ocio, native, atol=2e-4)  # OCIO's LUT-free sRGB curve vs ours
    np.testing.assert_allclose(native, srgb_to_linear(img[..., ::-1] / 255.0), atol=1e-6)


def test_an_unknown_colour_space_is_a_validation_error_naming_it(exr_plate, tmp_path):
    folder, _ = exr_plate
    shot = tmp_path / "bad.yaml"
    shot.write_text(
        SHOT.format(plate=folder / "p.####.exr", cin="ACEScgg", cout="linear", out=tmp_path / "o.####.exr", fps=24)
    )
    with pytest.raises(ShotError, match=r"plate.colorspace: 'ACEScgg' is not a colour space of the OCIO config"):
        load_shot(shot)


def test_a_23976_shot_writes_24000_over_1001(exr_plate, tmp_path):
    folder, _ = exr_plate
    _, hdr = _run(tmp_path, folder / "p.####.exr", "auto", "linear", fps=23.976)
    fps = hdr["framesPerSecond"]
    assert (fps.numerator, fps.denominator) == (24000, 1001)


def test_an_hlg_video_read_as_auto_is_warned_about(tmp_path, caplog):
    """iPhone HDR video is HLG Rec.2020: validation says so instead of decoding it as sRGB in silence."""
    import logging

    import av

    path = tmp_path / "hlg.mp4"
    with av.open(str(path), "w") as out:
        s = out.add_stream("libx264", rate=30)
        s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
        s.codec_context.color_trc, s.codec_context.color_primaries = 18, 9
        for _ in range(3):
            for pk in s.encode(av.VideoFrame.from_ndarray(np.zeros((48, 64, 3), np.uint8), format="rgb24")):
                out.mux(pk)
        for pk in s.encode():
            out.mux(pk)
    shot = tmp_path / "v.yaml"
    shot.write_text(SHOT.format(plate=path, cin="auto", cout="linear", out=tmp_path / "o.####.exr", fps=30))
    caplog.set_level(logging.WARNING, "vfxmodal")
    load_shot(shot)
    assert "HLG (ARIB STD-B67), Rec.2020" in caplog.text and "plate.colorspace" in caplog.text


@pytest.mark.parametrize("channels", [None, 1, 3, 4])
@pytest.mark.parametrize("alpha", [False, True])
def test_8bit_srgb_frames_decode_in_one_pass_to_the_transfer_functions_values(channels, alpha):
    """Grey, BGR and BGRA 8-bit frames (as OpenCV reads them) to linear RGB(A): srgb_to_linear of
    code / 255 per channel, reordered to RGB, alpha 1 whatever the file's own."""
    from vfxmodal.math.colour import srgb8_to_linear_rgb

    rng = np.random.default_rng(channels or 0)
    shape = (7, 9) if channels is None else (7, 9, channels)
    img = rng.integers(0, 256, shape, dtype=np.uint8)
    got = srgb8_to_linear_rgb(img, alpha=alpha)
    lin = srgb_to_linear(img.astype(np.float32) * np.float32(1 / 255))
    rgb = np.repeat(lin.reshape(7, 9, 1), 3, axis=2) if lin.ndim == 2 or lin.shape[2] == 1 else lin[:, :, 2::-1]
    assert got.dtype == np.float32 and got.shape == (7, 9, 4 if alpha else 3)
    assert np.array_equal(got[:, :, :3], rgb)
    if alpha:
        assert (got[:, :, 3] == 1).all()
