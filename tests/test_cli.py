"""The command line, driven as a user would, and the mode-file contract checker."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from vfxmodal import Plate, read_mask, read_modes, write_modes
from vfxmodal.app.cli import main
from vfxmodal.errors import ModeFileError
from vfxmodal.io.modefile import Mode, ModeSet

CHECKER = Path(__file__).resolve().parents[2] / "shared" / "tools" / "check-mode-file"


def run(*args):
    return subprocess.run([sys.executable, "-m", "vfxmodal", *map(str, args)], capture_output=True, text=True)


def test_modes_command_writes_a_contract_mode_file_json_and_report(bar, tmp_path):
    scene, video = bar
    mask = tmp_path / "mask.png"
    cv2.imwrite(str(mask), (scene.mask > 0.5).astype(np.uint8) * 255)
    out = tmp_path / "modes.exr"
    res = run(
        "modes", video, "--fps", 60, "--mask", mask, "--count", 3, "-o", out, "--json", "--report", tmp_path / "report"
    )
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)  # stdout holds the JSON alone; progress went to stderr
    assert "phase flow" in res.stderr
    assert summary["fps"] == 60 and summary["frames"] == 300 and summary["resolution"] == [384, 216]
    assert [round(m["frequency"]) for m in summary["modes"]] == [2, 6, 11]
    modes = read_modes(out)
    assert [m.frequency for m in modes.modes] == [m["frequency"] for m in summary["modes"]]
    assert modes.fps == 60 and modes.shape == (216, 384)
    for name in ("spectrum.png", "modes.png", "spectrum.csv", "candidates.csv"):
        assert (tmp_path / "report" / name).stat().st_size > 0
    verdicts = [line.split(",", 2)[2] for line in (tmp_path / "report" / "candidates.csv").read_text().splitlines()[1:]]
    assert verdicts.count("mode") == 3 and all(v == "mode" or v.startswith("not a mode: ") for v in verdicts)
    assert cv2.imread(str(tmp_path / "report" / "modes.png")).shape[1] == 3 * 360
    # the filmed motion of each mode (px at its most moving pixel) follows the truth's coordinate
    motion = np.loadtxt(tmp_path / "report" / "motion.csv", delimiter=",", skiprows=1)
    assert motion.shape == (300, 4) and (tmp_path / "report" / "motion.png").stat().st_size > 10_000
    for k, m in enumerate(summary["modes"]):
        truth = scene.q[:, int(np.argmin(abs(scene.frequencies - m["frequency"])))]
        corr = abs(np.corrcoef(motion[:, 1 + k], truth)[0, 1])
        assert corr > 0.95, (m["frequency"], corr)  # measured 0.987, 0.974, 0.968 (MPEG-4, noise)
    assert "prediction check: " in res.stderr
    assert "rendered from the prediction" in res.stderr and (tmp_path / "report" / "prediction.png").stat().st_size > 0
    # the object's matte beside the mode file: the bar (not the mask's every pixel), given back with --mask
    matte = read_mask(tmp_path / "modes.matte.png", Plate(video, fps=60))
    bar = scene.mask > 0.5
    assert (matte[bar] > 0.5).mean() > 0.9 and (matte[~bar] > 0.5).sum() == 0  # measured 0.99, 0
    assert np.array_equal(matte > 0.5, modes.objects > 0)
    if CHECKER.exists():
        js = tmp_path / "modes.json"
        js.write_text(res.stdout)
        check = subprocess.run([sys.executable, CHECKER, out, "--json", js], capture_output=True, text=True)
        assert check.returncode == 0, check.stdout + check.stderr


@pytest.mark.parametrize(
    "args,message",
    [
        (["modes", "{tmp}/missing.mp4", "--fps", "60"], "missing.mp4: no such file"),
        (["modes", "{video}", "--fps", "abc"], "--fps: expected a number"),
        (["modes", "{video}", "--fps", "60", "--freqs", "6,x"], "freqs: expected frequencies"),
        (["modes", "{video}", "--fps", "60", "--fmin", "50"], "outside 0-30 Hz"),
        (["modes", "{video}", "--fps", "60", "--mask", "{tmp}/small.png"], "must be the size of the plate"),
        (["modes", "{video}", "--fps", "60", "--freqs", "45"], "above the Nyquist limit"),
        (["modes", "{video}", "--fps", "60", "--frames", "1-5"], "at least 16"),
        (["modes", "{video}", "--fps", "0"], "vfxmodal: error: --fps: expected a positive value, got '0'"),
        (["modes", "{video}", "--fps", "60", "--count"], "vfxmodal: error: --count: expected one argument"),
    ],
)
def test_user_mistakes_exit_2_with_one_clear_line_and_no_output(bar, tmp_path, args, message):
    _, video = bar
    cv2.imwrite(str(tmp_path / "small.png"), np.zeros((10, 10), np.uint8))
    out = tmp_path / "out.exr"
    argv = [a.format(tmp=tmp_path, video=video) for a in args] + ["-o", str(out)]
    res = run(*argv)
    assert res.returncode == 2
    assert message in res.stderr and "Traceback" not in res.stderr
    # one line, as docs/cli.md promises: no usage block, the flag named once
    errors = [line for line in res.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith("vfxmodal: error: ") and "usage:" not in res.stderr, res.stderr
    assert errors[0].count("--fps") <= 1 and errors[0].count("--count") <= 1
    assert not out.exists() and not list(tmp_path.glob(".tmp-*"))


def test_demo_runs_and_recovers_its_modes(tmp_path, capsys):
    assert main(["demo", str(tmp_path / "demo")]) == 0
    captured = capsys.readouterr()
    text = captured.out
    # progress, not a line per frame (it printed 180 "wrote" lines), and every path absolute
    lines = captured.err.splitlines()
    assert len(lines) < 40 and not any("demo.1001.exr" in line for line in lines), lines
    assert any(line.startswith("vfxmodal: render: 180/180 frames") for line in lines)
    render = next(line for line in text.splitlines() if line.startswith("render"))
    assert render.split()[1] == str(tmp_path / "demo" / "render" / "demo.####.exr")
    assert (tmp_path / "demo" / "modes.exr").exists() and (tmp_path / "demo" / "report" / "modes.png").exists()
    frames = sorted((tmp_path / "demo" / "render").glob("demo.*.exr"))
    assert len(frames) == 180  # scenes/demo.yaml rendered
    import OpenEXR

    v = OpenEXR.File(str(frames[18]), separate_channels=True).channels()["displacement.y"].pixels
    assert -v[135, 420] == pytest.approx(5.95, abs=0.3)  # y up  # eased (flat bezier tangents) to ~6 px by frame 1019
    errors = [
        float(line.split()[4])
        for line in text.splitlines()
        if line.strip().endswith(tuple("0123456789")) and "MAC" in line
    ]
    assert len(errors) == 3 and max(abs(e) for e in errors) < 0.5
    # the README's next step, `vfxmodal view` on the demo plate, finds the analysis in the default cache
    from vfxmodal.app.viewer import plate_analysis

    demo = tmp_path / "demo" / "plate"
    graph = plate_analysis(str(demo / "plate.####.png"), 60.0, str(demo / "mask.png"))
    graph.evaluate("bank", 1)
    assert graph.stats["disk_hits"] and not graph.stats["computed"], graph.stats


def test_mode_file_round_trip_and_bad_files(tmp_path):
    rng = np.random.default_rng(0)
    shapes = [
        (rng.standard_normal((8, 12, 2)) + 1j * rng.standard_normal((8, 12, 2))).astype(np.complex64) for _ in range(2)
    ]
    ms = ModeSet([Mode(9.5, 0.01, shapes[0], False, 0.2), Mode(3.25, 0.02, shapes[1])], fps=1000, roi="1,2,12,8")
    path = tmp_path / "m.exr"
    write_modes(path, ms)
    back = read_modes(path)
    assert [m.frequency for m in back.modes] == [3.25, 9.5]  # written in ascending frequency
    assert np.array_equal(back.modes[1].shape, shapes[0]) and not back.modes[1].damping_resolved
    assert back.roi == "1,2,12,8" and back.fps == 1000
    assert back.objects is None  # no object known: no matte channel
    # format 3: each part carries its object's matte and label; the labels come back as objects
    objects = np.zeros((8, 12), np.uint8)
    objects[1:4, 2:9], objects[5:7, 1:11] = 1, 2
    two = ModeSet([Mode(3.25, 0.02, shapes[1], object=2), Mode(9.5, 0.01, shapes[0])], fps=1000, objects=objects)
    write_modes(path, two)
    back = read_modes(path)
    assert np.array_equal(back.objects, objects) and [m.object for m in back.modes] == [2, 1]
    import OpenEXR

    part = OpenEXR.File(str(path), separate_channels=True).parts[0]
    assert part.header["vfxmodal/format"] == 4 and part.header["vfxmodal/object"] == 2
    assert np.array_equal(part.channels["matte"].pixels, (objects == 2).astype(np.float32))
    # format 4: each part says whether it is a standing mode or an operating shape
    assert part.header["vfxmodal/kind"] == "mode"
    running = ModeSet([Mode(3.25, 0.0, shapes[1], False, kind="operating"), Mode(9.5, 0.01, shapes[0])], fps=1000)
    write_modes(path, running)
    assert [m.kind for m in read_modes(path).modes] == ["operating", "mode"]
    # a format-3 file (no kind) reads as modes; a kind nobody knows is refused, naming the part
    f = OpenEXR.File(str(path), separate_channels=True)
    for p in f.parts:
        p.header["vfxmodal/format"] = 3
        del p.header["vfxmodal/kind"]
    f.write(str(tmp_path / "old.exr"))
    assert [m.kind for m in read_modes(tmp_path / "old.exr").modes] == ["mode", "mode"]
    f.parts[1].header["vfxmodal/kind"] = "wobble"
    f.write(str(tmp_path / "odd.exr"))
    with pytest.raises(ModeFileError, match=r"odd.exr: part 1 .*vfxmodal/kind must be one of mode, operating"):
        read_modes(tmp_path / "odd.exr")
    (tmp_path / "bad.exr").write_bytes(b"nope")
    with pytest.raises(ModeFileError, match="bad.exr"):
        read_modes(tmp_path / "bad.exr")
    with pytest.raises(ModeFileError, match="no such mode file"):
        read_modes(tmp_path / "none.exr")


def test_roi_and_downscale_are_recorded_in_the_mode_file(bar, tmp_path):
    scene, video = bar
    out = tmp_path / "roi.exr"
    res = run("-q", "modes", video, "--fps", 60, "--roi", "40,60,320,96", "--downscale", 2, "--count", 1, "-o", out)
    assert res.returncode == 0, res.stderr
    modes = read_modes(out)
    assert modes.shape == (48, 160) and modes.roi == "40,60,320,96" and modes.downscale == 2.0
    assert modes.modes[0].frequency == pytest.approx(2.5, abs=0.1)


def test_a_plate_with_no_mode_still_gets_its_report(tmp_path, capsys):
    """ "no mode found" left the user nothing to look at: with --report the spectrum and the candidates
    (none here: a still plate with sensor noise) are written, the error is the same one line, exit 2,
    and no mode file is written."""
    rng = np.random.default_rng(7)
    for f in range(1, 61):
        cv2.imwrite(str(tmp_path / f"still.{f:04d}.png"), (128 + rng.normal(0, 2, (48, 64))).astype(np.uint8))
    out, report = tmp_path / "m.exr", tmp_path / "report"
    code = main(["modes", str(tmp_path / "still.####.png"), "--fps", "60", "-o", str(out), "--report", str(report)])
    err = capsys.readouterr().err
    assert code == 2 and [line for line in err.splitlines() if "error:" in line][0].endswith(
        "no mode found between 0 and 30 Hz: no spectral peak rises 8 dB above the noise floor with pixels moving "
        "in phase; check the capture rate (--fps, or the read node's fps), widen the band, or give frequencies "
        "(--freqs)"
    )
    assert "no mode; wrote the report" in err and not out.exists()
    assert (report / "spectrum.png").stat().st_size > 10_000 and not (report / "modes.png").exists()
    assert (report / "candidates.csv").read_text().splitlines()[0] == "frequency_hz,db_over_floor,verdict"
    assert len((report / "spectrum.csv").read_text().splitlines()) == 1 + 31  # header + bins 0..30 Hz


def test_an_old_option_spelling_still_works_and_names_the_new_one(caplog):
    from vfxmodal.app.cli import build_parser

    with caplog.at_level("WARNING", logger="vfxmodal"):
        args = build_parser().parse_args(["modes", "plate.mp4", "--workers", "3"])
    assert args.dask_workers == 3
    assert "--workers is now --dask-workers" in caplog.text
    caplog.clear()
    assert build_parser().parse_args(["render", "shot.yaml", "--dask-workers", "2"]).dask_workers == 2
    assert caplog.text == ""
