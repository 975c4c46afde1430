# The 64 Hz tuning fork (MIT-licensed footage, 1000 fps capture) plucked and ringing in slow motion.
# FOOTAGE is the folder holding tuningfork_64hz_1000fps.mp4 (e.g. ../shared/data/real), OUT an
# absolute folder for the frames:
#   FOOTAGE=/path/to/clips OUT=$PWD/renders vfxmodal render scenes/fork_pluck.yaml
# The analysis (read -> flow -> mode_bank -> selector) is cached on disk; change the pluck and
# render again without redoing it.
vfxmodal: 1
shot: fork_pluck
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
  pluck:
    op: force_track
    params:
      kind: pull
      point: [308, 80]             # top of the left tine
      direction: [-1, 0]
      strength: {keys: [[1001, 0], [1012, 4, smooth]]}
      at: 1001
      release: 1012
  sim:
    op: simulate
    inputs: {modes: select, forces: [pluck]}
    params: {time_scale: 0.024}     # 24 fps playback of 1000 fps time: 1/41.7 slow motion
  warp:
    op: warp
    inputs: {image: plate, modes: select, state: sim}
  fill:
    op: inpaint
    inputs: {image: warp}
  out:
    op: write
    inputs: {image: fill}
    params: {path: "${OUT}/fork_pluck.####.exr"}
