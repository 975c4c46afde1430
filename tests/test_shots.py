"""Shot files: every scene validates, and every kind of mistake is reported with node, param and line."""

import subprocess
import sys
from pathlib import Path

import pytest
from staging import stage_files

from vfxmodal.graph.shot import ShotError, load_shot

SCENES = Path(__file__).resolve().parents[1] / "scenes"

GOOD = """\
vfxmodal: 1
shot: t
frames: 1001-1010
fps: 24
nodes:
  plate:
    op: read
    params: {path: plate.####.png, fps: 60}
  modes:
    op: modes
    params: {path: modes.exr}
  poke:
    op: force_track
    params: {kind: impulse, point: [10, 10], strength: 5, at: 1002}
  sim:
    op: simulate
    inputs: {modes: modes, forces: [poke]}
  warp:
    op: warp
    inputs: {image: plate, modes: modes, state: sim}
  out:
    op: write
    inputs: {image: warp}
    params: {path: out/t.####.exr}
"""


@pytest.mark.parametrize("scene", sorted(p.name for p in SCENES.glob("*.yaml")))
def test_every_scene_validates(scene, staged, long_video):
    graph = load_shot(SCENES / scene, variables={"DEMO": str(staged), "FOOTAGE": str(long_video), "OUT": str(staged)})
    assert graph.outputs() and graph.shot.frames


def test_paths_resolve_against_the_shot_and_sets_override(tmp_path):
    shot = stage_files(tmp_path / "shots") / "t.yaml"
    shot.write_text(GOOD)
    graph = load_shot(shot, sets=["poke.strength=7.5", "sim.time_scale=0.5", "out.enabled=false"])
    assert graph.nodes["plate"].params["path"] == str(tmp_path / "shots" / "plate.####.png")
    assert graph.nodes["poke"].params["strength"] == 7.5 and graph.nodes["sim"].params["time_scale"] == 0.5
    assert not graph.nodes["out"].enabled


BAD = [
    ("vfxmodal: 1", "vfxmodal: 2", "vfxmodal: expected schema version 1, got 2 (t.yaml line 1)"),
    ("frames: 1001-1010", "frames: soon", "frames: expected a frame range like 1001-1100, got 'soon' (t.yaml line 3)"),
    ("fps: 24", "fps: -1", "fps: expected a positive frame rate, got -1 (t.yaml line 4)"),
    ("op: simulate", "op: simulat", "sim: unknown op 'simulat'"),
    ("strength: 5,", "strength: abc,", "poke.strength: expected a number, got 'abc' (t.yaml line 14)"),
    ("at: 1002}", "at: 1002, wind: 3}", "poke.wind: unknown parameter of force_track"),
    ("kind: impulse", "kind: shove", "poke.kind: expected one of force, impulse, pull, got 'shove'"),
    ("forces: [poke]", "forces: [nudge]", "sim.inputs.forces: no node named 'nudge' in the shot (t.yaml line 17)"),
    ("state: sim}", "state: modes}", "warp.inputs.state: expects state, but modes (modes) gives modes"),
    ("    inputs: {image: warp}", "    inputs: {}", "out.inputs.image: required input (image) is not connected"),
    ("path: modes.exr", 'path: "${NOPE}/modes.exr"', "${NOPE} is not set"),
    ("point: [10, 10]", "point: {keys: [[1001, 5]]}", "poke.point: expected keys with [x, y] values"),
]


@pytest.mark.parametrize("old,new,message", BAD, ids=[b[2][:30] for b in BAD])
def test_bad_shot_files_give_their_message_and_exit_2(staged, old, new, message):
    assert old in GOOD
    shot = staged / "t.yaml"
    shot.write_text(GOOD.replace(old, new, 1))
    res = subprocess.run([sys.executable, "-m", "vfxmodal", "validate", str(shot)], capture_output=True, text=True)
    assert res.returncode == 2
    assert message in res.stderr, res.stderr
    assert "Traceback" not in res.stderr


def test_every_problem_is_reported_at_once_and_cycles_are_found(staged):
    shot = staged / "t.yaml"
    shot.write_text(GOOD.replace("strength: 5,", "strength: x,").replace("fps: 24", "fps: zero"))
    with pytest.raises(ShotError) as err:
        load_shot(shot)
    text = str(err.value)
    assert "poke.strength" in text and "fps:" in text
    shot.write_text(
        GOOD + "  a:\n    op: inpaint\n    inputs: {image: b}\n  b:\n    op: inpaint\n    inputs: {image: a}\n"
    )
    with pytest.raises(ShotError, match="cycle: a -> b -> a"):
        load_shot(shot)
