# The real 64 Hz tuning fork (MIT-licensed footage, 1000 fps capture) continued past the frames it was
# analysed on: its modes are measured on plate frames 1-1000 alone, and from shot frame 2001 (plate
# frame 1001) on the tines ring on as the modes' free motion from their state at frame 1000, at the
# measured frequency and damping, drawn over the live plate with the filmed tines taken out under
# them. Shot frames 1961-2000 are the filmed motion read through the modes; the seam at 2000/2001
# does not show. Compare with the plate itself (the real tines went on ringing): set warp.enabled=false
# to write the live plate instead.
#   FOOTAGE=/path/to/clips OUT=$PWD/renders vfxmodal render scenes/fork_continue.yaml
# Past the plate's last frame (3336) the live plate holds that frame and the tines ring on over it: a
# shot may run longer than its plate.
vfxmodal: 1
shot: fork_continue
frames: 1961-2056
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
  warp:
    op: warp
    inputs: {image: plate, modes: select, state: motion}
  out:
    op: write
    inputs: {image: warp}
    params: {path: "${OUT}/fork_continue.####.exr"}
