# ForceTree (paper §5): three branches move as if pushed by a hand filmed elsewhere in the shot.
# The hand is tracked; its vertical velocity pushes the branch tips; the live hand is composited
# back over the simulated branches. `vfxmodal demo DIR --scene forcetree` writes the plate, the
# modes and hand_matte.png into DIR and renders this with DEMO=DIR. For real footage: track the
# hand (or import its Nuke track1 export with source: nuke, origin: bottom-left) and list the
# branch points.
vfxmodal: 1
shot: forcetree
frames: 1001-1240
fps: 60
nodes:
  plate:
    op: read
    params: {path: "${DEMO}/plate/plate.####.png", fps: 60}
  modes:
    op: modes
    params: {path: "${DEMO}/modes.exr"}
  hand:
    op: track
    inputs: {plate: plate}
    params: {source: lk, points: [[400, 135]]}
  push:
    op: force_track
    inputs: {track: hand}
    params:
      follow: velocity               # direction and strength follow the hand's velocity
      points: [[295, 70], [265, 135], [235, 200]]   # the branch tips
      gain: 4.0                      # px/s² per px/s of hand motion
      units: modal
      smoothing: 2
      dead_zone: 5                   # px/s: a still hand pushes nothing
  sim:
    op: simulate
    inputs: {modes: modes, forces: [push]}
  warp:
    op: warp
    inputs: {image: plate, modes: modes, state: sim}
  fill:
    op: inpaint
    inputs: {image: warp}
  live_hand:
    op: frame
    inputs: {plate: plate}
    params: {matte: "${DEMO}/hand_matte.png"}
  comp:
    op: merge
    inputs: {a: live_hand, b: fill}
  out:
    op: write
    inputs: {image: comp}
    params: {path: "${DEMO}/render/forcetree.####.exr"}
