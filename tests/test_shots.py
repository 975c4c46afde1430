"""Shot files: every scene validates, and every kind of mistake is reported with node, param and line."""

from pathlib import Path

import pytest
from staging import GOOD, stage_files

from vfxmodal.graph.shot import ShotError, load_shot

SCENES = Path(__file__).resolve().parents[1] / "scenes"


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


def test_a_mode_that_would_strobe_is_warned_about(staged, caplog):
    import logging

    shot = staged / "t.yaml"
    shot.write_text(GOOD.replace("forces: [poke]}", "forces: [poke]}\n    params: {time_scale: 5}"))
    with caplog.at_level(logging.WARNING, logger="vfxmodal"):
        load_shot(shot, cache_dir=staged / "c")
    (msg,) = [r.getMessage() for r in caplog.records if "strobes" in r.getMessage()]
    assert "sim.time_scale: the 6.5 Hz mode plays at 32.5 Hz, above half the shot's 24 fps" in msg
    assert "time_scale <= 1.85 shows it" in msg and "(t.yaml line" in msg
    caplog.clear()
    shot.write_text(GOOD)
    with caplog.at_level(logging.WARNING, logger="vfxmodal"):
        load_shot(shot, cache_dir=staged / "c")
    assert not [r for r in caplog.records if "strobes" in r.getMessage()]


def test_a_shot_in_nuke_coordinates_is_the_same_shot_in_image_coordinates(staged):
    """coordinates: nuke (bottom-left, y up, .5 centres) converts points, keys and directions at load."""
    image = GOOD.replace(
        "params: {kind: impulse, point: [10, 10], strength: 5, at: 1002}",
        "params: {kind: pull, point: {keys: [[1001, [10, 10]], [1005, [20, 30], bezier, [1, 2]]]}, "
        "direction: [0.6, 0.8], strength: 3, at: 1002, release: 1006}",
    )
    nuke = image.replace("[10, 10]", "[10.5, 259.5]").replace(
        "[20, 30], bezier, [1, 2]", "[20.5, 239.5], bezier, [1, -2]"
    )
    nuke = "coordinates: nuke\n" + nuke.replace("direction: [0.6, 0.8]", "direction: [0.6, -0.8]")
    (staged / "image.yaml").write_text(image)
    (staged / "nuke.yaml").write_text(nuke)
    a, b = load_shot(staged / "image.yaml"), load_shot(staged / "nuke.yaml")
    assert a.hash("sim", 1001) == b.hash("sim", 1001)  # the same forces, exactly
    (staged / "bad.yaml").write_text("coordinates: maya\n" + GOOD)
    with pytest.raises(ShotError, match="coordinates: expected image or nuke, got 'maya'"):
        load_shot(staged / "bad.yaml")


def test_a_renamed_parameter_still_reads_with_a_warning(staged, caplog):
    """Plate frames are named as such (rest_plate_frame, ...); shots written before still load."""
    import logging

    caplog.set_level(logging.WARNING, "vfxmodal")
    old = GOOD.replace("state: sim}", "state: sim}\n    params: {rest_frame: 1003}")
    (staged / "old.yaml").write_text(old)
    graph = load_shot(staged / "old.yaml")
    assert graph.nodes["warp"].params["rest_plate_frame"] == 1003
    assert "rest_frame is now called rest_plate_frame" in caplog.text
    new = old.replace("rest_frame: 1003", "rest_plate_frame: 1003")
    (staged / "new.yaml").write_text(new)
    assert load_shot(staged / "new.yaml").hash("warp", 1001) == graph.hash("warp", 1001)
    (staged / "both.yaml").write_text(old.replace("rest_frame: 1003", "rest_frame: 1003, rest_plate_frame: 1004"))
    with pytest.raises(ShotError, match="warp.rest_frame: renamed rest_plate_frame; give rest_plate_frame only"):
        load_shot(staged / "both.yaml")


def test_frequencies_set_as_numbers_replace_the_shots_band(tmp_path, long_video):
    """`--set select.freqs=64` on a shot with an fmin band: valid at the first try (it was "expected a
    string", then "not both"), the band replaced, and a list of numbers and ranges as YAML gives."""
    scene = SCENES / "fork_pluck.yaml"
    variables = {"FOOTAGE": str(long_video), "OUT": str(tmp_path)}
    for value, want in (("64", "64"), ("[64, 128.5]", "64,128.5"), ("[64, '120-130']", "64,120-130")):
        graph = load_shot(scene, variables=variables, sets=[f"select.freqs={value}"])
        assert graph.nodes["select"].params["freqs"] == want
        assert any("replace the fmin/fmax band" in w[2] for w in graph.warnings)
