# The rolling robot (paper §5): a small robot rolls along the built-in bar, which sags under its
# weight and springs back at its own frequencies after the robot hops off at frame 1120.
# `vfxmodal demo DIR --scene robot` writes the plate, the modes and robot.png into DIR and renders
# this with DEMO=DIR. For real footage: point plate/modes at your clip and mode file, draw the path
# in rest-state pixels along the object's top edge, and set the weight.
vfxmodal: 1
shot: robot
frames: 1001-1240
fps: 60
nodes:
  plate:
    op: read
    params: {path: "${DEMO}/plate/plate.####.png", fps: 60}
  modes:
    op: modes
    params: {path: "${DEMO}/modes.exr"}
  weight:
    op: force_track
    params:
      kind: force                    # the robot's weight, pressing down where it is
      point: &path {keys: [[1001, [75, 113]], [1120, [420, 113]]]}   # along the bar's top edge
      direction: [0, 1]
      strength: 900                  # px/s² per unit modal mass: a weight, so it sags the tip most
      units: modal
      at: 1001
      release: 1120                  # it hops off
  sim:
    op: simulate
    inputs: {modes: modes, forces: [weight]}
  warp:
    op: warp
    inputs: {image: plate, modes: modes, state: sim}
  fill:
    op: inpaint
    inputs: {image: warp}
  robot:
    op: attach
    inputs: {image: fill, modes: modes, state: sim}
    params: {element: "${DEMO}/robot.png", point: *path, rotate: true, end: 1119}
  out:
    op: write
    inputs: {image: robot}
    params: {path: "${DEMO}/render/robot.####.exr"}
