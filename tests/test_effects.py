"""Effects: tracking, attaching a rider, weights, forces that follow a hand, track files."""

import numpy as np
import OpenEXR
import pytest
import scipy.optimize

from vfxmodal.graph.shot import load_shot
from vfxmodal.io.modefile import Mode, ModeSet, write_modes
from vfxmodal.io.track_file import read_track, write_track
from vfxmodal.math.synthesis import ModalBasis
from vfxmodal.math.synthetic import bar_scene, forcetree_scene
from vfxmodal.math.track import lk_track
from vfxmodal.values import Track

LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)


def test_tracking_error_on_synthetic_motion_is_under_0_1_px():
    scene = forcetree_scene(frames=60)
    frames = [scene.render_u8(t).astype(np.float32) / 255 @ LUMA for t in range(scene.frames)]
    track = lk_track(frames, [scene.hand_position(0)], 1001)
    truth = np.array([scene.hand_position(t) for t in range(scene.frames)])
    err = np.hypot(*(track.points[:, 0] - truth).T)
    assert np.abs(truth[:, 1] - truth[0, 1]).max() > 30  # it really moves
    assert err.max() < 0.1, err.max()
    assert not track.lost()


def test_a_lost_point_is_reported_not_frozen():
    scene = forcetree_scene(frames=20)
    frames = [scene.render_u8(t).astype(np.float32) / 255 @ LUMA for t in range(scene.frames)]
    rng = np.random.default_rng(0)
    for t in range(10, 20):  # the hand is gone: something else entirely is there
        frames[t] = rng.random(frames[t].shape).astype(np.float32)
    track = lk_track(frames, [scene.hand_position(0)], 1001)
    assert track.lost() == list(range(1011, 1021))
    assert np.isnan(track.points[10:, 0]).all() and (track.confidence[10:, 0] == 0).all()


@pytest.mark.parametrize("kind", ["csv", "nuke"])
@pytest.mark.parametrize("origin", ["top-left", "bottom-left"])
@pytest.mark.parametrize("units", ["pixels", "normalised"])
def test_track_files_round_trip_in_every_convention(tmp_path, kind, origin, units):
    rng = np.random.default_rng(1)
    size = (640, 420)
    pts = rng.uniform([0, 0], size, (30, 1, 2))
    track = Track(np.arange(1001, 1031), pts, np.ones((30, 1)))
    path = str(tmp_path / ("t.csv" if kind == "csv" else "t.txt"))
    write_track(path, track, size, origin, units, frame_base=1)
    back = read_track(path, size, 1001, origin, units, frame_base=1, kind=kind)
    assert np.array_equal(back.frames, track.frames)
    assert np.allclose(back.points, track.points, atol=1e-9)


def test_nuke_convention_is_y_up_with_pixel_centres_at_half(tmp_path):
    path = tmp_path / "track1.txt"
    path.write_text("# exported from Nuke\n1 0.5 419.5\n2 10.5 409.5\n")  # Nuke: top-left pixel, then +10, -10
    track = read_track(str(path), (640, 420), 1001, "bottom-left", "pixels", frame_base=1)
    assert list(track.frames) == [1001, 1002]
    assert np.allclose(track.points[:, 0], [[0, 0], [10, 10]])  # top-left array pixel, then right and down


def single_mode_project(tmp_path, frequency=3.0, damping=0.02, black=False):
    scene = bar_scene(width=160, height=90, frames=20, seed=11)
    from vfxmodal.io.synthetic_plates import write_sequence

    write_sequence(tmp_path / "plate", scene)
    if black:
        import cv2

        for f in (tmp_path / "plate").glob("plate.*.png"):
            cv2.imwrite(str(f), np.zeros((90, 160, 3), np.uint8))
    write_modes(
        tmp_path / "modes.exr", ModeSet([Mode(frequency, damping, scene.shapes[0].astype(np.complex64))], fps=60)
    )
    return scene


RIDER = """\
vfxmodal: 1
shot: rider
frames: 1001-1200
fps: 60
nodes:
  plate: {{op: read, params: {{path: plate/plate.####.png, fps: 60}}}}
  modes: {{op: modes, params: {{path: modes.exr}}}}
  weight:
    op: force_track
    params: {{kind: force, point: {path}, direction: [0, 1], strength: {weight}, units: modal, at: 1001,
             release: 1100}}
  sim: {{op: simulate, inputs: {{modes: modes, forces: [weight]}}}}
  warp: {{op: warp, inputs: {{image: plate, modes: modes, state: sim}}}}
  rider:
    op: attach
    inputs: {{image: warp, modes: modes, state: sim}}
    params: {{element: dot.png, point: {path}, anchor: [4, 4]}}
  out: {{op: write, inputs: {{image: rider}}, params: {{path: out/r.####.exr}}}}
"""
PATH = "{keys: [[1001, [40.3, 45.2]], [1100, [130.7, 44.6]]]}"


def test_the_attached_anchor_lands_on_the_displaced_path(tmp_path):
    import cv2

    single_mode_project(tmp_path, black=True)
    yy, xx = np.mgrid[0:9, 0:9]
    dot = np.exp(-((xx - 4) ** 2 + (yy - 4) ** 2) / 3.0)
    cv2.imwrite(
        str(tmp_path / "dot.png"), np.dstack([np.zeros((9, 9, 2)), np.full((9, 9), 255), dot * 255]).astype(np.uint8)
    )
    (tmp_path / "rider.yaml").write_text(RIDER.format(path=PATH, weight=800))
    graph = load_shot(tmp_path / "rider.yaml", cache_dir=tmp_path / "c")
    basis = ModalBasis(graph.evaluate("modes", 1001), (90, 160))
    sim = graph.evaluate("sim", 1001)
    from vfxmodal.math.curves import Curve

    path = Curve.parse({"keys": [[1001, [40.3, 45.2]], [1100, [130.7, 44.6]]]})
    worst = 0.0
    for frame in range(1001, 1100, 7):
        red = graph.evaluate("rider", frame).rgba[:, :, 0]
        yy, xx = np.mgrid[0:90, 0:160]
        centroid = np.array([(red * xx).sum(), (red * yy).sum()]) / red.sum()
        p = path(frame)
        expected = p + (sim.q(frame) @ basis.at(*p)).real
        worst = max(worst, float(np.hypot(*(centroid - expected))))
    assert worst < 0.25, worst


def test_a_heavier_rider_sags_more_and_the_sag_springs_back_at_the_mode_frequency(tmp_path):
    single_mode_project(tmp_path)
    tip = "[130, 45]"
    sags = []
    for weight in (200, 400, 800):
        (tmp_path / "rider.yaml").write_text(RIDER.format(path=tip, weight=weight).replace("dot.png", "none.png"))
        # the rider's element is never read: disabled, its missing file is not a problem
        graph = load_shot(tmp_path / "rider.yaml", cache_dir=tmp_path / "c", sets=["rider.enabled=false"])
        basis = ModalBasis(graph.evaluate("modes", 1001), (90, 160))
        sim = graph.evaluate("sim", 1001)
        v = np.array([(sim.q(f) @ basis.at(130, 45)).real[1] for f in range(1001, 1201)])
        sags.append(v[40:99].mean())
        after = v[100:]
        t = np.arange(len(after)) / 60

        def model(t, a, f, xi, ph):
            return a * np.exp(-xi * 2 * np.pi * f * t) * np.cos(2 * np.pi * f * t + ph)

        (_, f, _, _), _ = scipy.optimize.curve_fit(model, t, after, p0=[after[0], 3.0, 0.02, 0.0])
        assert abs(f - 3.0) / 3.0 < 0.02  # rings back at the mode's frequency
    assert 0 < sags[0] < sags[1] < sags[2]  # heavier sags more (and down, y down)
    assert sags[2] == pytest.approx(4 * sags[0], rel=0.05)  # linear in the weight


def test_forcetree_branches_follow_the_hand(tmp_path):
    from vfxmodal.app.demo import run_demo

    res = run_demo(str(tmp_path), "forcetree")
    assert not res.render.failed and len(res.render.written) == 240
    scene = res.scene
    hand_v = np.gradient([scene.hand_position(t)[1] for t in range(240)])
    for tip in ((290, 70), (260, 135), (230, 200)):
        disp = np.array(
            [
                -OpenEXR.File(p, separate_channels=True).channels()["displacement.y"].pixels[tip[1], tip[0]]
                for p in res.render.written
            ],
            float,
        )
        best = 0.0
        for lag in range(0, 31):  # the response lags the push
            a, b = hand_v[: 240 - lag], disp[lag:]
            best = max(best, float(np.corrcoef(a, b)[0, 1]))
        assert best >= 0.8, (tip, best)


def test_robot_demo_rides_and_weighs_on_the_bar(tmp_path):
    from vfxmodal.app.demo import run_demo

    res = run_demo(str(tmp_path), "robot")
    assert not res.render.failed and len(res.render.written) == 240
    ch = OpenEXR.File(res.render.written[99], separate_channels=True).channels()  # frame 1100
    x = 75 + (420 - 75) * 99 / 119  # the path of scenes/robot.yaml at frame 1100
    assert ch["displacement.y"].pixels[118, round(x)] < -0.5  # the bar sags under the robot (y up)
    r, g = ch["R"].pixels.astype(float), ch["G"].pixels.astype(float)
    above = np.arange(r.shape[0])[:, None] < 108  # above the bar: only background (blue) and the robot
    ys, xs = np.nonzero((r > 0.3) & (g < 0.15) & above)  # the robot's red body
    assert len(xs) > 50 and abs(np.median(xs) - x) < 3  # it rides where the path says
