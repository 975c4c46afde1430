"""The built-in demos: synthetic plates with known modes, analysed and rendered through shot files.

``demo`` — the bar pulled, released and tapped (``scenes/demo.yaml``);
``robot`` — a small robot rolls along the bar, which sags under its weight and springs back after it
leaves (``scenes/robot.yaml``); ``forcetree`` — three branches pushed by a hand moving elsewhere in the
shot (``scenes/forcetree.yaml``).
"""

from __future__ import annotations

import importlib.util
import logging
import os
from dataclasses import dataclass

import cv2
import numpy as np

from vfxmodal import __version__
from vfxmodal.app.report import write_report
from vfxmodal.app.viewer import plate_analysis
from vfxmodal.errors import ParameterError
from vfxmodal.graph.cache import default_cache_dir
from vfxmodal.graph.render_loop import RenderResult, render
from vfxmodal.graph.shot import load_shot
from vfxmodal.io.modefile import write_modes
from vfxmodal.io.synthetic_plates import robot_sprite, write_sequence
from vfxmodal.math.colour import linear_to_srgb
from vfxmodal.math.extract import Analysis, select_modes
from vfxmodal.math.synthetic import SyntheticScene, demo_scene, forcetree_scene

log = logging.getLogger("vfxmodal")
SCENES = ("demo", "robot", "forcetree")


@dataclass
class DemoResult:
    scene: SyntheticScene
    pattern: str
    modes_path: str
    report: list[str]
    analysis: Analysis
    render: RenderResult
    preview: str
    movie: str | None = None
    motion_plot: str | None = None


def scene_file(name: str) -> str:
    folder = importlib.util.find_spec("vfxmodal.scenes").submodule_search_locations[0]
    return os.path.join(folder, f"{name}.yaml")


def run_demo(folder: str, name: str = "demo") -> DemoResult:
    """Write the scene's plate into ``folder``, extract its modes, render its shot file."""
    if name not in SCENES:
        raise ParameterError(f"--scene: expected one of {', '.join(SCENES)}, got {name!r}")
    folder = os.path.abspath(folder)
    scene = forcetree_scene() if name == "forcetree" else demo_scene()
    log.info(
        "rendering the %s plate: %d frames %dx%d at %g fps into %s",
        name,
        scene.frames,
        scene.width,
        scene.height,
        scene.fps,
        folder,
    )
    pattern = write_sequence(os.path.join(folder, "plate"), scene)
    if name == "robot":
        robot_sprite(os.path.join(folder, "robot.png"))
    if scene.hand is not None:  # the hand's region: composited live over the simulated branches
        matte = np.zeros((scene.height, scene.width), np.uint8)
        matte[:, int(scene.hand[0] - 3 * scene.hand[4]) :] = 255
        cv2.imwrite(os.path.join(folder, "hand_matte.png"), matte)
    # the analysis `vfxmodal view` of this plate evaluates, through the same disk cache: the README's
    # next step, the viewer on the demo plate, opens at once
    graph = plate_analysis(pattern, scene.fps, os.path.join(folder, "plate", "mask.png"), cache_dir=default_cache_dir())
    bank = graph.evaluate("bank", 1)
    dropped: list = []
    peaks, modeset = select_modes(bank, count=len(scene.frequencies), dropped=dropped)
    analysis = Analysis(bank, peaks, modeset, dropped)
    modes_path = os.path.join(folder, "modes.exr")
    write_modes(modes_path, analysis.modeset, version=__version__)
    report = write_report(analysis, os.path.join(folder, "report"))
    graph = load_shot(scene_file(name), variables={"DEMO": folder}, cache_dir=os.path.join(folder, "cache"))
    result = render(graph)
    preview = os.path.join(folder, f"{name}_preview.png")
    write_preview(result.written, preview)
    movie = plot = None
    if not result.failed:  # the review movie and the motion at the force points
        from vfxmodal.app.preview import shot_preview

        movie, plot = os.path.join(folder, f"{name}.mp4"), os.path.join(folder, f"{name}_motion.png")
        shot_preview(graph, movie, plot)
    return DemoResult(scene, pattern, modes_path, report, analysis, result, preview, movie, plot)


def write_preview(frames: list[str], path: str, count: int = 4, width: int = 480) -> None:
    """A strip of a few rendered frames (sRGB PNG) to look at without an EXR viewer."""
    import OpenEXR

    if not frames:
        return
    picks = [frames[int(i)] for i in np.linspace(0, len(frames) - 1, count)]
    tiles = []
    for f in picks:
        ch = OpenEXR.File(f, separate_channels=True).channels()
        rgb = np.dstack([ch[c].pixels.astype(np.float32) for c in "RGB"])
        tile = (np.clip(linear_to_srgb(rgb), 0, 1) * 255).astype(np.uint8)
        scale = width / tile.shape[1]
        tile = cv2.resize(tile, (width, round(tile.shape[0] * scale)), interpolation=cv2.INTER_AREA)
        cv2.putText(tile, os.path.basename(f), (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(tile)
    cv2.imwrite(path, cv2.cvtColor(np.vstack(tiles), cv2.COLOR_RGB2BGR))
