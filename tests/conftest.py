"""Shared fixtures: synthetic plates with known modes, and the real clips when they are present."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from staging import stage_files  # noqa: F401 (re-exported for tests)

from vfxmodal.io.synthetic_plates import write_video
from vfxmodal.math.synthetic import ambient_bar_scene, ambient_two_bar_scene, bar_scene, two_bar_scene

REAL = Path(os.environ.get("VFXMODAL_REAL_DATA", Path(__file__).resolve().parents[2] / "shared" / "data" / "real"))


@pytest.fixture(scope="session")
def real_dir() -> Path:
    """The real clips of ../shared/data/real (see its SOURCES.md); skips when absent."""
    if not (REAL / "SOURCES.md").exists():
        pytest.skip(f"real footage not found at {REAL} (set VFXMODAL_REAL_DATA to its folder)")
    return REAL


#: the three-mode bar used by most end-to-end tests: (frequency Hz, damping, tip amplitude px)
BAR_MODES = [(2.5, 0.02, 0.8), (6.5, 0.015, 0.6), (11.0, 0.01, 0.5)]


@pytest.fixture(scope="session")
def bar(tmp_path_factory):
    """A struck bar, 300 frames at 60 fps, with sensor noise and lossy MPEG-4 compression."""
    scene = bar_scene(frames=300, modes=BAR_MODES)
    path = write_video(tmp_path_factory.mktemp("bar") / "bar.mp4", scene)
    return scene, path


@pytest.fixture(scope="session")
def two_bars(tmp_path_factory):
    scene = two_bar_scene(frames=300)
    path = write_video(tmp_path_factory.mktemp("two") / "two.mp4", scene)
    return scene, path


@pytest.fixture(scope="session")
def kicked_bar(tmp_path_factory):
    """A bar kicked at random in three modes of 1, 0.3 and 0.2 px, 9 s, textured background, H.264 CRF 20."""
    scene = ambient_bar_scene()
    return scene, write_video(tmp_path_factory.mktemp("kicked") / "bar.mp4", scene, "h264-crf20")


@pytest.fixture(scope="session")
def kicked_two_bars(tmp_path_factory):
    """Two independent bars kicked at random (1.9 + 5.3 Hz, and a 2.6 Hz one 20 dB weaker), 10 s, H.264 CRF 20."""
    scene = ambient_two_bar_scene()
    return scene, write_video(tmp_path_factory.mktemp("kicked2") / "two.mp4", scene, "h264-crf20")


@pytest.fixture(scope="session")
def demo_plate(tmp_path_factory):
    """The demo's plate as a PNG sequence (the bar: 2.5, 6.5, 11 Hz, 240 frames at 60 fps) and its mask."""
    from vfxmodal.io.synthetic_plates import write_sequence
    from vfxmodal.math.synthetic import demo_scene

    folder = tmp_path_factory.mktemp("demo_plate")
    scene = demo_scene()
    return folder, write_sequence(folder / "plate", scene), scene


@pytest.fixture(scope="session")
def view_cache(tmp_path_factory) -> str:
    """One analysis cache for the viewer's tests (the demo plate is analysed once)."""
    return str(tmp_path_factory.mktemp("view_cache"))


@pytest.fixture
def staged(tmp_path) -> Path:
    """A folder with :func:`stage_files` in it."""
    return stage_files(tmp_path)


@pytest.fixture(scope="session")
def long_video(tmp_path_factory) -> Path:
    """A 1000-frame grey MPEG-4 video named like the 64 Hz fork clip and of its size, 640x420 (for
    validating fork_pluck: its force points are checked against the frame)."""
    import cv2
    import numpy as np

    folder = tmp_path_factory.mktemp("footage")
    path = folder / "tuningfork_64hz_1000fps.mp4"
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (640, 420))
    grey = np.full((420, 640, 3), 128, np.uint8)
    for _ in range(1000):
        out.write(grey)
    out.release()
    return folder


@pytest.fixture(autouse=True, scope="session")
def _own_default_cache(tmp_path_factory):
    """The default disk cache ($VFXMODAL_CACHE) in a folder of the test session's, never the user's
    ~/.cache (the demo leaves its analysis there for the viewer)."""
    import os

    os.environ["VFXMODAL_CACHE"] = str(tmp_path_factory.mktemp("default_cache"))


@pytest.fixture(autouse=True)
def _vfxmodal_log_reaches_caplog():
    """The CLI, run in-process by some tests, gives the vfxmodal logger its own stderr handler and
    stops propagation; undo that so every test's caplog sees the log."""
    import logging

    yield
    log = logging.getLogger("vfxmodal")
    log.handlers[:] = []
    log.propagate = True
    log.setLevel(logging.NOTSET)
