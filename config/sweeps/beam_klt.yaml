# The paper's method on the beam of Fig 8a with the whole pipeline: the TX-60,
# the KLT on rendered images with 2 and 4 grey levels of sensor noise at the camera's 30 fps,
# the perspective estimator and the dynamic law, with re-excitation (controller.reexcite),
# towards 100 random reachable targets per noise level.
name: beam_klt
description: beam curvature and angle, TX-60, KLT on noisy images, re-excitation, 100 targets per noise level
base: ../beam_curvature_angle.yaml
seed: 5
samples: 100
set:
  tracker.type: klt
  robot.arm: tx60
  controller.reexcite.after: 1.0
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 2.0
grid:
  tracker.image_noise: [2.0, 4.0]
random:
  target.displacement: {sphere: [0.02, 0.07]}
  seed: {integer: [1, 1000000]}
