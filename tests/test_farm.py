"""Shots on the farm: an Open Job Description job that `openjd check` accepts and `openjd run` renders
byte for byte as `vfxmodal render` does."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from vfxmodal.app.cli import main
from vfxmodal.app.farm import chunks

SCENES = Path(__file__).resolve().parents[1] / "scenes"


def test_chunks_cover_the_frames_and_the_last_one_is_short():
    assert chunks(list(range(1001, 1024)), 10) == ["1001-1010", "1011-1020", "1021-1023"]
    assert chunks([1001, 1002, 1005, 1006, 1007], 2) == ["1001-1002", "1005-1006", "1007"]
    assert chunks(list(range(1, 4)), 100) == ["1-3"]


def _openjd() -> str:
    exe = Path(sys.executable).parent / "openjd"
    if exe.exists():
        return str(exe)
    if os.environ.get("CI"):
        pytest.fail("openjd (openjd-cli) is not installed in CI: the test extra has it")
    pytest.skip("openjd-cli is not installed (pip install -e '.[test]')")


def test_the_job_runs_in_openjd_as_vfxmodal_render(staged, tmp_path, monkeypatch):
    openjd = _openjd()
    monkeypatch.setenv("DEMO", str(staged))
    shot = SCENES / "demo.yaml"
    direct, farmed = tmp_path / "direct", tmp_path / "farmed"
    args = ["--cache", str(tmp_path / "cache")]
    assert (
        main(["-q", "render", str(shot), *args, "--frames", "1001-1013", "--set", f"out.path={direct}/d.####.exr"]) == 0
    )
    job = tmp_path / "job" / "job.yaml"
    common = [str(shot), *args, "--frames", "1001-1013", "--chunk", "5", "--set", f"out.path={farmed}/d.####.exr"]
    assert main(["-q", "farm", *common, "-o", str(job)]) == 0
    template = yaml.safe_load(job.read_text())
    render = template["steps"][1]
    assert render["parameterSpace"]["taskParameterDefinitions"][0]["range"] == ["1001-1005", "1006-1010", "1011-1013"]
    assert render["dependencies"] == [{"dependsOn": "Analysis"}]
    assert {p["name"] for p in template["parameterDefinitions"]} == {"Shot", "Cache", "Vfxmodal", "DEMO"}
    check = subprocess.run([openjd, "check", str(job)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout + check.stderr
    # run it where the paths differ from the generating machine's: the job parameters carry them
    moved = tmp_path / "elsewhere"
    shutil.copytree(staged, moved)
    run = subprocess.run(
        [openjd, "run", str(job), "--step", "Render", "--run-dependencies", "-p", f"DEMO={moved}"]
        + ["-p", f"Shot={shot}", "-p", f"Cache={tmp_path / 'farm-cache'}"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout[:1500] + run.stderr[:1500]
    assert "Session ended successfully" in run.stdout
    names = sorted(p.name for p in direct.glob("d.*.exr"))
    assert len(names) == 13 and names == sorted(p.name for p in farmed.glob("d.*.exr"))
    for name in names:  # the same pixels, layers and headers, byte for byte
        assert (direct / name).read_bytes() == (farmed / name).read_bytes(), name


def test_prepare_evaluates_the_analysis_into_the_cache(demo_plate, tmp_path, capsys):
    """The farm's first step: the mode bank and the selection land in the cache the render tasks read."""
    from vfxmodal.graph.shot import load_shot

    folder, pattern, _ = demo_plate
    shot = tmp_path / "a.yaml"
    shot.write_text(
        "vfxmodal: 1\nshot: a\nframes: 1001-1010\nfps: 60\nnodes:\n"
        f"  plate: {{op: read, params: {{path: '{pattern}', fps: 60}}}}\n"
        f"  flow: {{op: flow, inputs: {{plate: plate}}, params: {{mask: '{folder / 'plate' / 'mask.png'}'}}}}\n"
        "  bank: {op: mode_bank, inputs: {flow: flow}}\n"
        "  modes: {op: selector, inputs: {bank: bank}, params: {count: 3}}\n"
        "  sim: {op: simulate, inputs: {modes: modes}}\n"
        "  warp: {op: warp, inputs: {image: plate, modes: modes, state: sim}}\n"
        "  out: {op: write, inputs: {image: warp}, params: {path: out/a.####.exr}}\n"
    )
    cache = tmp_path / "c"
    assert not load_shot(shot, cache_dir=cache).cached("modes")
    assert main(["prepare", str(shot), "--cache", str(cache)]) == 0
    assert "prepared a.yaml: plate, modes, sim" in capsys.readouterr().err
    graph = load_shot(shot, cache_dir=cache)
    assert graph.cached("bank") and graph.cached("modes")
