# The built-in demo: the synthetic bar of `vfxmodal demo`, pulled down at its tip, released, then tapped.
# `vfxmodal demo DIR` writes the plate and the mode file into DIR and renders this with DEMO=DIR.
vfxmodal: 1
shot: demo
frames: 1001-1180
fps: 60
nodes:
  plate:
    op: read
    params: {path: "${DEMO}/plate/plate.####.png", fps: 60}
  modes:
    op: modes
    params: {path: "${DEMO}/modes.exr"}
  pull:
    op: force_track
    params:
      kind: pull
      point: [420, 135]            # near the free tip, plate pixels (y down)
      direction: [0, 1]            # down
      strength: {keys: [[1001, 0, bezier, 0], [1020, 6, bezier, 0]]}   # ease the tip 6 px down over 20 frames
      at: 1001
      release: 1020
  tap:
    op: force_track
    params: {kind: impulse, point: [300, 135], direction: [0, -1], strength: 120, at: 1110}
  sim:
    op: simulate
    inputs: {modes: modes, forces: [pull, tap]}
  warp:
    op: warp
    inputs: {image: plate, modes: modes, state: sim}
  fill:
    op: inpaint
    inputs: {image: warp}
    params: {method: telea}
  out:
    op: write
    inputs: {image: fill}
    params: {path: "${DEMO}/render/demo.####.exr"}
