"""Shared fixtures: synthetic plates with known modes, and the real clips when they are present."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from vfxmodal.synthetic import bar_scene, two_bar_scene, write_video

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
