# The real 64 Hz tuning fork (MIT-licensed footage, 1000 fps capture) as it was filmed, its tines'
# 1 px vibration (2.2 px peak to peak at their tops) magnified 10 times: the filmed motion in the modes (plate_motion), rendered by the
# depth-ordered warp over the live plate. Frame for frame (shot frame 1001 is plate frame 1), played
# at 24 fps: 1/41.7 slow motion. FOOTAGE is the folder holding tuningfork_64hz_1000fps.mp4, OUT an
# absolute folder for the frames:
#   FOOTAGE=/path/to/clips OUT=$PWD/renders vfxmodal render scenes/fork_magnify.yaml
# gain: 0 holds the tines still with the rest of the plate live; a list gives one value per mode.
# Frames past the analysed 1000 (shot frames after 2000) ring on freely at the mode's damping.
vfxmodal: 1
shot: fork_magnify
frames: 1001-1072
fps: 24
nodes:
  plate:
    op: read
    params: {path: "${FOOTAGE}/tuningfork_64hz_1000fps.mp4", fps: 1000, offset: 1000}
  flow:
    op: flow
    inputs: {plate: plate}
    params: {method: phase, plate_frames: 1-1000}
  bank:
    op: mode_bank
    inputs: {flow: flow}
  select:
    op: selector
    inputs: {bank: bank}
    params: {fmin: 20, count: 1}
  motion:
    op: plate_motion
    inputs: {bank: bank, modes: select, plate: plate}
    params: {gain: 10}
  warp:
    op: warp
    inputs: {image: plate, modes: select, state: motion}
  out:
    op: write
    inputs: {image: warp}
    params: {path: "${OUT}/fork_magnify.####.exr"}
