import logging

import cv2
import numpy as np
import pytest

from vfxmodal import Plate
from vfxmodal.errors import ParameterError, PlateError
from vfxmodal.io.synthetic_plates import write_sequence, write_video
from vfxmodal.math.synthetic import bar_scene


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    scene = bar_scene(width=96, height=64, frames=24, seed=3)
    root = tmp_path_factory.mktemp("plates")
    return scene, write_video(root / "small.mp4", scene), write_sequence(root / "seq", scene)


def test_video_reads_every_frame_and_warns_about_the_container_rate(small, caplog):
    scene, video, _ = small
    with caplog.at_level(logging.WARNING, logger="vfxmodal"):
        plate = Plate(video)
    assert plate.fps == scene.fps and plate.fps_source == "container"
    assert "container frame rate" in caplog.text
    frames = list(plate.iter_luma())
    assert len(frames) == plate.frame_count == scene.frames
    assert frames[0].shape == (64, 96) and frames[0].dtype == np.float32
    assert Plate(video, fps=1000).fps == 1000.0


@pytest.mark.parametrize("form", ["####", "%04d", "file"])
def test_sequence_patterns(small, form):
    scene, _, pattern = small
    path = pattern.replace("####", "1001") if form == "file" else pattern.replace("####", form)
    plate = Plate(path, fps=24)
    assert plate.frame_numbers[0] == 1001 and plate.frame_count == scene.frames


@pytest.mark.parametrize("options", [{}, {"roi": "10,8,64,48"}, {"downscale": 2}])
def test_a_region_of_the_luminance_is_the_whole_frames_crop_exactly(small, options):
    _, _, pattern = small
    plate = Plate(pattern, fps=24, frame_range="1001-1003", **options)
    region = (slice(3, 19), slice(5, 27))
    parts = list(plate.iter_luma(region=region))
    assert all(np.array_equal(w[region], p) for w, p in zip(plate.iter_luma(), parts, strict=True))
    assert parts[0].shape == (16, 22) and parts[0].flags["C_CONTIGUOUS"]


def test_trim_roi_and_downscale(small):
    scene, _, pattern = small
    full = next(Plate(pattern, fps=24).iter_luma())
    plate = Plate(pattern, fps=24, frame_range="1003-1010", roi="10,8,64,48", downscale=2)
    assert plate.frame_count == 8 and (plate.width, plate.height) == (32, 24)
    first = next(Plate(pattern, fps=24, frame_range="1003-1010", roi="10,8,64,48").iter_luma())
    assert first.shape == (48, 64)
    third = next(Plate(pattern, fps=24, frame_range="1001-1003").iter_luma())
    assert np.allclose(third, full)  # the range starts where it says
    assert plate.read_rgb().shape == (24, 32, 3)


def test_the_old_names_still_work_and_say_the_new_ones(small):
    _, _, pattern = small
    with pytest.warns(FutureWarning, match=r"Plate\(frames=\.\.\.\) is now Plate\(frame_range=\.\.\.\)"):
        plate = Plate(pattern, fps=24, frames="1003-1010")
    assert plate.frame_numbers == list(range(1003, 1011))
    with pytest.warns(FutureWarning, match=r"Plate.frames is now Plate.frame_count"):
        assert plate.frames == 8


def test_errors_name_the_file_and_what_was_expected(small, tmp_path):
    scene, video, pattern = small
    cases = [
        (lambda: Plate(tmp_path / "none.mp4"), PlateError, "no such file"),
        (lambda: Plate(pattern), PlateError, "pass --fps"),
        (lambda: Plate(pattern, fps=24, frame_range="900-1000"), PlateError, "outside the plate's frames"),
        (lambda: Plate(pattern, fps=24, frame_range="1001-1010x2"), ParameterError, "consecutive"),
        (lambda: Plate(pattern, fps=24, roi="0,0,500,10"), ParameterError, "does not fit"),
        (lambda: Plate(pattern, fps=-3), ParameterError, "positive frame rate"),
        (lambda: Plate(tmp_path / "notes.txt"), PlateError, "unknown plate type"),
    ]
    for make, kind, text in cases:
        with pytest.raises(kind, match=text):
            make()
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all")
    with pytest.raises(PlateError, match="junk.mp4"):
        Plate(junk)


def test_sequence_with_a_gap_or_a_mismatched_frame(small, tmp_path):
    scene, _, _ = small
    for i in (1, 2, 4):
        cv2.imwrite(str(tmp_path / f"gap.{i:04d}.png"), scene.render_u8(i))
    with pytest.raises(PlateError, match="missing"):
        Plate(tmp_path / "gap.####.png", fps=24)
    cv2.imwrite(str(tmp_path / "gap.0003.png"), np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(PlateError, match=r"gap\.0003\.png: frame 3 is 10x10"):
        list(Plate(tmp_path / "gap.####.png", fps=24).iter_luma())


def test_a_mask_can_be_a_png_alpha_or_an_exr(tmp_path):
    """A matte written from Nuke: PNG with the roto in alpha, or EXR with it in A."""
    import OpenEXR

    from vfxmodal.io.mask import read_mask

    scene = bar_scene(width=64, height=48, frames=2)
    plate = Plate(write_sequence(tmp_path / "p", scene), fps=60)
    m = np.zeros((48, 64), np.float32)
    m[10:30, 5:50] = 1.0
    rgba = np.zeros((48, 64, 4), np.uint8)
    rgba[..., 3] = (m * 255).astype(np.uint8)  # black colour, the matte in alpha
    cv2.imwrite(str(tmp_path / "alpha.png"), rgba)
    OpenEXR.File({}, {"R": m * 0, "G": m * 0, "B": m * 0, "A": m}).write(str(tmp_path / "m.exr"))
    OpenEXR.File({}, {"Y": m}).write(str(tmp_path / "y.exr"))
    for name in ("alpha.png", "m.exr", "y.exr"):
        assert np.array_equal(read_mask(tmp_path / name, plate), m), name


@pytest.mark.parametrize("kind", ["rgb", "grey", "rgba", "rgb16"])
def test_8bit_plates_decode_from_srgb_through_a_table_to_the_same_values(tmp_path, kind):
    """Every 8-bit code goes through a 256-entry table instead of the float curve: the same linear
    values bit for bit, with a ROI too; 16-bit plates keep the float path."""
    from vfxmodal.math.colour import srgb_to_linear

    rng = np.random.default_rng(7)
    shape = {"rgb": (40, 60, 3), "grey": (40, 60), "rgba": (40, 60, 4), "rgb16": (40, 60, 3)}[kind]
    dtype = np.uint16 if kind == "rgb16" else np.uint8
    img = rng.integers(0, np.iinfo(dtype).max + 1, shape).astype(dtype)
    img.flat[:256] = np.arange(256)  # every 8-bit code
    for f in (1, 2):
        cv2.imwrite(str(tmp_path / f"p.{f:04d}.png"), img)
    for roi in (None, "5,4,30,20"):
        plate = Plate(str(tmp_path / "p.####.png"), fps=24, roi=roi)
        for colorspace in ("auto", "srgb"):
            linear = plate.read_linear_rgb(1, colorspace)
            assert linear.dtype == np.float32 and linear.shape == (*plate.read_rgb(1).shape[:2], 3)
            assert np.array_equal(linear, srgb_to_linear(plate.read_rgb(1)))
        assert np.array_equal(plate.read_linear_rgb(1, "linear"), plate.read_rgb(1))


def test_a_video_gives_each_frames_picture_type_and_a_sequence_none(small, tmp_path):
    """frame_types: the decoder's I/P/B for every read frame, aligned with a trimmed range (x264
    codes a reference frame, then up to three B frames); an image sequence has none."""
    scene, _, seq = small
    video = write_video(tmp_path / "h264.mp4", scene, "h264-crf23")
    every = Plate(video, fps=24).frame_types()
    assert every is not None and len(every) == scene.frames
    assert every[0] == 1 and set(every.tolist()) == {1, 2, 3}  # measured: 11 B frames of 24 (adaptive)
    assert Plate(video, fps=24, frame_range="3-20").frame_types().tolist() == every[2:20].tolist()
    assert Plate(seq, fps=24).frame_types() is None
