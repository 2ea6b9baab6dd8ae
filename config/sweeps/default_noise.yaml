# The paper's method as shipped (default.yaml: Bullet foam, TX-60, KLT, perspective estimator,
# dynamic law) on images with 6 and 8 grey levels of sensor noise, towards 20 random reachable
# targets per cell, with s-dot by eq 70's filtered difference and by the Kalman velocity
# observer: whether the KLT starts and the method keeps up on noisy images.
name: default_noise
description: default experiment, image noise 6 and 8, difference vs Kalman observer, 20 targets
base: ../default.yaml
seed: 6
samples: 20
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
grid:
  tracker.image_noise: [6.0, 8.0]
  controller.sdot_observer.type: [difference, kalman]
random:
  target.displacement: {sphere: [0.02, 0.08]}
  seed: {integer: [1, 1000000]}
