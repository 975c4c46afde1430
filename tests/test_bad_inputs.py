"""Bad input, of every kind a user can give: one clear error line each, a non-zero exit, no traceback,
and nothing left behind.

Each case is (id, what to run, the error it must print). Shot cases edit a good shot (``GOOD``, in a
folder with a plate, a mode file, an element and a track); the others call the CLI on bad flags,
plates, track files, mode files and cache folders. The table is the contract: add a row when a new
mistake is found.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from staging import GOOD

from vfxmodal.app import cli

ANALYSIS = """\
  long: {op: read, params: {path: long.####.png, fps: 60}}
  flow: {op: flow, inputs: {plate: long}}
  bank: {op: mode_bank, inputs: {flow: flow}}
  pick: {op: selector, inputs: {bank: bank}, params: {PICK}}
"""

TRACK = """\
  trk: {op: track, inputs: {plate: plate}, params: {TRACK}}
  push: {op: force_track, inputs: {track: trk}, params: {follow: position}}
"""

RIDE = "  r: {{op: attach, inputs: {{image: warp, modes: modes, state: sim}}, params: {}}}\n"

BOMB = "vfxmodal: 1\na: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
    for p, c in zip("abcdefgh", "bcdefghi", strict=True)
)


def edit(old: str, new: str, base: str = GOOD) -> str:
    assert old in base, old
    return base.replace(old, new, 1)


# (id, shot text, the error line it must give)
SHOTS = [
    ("schema", edit("vfxmodal: 1", "vfxmodal: 2"), "vfxmodal: expected schema version 1, got 2 (t.yaml line 1)"),
    ("frames", edit("frames: 1001-1010", "frames: soon"), "frames: expected a frame range like 1001-1100, got 'soon'"),
    ("fps", edit("fps: 24", "fps: -1"), "fps: expected a positive frame rate, got -1 (t.yaml line 4)"),
    ("top-key", GOOD + "colour: red\n", "unknown top-level key 'colour'"),
    ("op", edit("op: simulate", "op: simulat"), "sim: unknown op 'simulat'"),
    ("node-not-map", GOOD + "  odd: 3\n", "odd: expected a mapping with an 'op'"),
    ("node-key", edit("    op: simulate", "    op: simulate\n    colour: red"), "sim: unknown key 'colour'"),
    ("params-not-map", edit("params: {path: modes.exr}", "params: [modes.exr]"), "modes.params: expected a mapping"),
    ("inputs-not-map", edit("inputs: {image: warp}", "inputs: [warp]"), "out.inputs: expected a mapping of input"),
    ("number", edit("strength: 5,", "strength: abc,"), "poke.strength: expected a number, got 'abc' (t.yaml line 14)"),
    ("param", edit("at: 1002}", "at: 1002, wind: 3}"), "poke.wind: unknown parameter of force_track"),
    ("choice", edit("kind: impulse", "kind: shove"), "poke.kind: expected one of force, impulse, pull, got 'shove'"),
    ("no-node", edit("forces: [poke]", "forces: [nudge]"), "sim.inputs.forces: no node named 'nudge' in the shot"),
    ("no-input", edit("inputs: {image: warp}", "inputs: {imag: warp}"), "out.inputs.imag: write has no input 'imag'"),
    ("kind", edit("state: sim}", "state: modes}"), "warp.inputs.state: expects state, but modes (modes) gives modes"),
    ("one-node", edit("{image: warp}", "{image: [warp, warp]}"), "out.inputs.image: takes one node, got 2"),
    ("unconnected", edit("    inputs: {image: warp}", "    inputs: {}"), "out.inputs.image: required input (image) is"),
    ("variable", edit("path: modes.exr", 'path: "${NOPE}/modes.exr"'), "${{NOPE}} is not set"),
    ("keys", edit("point: [10, 10]", "point: {keys: [[1001, 5]]}"), "poke.point: expected keys with [x, y] values"),
    (
        "enabled",
        edit("    op: simulate", "    op: simulate\n    enabled: maybe"),
        "sim.enabled: expected true or false",
    ),
    ("pattern", edit("out/t.####.exr", "out/t.exr"), "out.path: expected a frame pattern like render.####.exr"),
    (
        "not-exr",
        edit("out/t.####.exr", "out/t.####.png"),
        "out.path: write makes EXR files; expected a name ending .exr",
    ),
    ("into-file", edit("out/t.####.exr", "robot.png/t.####.exr"), "robot.png is a file, not a folder"),
    (
        "same-out",
        GOOD + "  out2: {op: write, inputs: {image: warp}, params: {path: out/t.%04d.exr}}\n",
        "out2.path: out writes the same files",
    ),
    ("no-modes", edit("path: modes.exr", "path: gone.exr"), "modes.path: {d}/gone.exr: no such file (t.yaml line 11)"),
    (
        "no-plate",
        edit("path: plate.####.png", "path: nothing.####.png"),
        "plate.path: {d}/nothing.####.png: no files on disk match",
    ),
    (
        "time-scale",
        edit("forces: [poke]}", "forces: [poke]}\n    params: {time_scale: 0}"),
        "sim.time_scale: expected > 0, got 0",
    ),
    (
        "damping-len",
        edit("forces: [poke]}", "forces: [poke]}\n    params: {damping: [0.1, 0.2, 0.3]}"),
        "sim.damping: expected one value or 2 (one per mode",
    ),
    (
        "damping-neg",
        edit("forces: [poke]}", "forces: [poke]}\n    params: {damping: -0.01}"),
        "sim.damping: expected >= 0, got -0.01",
    ),
    ("mass-zero", edit("forces: [poke]}", "forces: [poke]}\n    params: {mass: 0}"), "sim.mass: expected > 0, got 0"),
    ("no-at", edit(", at: 1002}", "}"), "poke.at: an impulse needs the frame it happens at"),
    ("at-outside", edit("at: 1002}", "at: 2002}"), "poke.at: frame 2002 is outside the shot's frames 1001-1010"),
    # validate knows the modes' frame, as the render does (issue 22: it used to pass, and render refused)
    (
        "point-outside",
        edit("point: [10, 10]", "point: [900, 80]"),
        "sim.forces: poke: point (900, 80) is outside the 480x270 frame",
    ),
    (
        "zero-dir",
        edit("strength: 5,", "strength: 5, direction: [0, 0],"),
        "poke.direction: a direction must not be zero",
    ),
    (
        "release",
        edit("kind: impulse", "kind: pull").replace("at: 1002}", "at: 1005, release: 1003}"),
        "poke.release: frame 1003 is not after",
    ),
    ("no-point", edit("point: [10, 10], ", ""), "poke.point: give point, points, or a track to follow"),
    ("dup-node", GOOD + "  sim:\n    op: simulate\n", "nodes.sim: given twice (lines 15 and 25)"),
    ("dup-param", edit("strength: 5,", "strength: 5, strength: 6,"), "nodes.poke.params.strength: given twice"),
    ("alias-bomb", BOMB, "YAML aliases expand to too much); refused"),
    ("not-yaml", "vfxmodal: 1\nnodes: {a: [}\n", "not valid YAML"),
    ("empty", "", "expected a mapping with vfxmodal, shot, frames, fps and nodes"),
    (
        "cycle",
        GOOD + "  a: {op: inpaint, inputs: {image: b}}\n  b: {op: inpaint, inputs: {image: a}}\n",
        "inputs form a cycle: a -> b -> a",
    ),
    (
        "disabled-first",
        GOOD + "  m: {op: modes, enabled: false, params: {path: modes.exr}}\n",
        "m.enabled: a disabled node passes its first input",
    ),
    (
        "hold",
        GOOD + "  f: {op: frame, inputs: {plate: plate}, params: {hold_plate_frame: 999}}\n",
        "f.hold_plate_frame: frame 999 is outside the plate's frames 1001-1010",
    ),
    (
        "rest",
        edit("state: sim}", "state: sim}\n    params: {rest_plate_frame: 5000}"),
        "warp.rest_plate_frame: frame 5000 is outside the plate's",
    ),
    (
        "matte",
        GOOD + "  f: {op: frame, inputs: {plate: plate}, params: {matte: robot.png}}\n",
        "f.matte: {d}/robot.png is 8x8, the plate is 480x270",
    ),
    ("mix", GOOD + "  m: {op: merge, inputs: {a: warp, b: warp}, params: {mix: 2}}\n", "m.mix: expected <= 1, got 2"),
    (
        "clean",
        GOOD + "  i: {op: inpaint, inputs: {image: warp}, params: {method: clean}}\n",
        "i.method: method clean needs the clean input",
    ),
    (
        "element",
        GOOD + RIDE.format("{element: track.csv, point: [1, 1]}"),
        "r.element: {d}/track.csv: cannot read this image",
    ),
    (
        "start-end",
        GOOD + RIDE.format("{element: robot.png, point: [1, 1], start: 9, end: 3}"),
        "r.end: frame 3 is before start 9",
    ),
    (
        "nyquist",
        GOOD + ANALYSIS.replace("{PICK}", "{fmax: 45}"),
        "pick.fmax: 45 Hz is outside 0-30 Hz (the Nyquist limit at 60 fps)",
    ),
    (
        "fmin-fmax",
        GOOD + ANALYSIS.replace("{PICK}", "{fmin: 9, fmax: 4}"),
        "pick.fmin: fmin (9 Hz) must be below fmax (4 Hz)",
    ),
    (
        "freqs",
        GOOD + ANALYSIS.replace("{PICK}", "{freqs: 'a lot'}"),
        "pick.freqs: expected frequencies in Hz or ranges",
    ),
    (
        "freqs-nyquist",
        GOOD + ANALYSIS.replace("{PICK}", "{freqs: '3,70'}"),
        "pick.freqs: 70 Hz is above the Nyquist limit 30 Hz",
    ),
    (
        # a number where frequencies are expected works, and replaces the band (issue 22's three tries)
        "freqs-number",
        GOOD + ANALYSIS.replace("{PICK}", "{freqs: 70, fmin: 1}"),
        "pick.freqs: 70 Hz is above the Nyquist limit 30 Hz at 60 fps (a higher mode appears aliased below it; "
        "check the capture rate: --fps, or the read node's fps)",
    ),
    ("freqs-type", GOOD + ANALYSIS.replace("{PICK}", "{freqs: {a: 1}}"), "pick.freqs: expected frequencies like 64"),
    ("count", GOOD + ANALYSIS.replace("{PICK}", "{count: 0}"), "pick.count: expected >= 1, got 0"),
    (
        "short",
        GOOD + ANALYSIS.replace("{PICK}", "{}").replace("plate: long", "plate: plate"),
        "flow.plate_frames: 10 frames; modal analysis needs at least 16",
    ),
    (
        "flow-range",
        GOOD
        + ANALYSIS.replace("{PICK}", "{}").replace(
            "{plate: long}}", "{plate: long}, params: {plate_frames: 900-1005}}"
        ),
        "flow.plate_frames: 900-1005 is outside the plate's frames 1001-1030",
    ),
    (
        "sigma",
        GOOD + ANALYSIS.replace("{PICK}", "{}").replace("{plate: long}}", "{plate: long}, params: {sigma: -1}}"),
        "flow.sigma: expected >= 0, got -1",
    ),
    (
        "mask",
        GOOD + ANALYSIS.replace("{PICK}", "{}").replace("{plate: long}}", "{plate: long}, params: {mask: none.png}}"),
        "flow.mask: {d}/none.png: no such file",
    ),
    (
        "mask-size",
        GOOD + ANALYSIS.replace("{PICK}", "{}").replace("{plate: long}}", "{plate: long}, params: {mask: robot.png}}"),
        "flow.mask: {d}/robot.png is 8x8, the plate is 80x60",
    ),
    (
        "track-out",
        GOOD + TRACK.replace("{TRACK}", "{points: [[900, 10]]}"),
        "trk.points: [900, 10] is outside the 480x270 plate",
    ),
    ("track-path", GOOD + TRACK.replace("{TRACK}", "{source: csv}"), "trk.path: source csv needs a path"),
    (
        "track-file",
        GOOD + TRACK.replace("{TRACK}", "{source: csv, path: modes.exr}"),
        "trk.path: {d}/modes.exr: not a text track file",
    ),
    (
        "track-columns",
        GOOD + TRACK.replace("{TRACK}", "{source: csv, path: bad.csv}"),
        "a CSV track needs the columns frame, x, y",
    ),
    (
        "track-nuke",
        GOOD + TRACK.replace("{TRACK}", "{source: nuke, path: bad.nk}"),
        "trk.path: {d}/bad.nk line 1: expected 'frame x y'",
    ),
    (
        "follow",
        GOOD + TRACK.replace("{TRACK}", "{points: [[10, 10]]}").replace("{follow: position}", "{point: [1, 1]}"),
        "push.follow: a track input needs follow position",
    ),
    ("mode-file-bad", edit("path: modes.exr", "path: track.csv"), "modes.path: {d}/track.csv: cannot read this EXR"),
    ("mode-file-empty", edit("path: modes.exr", "path: empty.exr"), "cannot read this EXR"),
]

# (id, argv with {d} for the staged folder, the error line)
FLAGS = [
    (
        "render-frames",
        ["render", "{d}/t.yaml", "--frames", "990-1005"],
        "--frames: 990-1000 outside the shot's frames 1001-1010",
    ),
    (
        "render-frames-text",
        ["render", "{d}/t.yaml", "--frames", "soon"],
        "--frames: expected a frame range like 1001-1100",
    ),
    (
        "set-syntax",
        ["validate", "{d}/t.yaml", "--set", "poke.strength"],
        "--set 'poke.strength': expected node.param=value",
    ),
    ("set-node", ["validate", "{d}/t.yaml", "--set", "nope.strength=1"], "--set 'nope.strength=1': no node 'nope'"),
    (
        "set-value",
        ["validate", "{d}/t.yaml", "--set", "poke.strength=[1"],
        "poke.strength: expected a number, got '[1'",
    ),
    ("shot-missing", ["validate", "{d}/none.yaml"], "{d}/none.yaml: no such shot file"),
    ("shot-folder", ["validate", "{d}"], "{d}: is a folder, expected a shot file"),
    ("modes-fps", ["modes", "{d}/plate.####.png", "--fps", "-3"], "--fps: expected a positive value, got '-3'"),
    (
        "modes-both",
        ["modes", "{d}/plate.####.png", "--fps", "60", "--fmin", "2", "--freqs", "5"],
        "--freqs picks its own frequencies",
    ),
    ("modes-out", ["modes", "{d}/plate.####.png", "--fps", "60", "-o", "{d}/m.png"], "-o: a mode file is an EXR; got"),
    (
        "modes-roi",
        ["modes", "{d}/plate.####.png", "--fps", "60", "--roi", "1,2,3"],
        "roi: expected X,Y,W,H with W,H > 0",
    ),
    (
        "modes-roi-big",
        ["modes", "{d}/plate.####.png", "--fps", "60", "--roi", "0,0,900,10"],
        "roi: 0,0,900,10 does not fit inside the 480x270 plate",
    ),
    (
        "modes-downscale",
        ["modes", "{d}/plate.####.png", "--fps", "60", "--downscale", "0"],
        "--downscale: expected a positive value",
    ),
    (
        "modes-count",
        ["modes", "{d}/plate.####.png", "--fps", "60", "--count", "0"],
        "--count: expected a positive value, got '0'",
    ),
    ("modes-short", ["modes", "{d}/plate.####.png", "--fps", "60"], "10 frames; modal analysis needs at least 16"),
    (
        "modes-mask",
        ["modes", "{d}/long.####.png", "--fps", "60", "--mask", "{d}/robot.png"],
        "the mask is 8x8, but the plate",
    ),
    (
        "modes-still",
        ["modes", "{d}/still.####.png", "--fps", "60"],
        "still.####.png: no mode found between 0 and 30 Hz",
    ),
    (
        "modes-range",
        ["modes", "{d}/long.####.png", "--fps", "60", "--frames", "1-20"],
        "frames 1-20 are outside the plate's frames 1001-1030",
    ),
    ("plate-missing", ["modes", "{d}/nothing.mp4"], "{d}/nothing.mp4: no such file"),
    ("plate-not-video", ["modes", "{d}/fake.mp4"], "{d}/fake.mp4: cannot open this video"),
    ("plate-type", ["modes", "{d}/track.csv"], "unknown plate type '.csv'"),
    ("plate-gap", ["modes", "{d}/gap.####.png", "--fps", "60"], "frames missing from the sequence: 1003"),
    ("plate-size", ["modes", "{d}/mixed.####.png", "--fps", "60"], "frame 1002 is 20x10, but the plate is 480x270"),
    ("plate-single", ["modes", "{d}/robot.png", "--fps", "60"], "a single image is not a plate"),
    ("plate-no-fps", ["modes", "{d}/plate.####.png"], "an image sequence carries no frame rate; pass --fps HZ"),
    (
        "cache-size",
        ["cache", "prune", "--cache", "{d}/c", "--max-size", "lots"],
        "--max-size: expected a size like 20G",
    ),
    ("cache-all", ["cache", "prune", "--cache", "{d}/c", "--all", "--max-size", "1G"], "--all removes everything"),
    ("cache-file", ["cache", "info", "--cache", "{d}/robot.png"], "--cache: {d}/robot.png is a file, not a folder"),
    (
        "render-cache-file",
        ["render", "{d}/t.yaml", "--cache", "{d}/robot.png"],
        "--cache: {d}/robot.png is a file, not a folder",
    ),
]


@pytest.fixture
def folder(staged: Path) -> Path:
    (staged / "t.yaml").write_text(GOOD)
    (staged / "bad.csv").write_text("time;u;v\n1;2;3\n")
    (staged / "bad.nk").write_text("this is not a track\n")
    (staged / "empty.exr").write_bytes(b"")
    (staged / "fake.mp4").write_text("not a video")
    rng = np.random.default_rng(5)
    for f in range(1001, 1031):
        cv2.imwrite(str(staged / f"long.{f}.png"), (rng.random((60, 80)) * 255).astype(np.uint8))
        cv2.imwrite(str(staged / f"still.{f}.png"), np.full((60, 80), 128, np.uint8))
    for f in (1001, 1002, 1004):
        cv2.imwrite(str(staged / f"gap.{f}.png"), np.zeros((10, 20), np.uint8))
    for f in range(1001, 1021):
        cv2.imwrite(str(staged / f"mixed.{f}.png"), np.zeros((10, 20) if f == 1002 else (270, 480), np.uint8))
    return staged


def _listing(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    return code, err


def _errors(err: str) -> list[str]:
    return [line for line in err.splitlines() if "error:" in line]


@pytest.mark.parametrize("name,text,message", SHOTS, ids=[s[0] for s in SHOTS])
def test_a_bad_shot_is_one_clear_line(folder, capsys, name, text, message):
    shot = folder / "t.yaml"
    shot.write_text(text)
    before = _listing(folder)
    code, err = _run(["validate", str(shot), "--cache", str(folder / "c")], capsys)
    assert code == 2, err
    assert message.format(d=folder) in err, err
    assert len(_errors(err)) == 1, err
    assert "Traceback" not in err
    code, err2 = _run(["render", str(shot), "--cache", str(folder / "c")], capsys)  # render refuses the same way
    assert code == 2 and _errors(err2) == _errors(err)
    assert _listing(folder) == before  # nothing written


@pytest.mark.parametrize("name,argv,message", FLAGS, ids=[f[0] for f in FLAGS])
def test_a_bad_flag_plate_or_file_is_one_clear_line(folder, capsys, name, argv, message):
    argv = [a.format(d=folder) for a in argv]
    before = _listing(folder)
    code, err = _run(["-q", *argv], capsys)
    assert code == 2, err
    assert message.format(d=folder) in err, err
    assert len(_errors(err)) == 1, err
    assert "Traceback" not in err
    assert _listing(folder) == before


def test_the_table_is_long_enough():
    assert len(SHOTS) + len(FLAGS) >= 60
