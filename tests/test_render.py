"""Rendering shots end to end: read the EXRs back and check the physics, the files and the cache."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import OpenEXR
import pytest
import scipy.optimize

from vfxmodal.io.modefile import Mode, ModeSet, write_modes
from vfxmodal.io.synthetic_plates import write_sequence
from vfxmodal.math.synthetic import bar_scene

TIP = (136, 45)  # near the bar's free end, plate pixels

SHOT = """\
vfxmodal: 1
shot: ring
frames: 1001-1180
fps: 60
nodes:
  plate:
    op: read
    params: {{path: plate/plate.####.png, fps: 60}}
  {modes_node}
  poke:
    op: force_track
    params: {{kind: impulse, point: [{x}, {y}], direction: [0, 1], strength: 50, at: 1005}}
  sim:
    op: simulate
    inputs: {{modes: {modes_name}, forces: [poke]}}
  warp:
    op: warp
    inputs: {{image: plate, modes: {modes_name}, state: sim}}
  fill:
    op: inpaint
    inputs: {{image: warp}}
  out:
    op: write
    inputs: {{image: fill}}
    params: {{path: out/ring.####.exr, pixel: float}}
"""

FILE_MODES = "modes:\n    op: modes\n    params: {path: modes.exr}"
ANALYSIS = """plate_flow:
    op: flow
    inputs: {plate: plate}
  bank:
    op: mode_bank
    inputs: {flow: plate_flow}
  select:
    op: selector
    inputs: {bank: bank}
    params: {count: 2}"""


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    root = tmp_path_factory.mktemp("shot")
    scene = bar_scene(width=160, height=90, frames=120, seed=11)
    write_sequence(root / "plate", scene)
    shape = scene.shapes[0].astype(np.complex64)  # the first cantilever mode, 1 px at the tip
    write_modes(root / "modes.exr", ModeSet([Mode(3.0, 0.02, shape)], fps=60))
    (root / "ring.yaml").write_text(SHOT.format(modes_node=FILE_MODES, modes_name="modes", x=TIP[0], y=TIP[1]))
    (root / "analysed.yaml").write_text(
        SHOT.format(modes_node=ANALYSIS, modes_name="select", x=TIP[0], y=TIP[1]).replace("1001-1180", "1001-1030")
    )
    return root


def vfx(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "vfxmodal", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def channels(path):
    return {k: v.pixels for k, v in OpenEXR.File(str(path), separate_channels=True).channels().items()}


@pytest.fixture(scope="module")
def ring(project):
    res = vfx("render", project / "ring.yaml", "--cache", project / "cache")
    assert res.returncode == 0, res.stderr
    # progress lines, not one per frame, and the files written named as a sequence
    assert "render: 180/180 frames" in res.stderr and len(res.stderr.splitlines()) < 20
    assert "rendered 180 file(s): " in res.stderr and "ring.1001-1180#.exr" in res.stderr
    return project / "out"


def test_impulse_rings_at_the_mode_frequency_and_decays_with_its_damping(ring):
    # displacement from rest, y down (the layer is Nuke's y up)
    v = -np.array([channels(ring / f"ring.{f}.exr")["displacement.y"][TIP[1], TIP[0]] for f in range(1001, 1181)])
    assert np.abs(v[:5]).max() == 0  # at rest before the impulse at 1005
    t = np.arange(len(v)) / 60.0
    sel = t > 6 / 60.0

    def model(t, a, f, xi, phase):
        w = 2 * np.pi * f / np.sqrt(1 - xi**2)
        return a * np.exp(-xi * w * t) * np.sin(2 * np.pi * f * t + phase)

    (a, f, xi, _), _ = scipy.optimize.curve_fit(model, t[sel], v[sel], p0=[2.5, 3.0, 0.03, 0.0])
    assert abs(f - 3.0) / 3.0 < 0.02
    assert abs(xi - 0.02) / 0.02 < 0.02
    assert v[6] > 0  # pushed down (y down) first


def test_exr_files_follow_the_conventions(ring):
    f = OpenEXR.File(str(ring / "ring.1050.exr"), separate_channels=True)
    hdr = f.header()
    assert float(hdr["framesPerSecond"]) == 60 and hdr["owner"] == "vfxmodal"
    assert hdr["vfxmodal/shot"] == "ring" and hdr["vfxmodal/node"] == "out"
    assert hdr["compression"] == OpenEXR.ZIP_COMPRESSION
    tc = hdr["timeCode"]  # frame 1050 at 60 fps: SMPTE frame pairs, 00:00:17:15, first field
    assert (tc.hours, tc.minutes, tc.seconds, tc.frame, tc.fieldPhase) == (0, 0, 17, 15, False)
    ch = f.channels()
    from vfxmodal.nodes.warp import LAYERS

    assert set(ch) == {"R", "G", "B", "A", *LAYERS}
    assert all(ch[name].pixels.dtype == np.float32 for name in LAYERS)
    assert not [p for p in os.listdir(ring) if p.startswith(".tmp-")]


def test_two_renders_are_byte_identical(project, ring):
    res = vfx(
        "render",
        project / "ring.yaml",
        "--cache",
        project / "cache",
        "--frames",
        "1001-1020",
        "--set",
        f"out.path={project}/again/ring.####.exr",
    )
    assert res.returncode == 0, res.stderr
    for frame in range(1001, 1021):
        assert (project / "again" / f"ring.{frame}.exr").read_bytes() == (ring / f"ring.{frame}.exr").read_bytes()


def test_interrupted_render_resumes_with_skip_existing_and_no_truncated_frame(project):
    out = project / "killed"
    cmd = [
        sys.executable,
        "-m",
        "vfxmodal",
        "render",
        str(project / "ring.yaml"),
        "--cache",
        str(project / "cache"),
        "--set",
        f"out.path={out}/k.####.exr",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and (
        not out.exists() or len([p for p in os.listdir(out) if p.endswith(".exr") and not p.startswith(".")]) < 5
    ):
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = sorted(p for p in os.listdir(out) if p.endswith(".exr") and not p.startswith("."))
    assert 5 <= len(done) < 180, len(done)
    for p in done:  # every frame on disk is complete
        assert channels(out / p)["R"].shape == (90, 160)
    before = {p: os.stat(out / p).st_mtime_ns for p in done}
    res = subprocess.run(cmd + ["--skip-existing"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert f"skipped {len(done)} frame(s) already written" in res.stderr
    final = sorted(p for p in os.listdir(out) if p.endswith(".exr") and not p.startswith("."))
    assert len(final) == 180
    assert all(os.stat(out / p).st_mtime_ns == before[p] for p in done)  # not rewritten
    for p in final:
        assert channels(out / p)["R"].shape == (90, 160)


def test_changing_a_force_rerenders_without_rerunning_the_analysis(project):
    cache = project / "cache-analysis"
    first = vfx("render", project / "analysed.yaml", "--cache", cache, "--set", f"out.path={project}/a1/a.####.exr")
    assert first.returncode == 0, first.stderr
    assert "phase flow" in first.stderr and "cache hit" not in first.stderr
    info = vfx("info", project / "analysed.yaml", "--cache", cache)
    assert "select" in info.stdout and info.stdout.count("  cached") == 2  # mode_bank and selector
    second = vfx(
        "render",
        project / "analysed.yaml",
        "--cache",
        cache,
        "--set",
        "poke.strength=90",
        "--set",
        f"out.path={project}/a2/a.####.exr",
    )
    assert second.returncode == 0, second.stderr
    assert "cache hit: select" in second.stderr and "phase flow" not in second.stderr
    a = channels(project / "a1" / "a.1020.exr")["displacement.y"]
    b = channels(project / "a2" / "a.1020.exr")["displacement.y"]
    assert np.abs(b).max() == pytest.approx(1.8 * np.abs(a).max(), rel=1e-3)  # linear in the force


def test_failed_frames_are_listed_as_a_rerunnable_range(project):
    shot = project / "failing.yaml"
    shot.write_text((project / "ring.yaml").read_text().replace("1001-1180", "1001-1130"))
    (project / "fail").mkdir()
    for f in range(1121, 1131):  # a folder where the frame's file goes: those frames cannot be written
        (project / "fail" / f"f.{f}.exr").mkdir()
    res = vfx("render", shot, "--cache", project / "cache", "--set", f"out.path={project}/fail/f.####.exr")
    assert res.returncode == 1
    assert "10 frame(s) failed: 1121-1130" in res.stderr and "--frames 1121-1130" in res.stderr
    assert "frame 1121" in res.stderr
    assert sum((project / "fail" / f).is_file() for f in os.listdir(project / "fail")) == 120
