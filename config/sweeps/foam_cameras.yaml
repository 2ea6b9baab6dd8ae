# The uncalibrated claim: the shipped foam task under 100 cameras the controller does not know,
# each with a random target. The eye moves up to 10 cm per axis, the point it looks at up to
# 3 cm, the up vector tilts, the focal length is scaled by 0.7-1.4 (fx and fy alike through
# one draw each, so the pixels are not square either) and the principal point moves by
# up to 30 px.
name: foam_cameras
description: foam three angles under random camera poses and intrinsics and random targets
base: ../foam_three_angles.yaml
seed: 2
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 2.0
random:
  target.displacement: {sphere: [0.02, 0.08]}
  camera.eye: {uniform: [[-0.1, -0.1, -0.1], [0.1, 0.1, 0.1]], relative: add}
  camera.target: {uniform: [[-0.03, -0.03, -0.03], [0.03, 0.03, 0.03]], relative: add}
  camera.up: {uniform: [[-0.2, -0.2, 0], [0.2, 0.2, 0]], relative: add}
  camera.fx: {uniform: [0.7, 1.4], relative: scale}
  camera.fy: {uniform: [0.7, 1.4], relative: scale}
  camera.cx: {uniform: [-30, 30], relative: add}
  camera.cy: {uniform: [-30, 30], relative: add}
