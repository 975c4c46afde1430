"""The viewer's session without a browser: the cache shared with shots, Save into a shot, takes as shots."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from vfxmodal.app.cli import main
from vfxmodal.app.take import FIRST, TakeContext, check_take, read_take, take_shot
from vfxmodal.app.viewer import RequestError, open_session
from vfxmodal.errors import ParameterError

SHOT = """\
# my shot: the bar, two modes picked automatically
vfxmodal: 1
shot: pick
frames: 1-10
fps: 60
nodes:
  plate: {op: read, params: {path: plate/plate.####.png, fps: 60}}   # the bar
  flow:
    op: flow
    inputs: {plate: plate}
    params: {mask: plate/mask.png}
  bank: {op: mode_bank, inputs: {flow: flow}}
  select:
    op: selector
    inputs: {bank: bank}
    params:
      count: 2        # keep this comment
"""


@pytest.fixture(scope="module")
def plate_session(demo_plate, view_cache):
    folder, pattern, _ = demo_plate
    return open_session(
        pattern, fps=60, mask=str(folder / "plate" / "mask.png"), output=str(folder / "modes.exr"), cache_dir=view_cache
    )


def test_a_shot_opens_from_the_analysis_the_plate_left_in_the_cache(
    plate_session, demo_plate, view_cache, caplog, tmp_path
):
    folder = demo_plate[0]
    (folder / "pick.yaml").write_text(SHOT)
    caplog.set_level(logging.INFO, "vfxmodal")
    s = open_session(str(folder / "pick.yaml"), cache_dir=view_cache)
    assert "cache hit: bank" in caplog.text, "the shot redid the analysis the viewer had made of the same plate"
    assert "phase flow" not in caplog.text
    assert s.kind == "shot" and s.selector == "select"
    assert [round(s.candidates[i].mode.frequency, 1) for i in s.selected] == [2.5, 6.5]


def test_save_writes_the_mode_file_and_the_shots_selector_keeping_comments(demo_plate, view_cache):
    from vfxmodal.graph.shot import load_shot
    from vfxmodal.io.modefile import read_modes

    folder = demo_plate[0]
    shot = folder / "save.yaml"
    shot.write_text(SHOT)
    s = open_session(str(shot), cache_dir=view_cache)
    c = s.shape_at(11.0)
    # the shot exists and the user did not name it with -o (a shipped example, say): the page asks first
    with pytest.raises(RequestError, match="this overwrites .*save.yaml; confirm") as asked:
        s.save([*s.selected, c.id])
    assert asked.value.status == 409 and asked.value.extra["confirm"] == [str(shot)]
    assert shot.read_text() == SHOT and not s.modes_path.exists()
    res = s.save([*s.selected, c.id], confirmed=True)
    assert s.save(list(s.selected))["written"]  # asked once: saving again needs no second yes
    text = shot.read_text()
    assert "# my shot" in text and "# the bar" in text and "count" not in text
    assert "freqs: 2.50" in text and ",11.00" in text
    assert [round(m.frequency, 1) for m in read_modes(s.modes_path).modes] == [2.5, 6.5, 11.0]
    assert str(s.modes_path) in res["written"] and str(shot) in res["written"]
    graph = load_shot(shot, cache_dir=view_cache)  # the edited shot is valid and picks the same three
    picked = graph.evaluate("select", 1)
    assert [round(m.frequency, 1) for m in picked.modes] == [2.5, 6.5, 11.0]


def test_a_click_reads_the_shape_at_that_frequency(plate_session):
    s = plate_session
    c = s.shape_at(6.45)  # within 1 % of the 6.5 Hz mode
    assert abs(c.mode.frequency - 6.5) < 0.02 and c.mode.mpc > 0.99
    assert c.record()["kind"] == "mode"
    band = s.shape_at(band=(9.0, 13.0))
    assert abs(band.mode.frequency - 11.0) < 0.02
    field = np.frombuffer(s.field(c.id), np.float16).reshape(270, 480, 4)
    phi = c.mode.shape
    sup = s.support()
    np.testing.assert_allclose(field[sup][:, 1], phi[sup][:, 1].real, atol=2e-3)  # half precision of px
    # carried past the object's edge (for the page's inverse warp), and the object's own values kept
    assert np.abs(field[~sup]).max() > 0.1
    for f in (0.0, 30.5, float("nan")):
        with pytest.raises(RequestError, match="outside 0-30 Hz"):
            s.shape_at(f)


def test_paths_outside_the_served_folders_are_refused(plate_session, tmp_path):
    s = plate_session
    for bad in ("/etc/passwd", "../../../../etc/passwd", str(tmp_path / "x.yaml")):
        with pytest.raises(RequestError) as exc:
            s.inside(bad, "path")
        assert exc.value.status == 403
    assert s.inside("takes/a.yaml", "path").parent.name == "takes"


def test_a_mode_file_opens_with_its_modes(plate_session, tmp_path):
    from vfxmodal.io.modefile import write_modes

    path = tmp_path / "m.exr"
    write_modes(path, plate_session.modeset(plate_session.selected))
    s = open_session(str(path))
    assert s.kind == "modes" and s.bank is None and s.modes_path == path.resolve()
    assert len(s.selected) == 3
    assert s.rest.mean() != 0.5, "the rest frame comes from the plate the mode file names"
    assert abs(s.shape_at(6.0).mode.frequency - 6.5) < 0.01  # the nearest of its modes
    with pytest.raises(ParameterError, match="for a plate"):
        open_session(str(path), fps=30)


def test_a_shot_with_a_mode_file_opens_its_plate_and_modes(plate_session, demo_plate, tmp_path):
    from vfxmodal.io.modefile import write_modes

    folder, pattern, _ = demo_plate
    write_modes(tmp_path / "m.exr", plate_session.modeset(plate_session.selected))
    shot = tmp_path / "s.yaml"
    shot.write_text(
        "vfxmodal: 1\nshot: s\nframes: 1-5\nfps: 24\nnodes:\n"
        f"  plate: {{op: read, params: {{path: '{pattern}', fps: 60}}}}\n"
        "  modes: {op: modes, params: {path: m.exr}}\n"
    )
    s = open_session(str(shot))
    assert s.kind == "shot" and s.bank is None and len(s.selected) == 3
    assert s.plate_path == pattern and s.rest_frame == 1001 and s.modes_path == (tmp_path / "m.exr").resolve()
    np.testing.assert_allclose(s.rest, plate_session.rest, atol=1e-6)


TAKE = [
    {
        "kind": "pull",
        "point": [410.5, 134.0],
        "at": 3,
        "release": 9,
        "maximize": "displacement",
        "direction": {3: [0, 1], 4: [0, 1], 5: [0.6, 0.8], 6: [0.6, 0.8], 7: [0.6, 0.8], 8: [0.6, 0.8]},
        "strength": {3: 1.0, 4: 2.0, 5: 3.0, 6: 3.0, 7: 3.0, 8: 4.0},
    },
    {"kind": "impulse", "point": [250, 135], "at": 14, "direction": [0, -1], "strength": 150.0},
]


def test_a_take_round_trips_through_its_shot_file(tmp_path):
    take = check_take(TAKE, 20, (480, 270))
    ctx = TakeContext(str(tmp_path / "plate.####.png"), 60.0, str(tmp_path / "modes.exr"), 60.0, 1001, 0.5, [0.01] * 3)
    text = take_shot(take, 20, ctx, tmp_path / "takes" / "t.yaml", "t")
    assert f"frames: {FIRST}-{FIRST + 19}" in text and "time_scale: 0.5" in text
    assert "[1006, [0.6, 0.8], constant]" in text  # a key where the value changes, on one line
    back, frames, settings = read_take(text)
    assert frames == 20 and back == take and settings["time_scale"] == 0.5


def test_a_take_shot_renders_the_batch_simulation_of_the_take(plate_session, tmp_path):
    """The shot's force_track keys give run() exactly the per-frame values the page applied."""
    from vfxmodal.graph.shot import load_shot
    from vfxmodal.io.modefile import write_modes

    s = plate_session
    write_modes(tmp_path / "modes.exr", s.modeset(s.selected))
    take = check_take(TAKE, 20, s.size)
    ctx = TakeContext(s.plate_path, 60.0, str(tmp_path / "modes.exr"), 60.0, s.rest_frame)
    path = tmp_path / "takes" / "t.yaml"
    path.parent.mkdir()
    path.write_text(take_shot(take, 20, ctx, path, "t"))
    graph = load_shot(path, cache_dir=tmp_path / "cache")
    sim = graph.evaluate("sim", FIRST)
    basis_at = graph.evaluate("modes", FIRST)
    # during the pull the point is displaced by the keyed amount along the keyed direction
    from vfxmodal.math.synthesis import ModalBasis

    basis = ModalBasis(basis_at)
    phi = basis.at(410.5, 134.0)  # (K, 2)
    for n in (4, 6, 8):
        d = (phi * sim.q(FIRST + n)[:, None]).real.sum(axis=0)
        want = np.asarray(TAKE[0]["direction"][n], float)
        want = want / np.linalg.norm(want)
        assert abs(d @ want - TAKE[0]["strength"][n]) < 1e-6
    assert np.abs(sim.state[9]).max() > 0 and np.all(sim.state[:3] == 0)


@pytest.mark.parametrize(
    "take, frames, message",
    [
        ([{"kind": "pull", "point": [1, 1]}], 10, "sources[0].at"),
        ([{"kind": "kick", "point": [1, 1]}], 10, "expected pull or impulse"),
        (
            [{"kind": "impulse", "point": [900, 1], "at": 1, "direction": [0, 1], "strength": 1}],
            10,
            "outside the 480x270",
        ),
        ([{"kind": "impulse", "point": [1, 1], "at": 1, "direction": [0, 0], "strength": 1}], 10, "cannot be zero"),
        ([{"kind": "impulse", "point": [1, 1], "at": 12, "direction": [0, 1], "strength": 1}], 10, "outside the take"),
        (
            [{"kind": "impulse", "point": [1, 1], "at": 1, "direction": [0, 1], "strength": "x"}],
            10,
            "expected a number",
        ),
        ([], 0, "frames"),
        ("x", 5, "a list"),
    ],
)
def test_a_malformed_take_is_refused_with_its_field(take, frames, message):
    with pytest.raises(ParameterError, match=message.replace("[", r"\[").replace("]", r"\]")):
        check_take(take, frames, (480, 270))


def test_the_view_command_reports_bad_input_in_one_line(capsys, tmp_path):
    assert main(["view", str(tmp_path / "none.mp4"), "--no-browser"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "none.mp4" in err[0]
    shot = tmp_path / "s.yaml"
    shot.write_text("vfxmodal: 1\n")
    assert main(["view", str(shot), "--fps", "30", "--no-browser"]) == 2
    assert "for a plate" in capsys.readouterr().err
    assert main(["view", str(shot), "-o", "x.png", "--no-browser"]) == 2
    assert "EXR" in capsys.readouterr().err


def test_the_core_runs_without_the_view_extra(tmp_path):
    """aiohttp and ruamel.yaml are the view extra: nothing else imports them, and `view` says so."""
    import subprocess
    import sys

    code = (
        "import sys; sys.modules['aiohttp'] = None; sys.modules['ruamel'] = None\n"
        "import vfxmodal, vfxmodal.app.cli, vfxmodal.app.viewer, vfxmodal.app.take, vfxmodal.graph\n"
        "from vfxmodal.app.cli import main\n"
        "sys.exit(main(['view', 'x.mp4', '--no-browser']))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "pip install 'vfxmodal[view]'" in r.stderr


def test_a_long_session_keeps_a_bounded_set_of_clicked_shapes(demo_plate, view_cache, monkeypatch, tmp_path):
    """400 clicks kept every shape for good (4.4 MB each at 640x420: 273 MB -> 2 GB). Now the recent
    clicks within CLICK_MEMORY stay; an old one is a clear 404, and saving it still works (a save fits
    the shapes again from the frequencies)."""
    import vfxmodal.app.viewer as viewer

    folder, pattern, _ = demo_plate
    session = open_session(pattern, fps=60, mask=str(folder / "plate" / "mask.png"), cache_dir=view_cache)
    one = session.shape_at(2.5).mode.shape.nbytes
    monkeypatch.setattr(viewer, "CLICK_MEMORY", 10 * one)  # ten shapes' worth
    pinned = len(session.candidates) - 1  # the automatic picks and the first click
    ids = [session.shape_at(float(f)).id for f in np.linspace(1.0, 29.0, 60)]
    clicked_bytes = sum(c.mode.shape.nbytes for c in session.candidates.values() if c.id in session.clicked)
    assert len(session.clicked) == 10 and clicked_bytes <= 10 * one
    assert len(session.candidates) == pinned + 10
    assert all(session.candidate(i) for i in ids[-10:])
    with pytest.raises(RequestError, match="no such mode any more"):
        session.candidate(ids[0])
    session.modes_path = tmp_path / "bounded.exr"
    saved = session.save([ids[0], ids[-1]])
    assert len(saved["modes"]) == 2 and (tmp_path / "bounded.exr").exists()
