"""Files for tests to read: small stand-ins for a plate, a mode file, an element, a matte and a track."""

from __future__ import annotations

from pathlib import Path

#: a valid shot over the files of :func:`stage_files` (t.yaml in the staged folder)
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


def stage_files(folder: Path, frames: int = 10, size: tuple[int, int] = (480, 270)) -> Path:
    """Small stand-ins for what the scenes and the shot tests read: a PNG plate (``plate.####.png``,
    also under ``plate/``), a two-mode ``modes.exr`` at 60 fps, ``robot.png`` and a track CSV."""
    import cv2
    import numpy as np

    from vfxmodal.io.modefile import Mode, ModeSet, write_modes

    folder = Path(folder)
    (folder / "plate").mkdir(parents=True, exist_ok=True)
    w, h = size
    rng = np.random.default_rng(0)
    for f in range(1001, 1001 + frames):
        img = (rng.random((h, w, 3)) * 255).astype(np.uint8)
        cv2.imwrite(str(folder / f"plate.{f}.png"), img)
        cv2.imwrite(str(folder / "plate" / f"plate.{f}.png"), img)
    shape = np.zeros((h, w, 2), np.complex64)
    shape[:, :, 1] = np.linspace(0, 1, w, dtype=np.float32)[None, :]
    modes = [Mode(2.5, 0.02, shape), Mode(6.5, 0.015, shape * 0.5)]
    write_modes(folder / "modes.exr", ModeSet(modes, fps=60))
    cv2.imwrite(str(folder / "robot.png"), np.full((8, 8, 4), 200, np.uint8))
    cv2.imwrite(str(folder / "hand_matte.png"), np.full((h, w), 255, np.uint8))
    (folder / "track.csv").write_text("frame,x,y\n" + "".join(f"{f},{10 + f % 3},{12}\n" for f in range(1001, 1011)))
    return folder
