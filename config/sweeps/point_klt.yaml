# Fig 17's task (the adaptive law) with the whole pipeline: the TX-60, the KLT on
# rendered images with 2 and 4 grey levels of sensor noise at the camera's 30 fps, towards 100
# random reachable targets per noise level; Algorithm 2 as printed (theta-hat(0) small) and
# started from the samples' fit (Remark 8).
name: point_klt
description: point task, adaptive law, TX-60, KLT on noisy images, 100 targets per noise level
base: ../point_adaptive.yaml
seed: 6
samples: 100
set:
  tracker.type: klt
  robot.arm: tx60
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 0.2
grid:
  tracker.image_noise: [2.0, 4.0]
  controller.theta0: [small, fit]
random:
  target.displacement: {sphere: [0.02, 0.08]}
  seed: {integer: [1, 1000000]}
