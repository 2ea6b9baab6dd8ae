# The paper's method as shipped (default.yaml: Bullet foam, TX-60, KLT on images with 2 grey
# levels of sensor noise, perspective estimator, dynamic law) towards 50 random reachable
# targets, with s-dot by eq 70's filtered difference (the paper's) and by the Kalman velocity
# observer (controller.sdot_observer), on the same targets and image noise.
name: default_observers
description: default experiment, filtered difference vs Kalman velocity observer, 50 targets
base: ../default.yaml
seed: 4
samples: 50
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
grid:
  controller.sdot_observer.type: [difference, kalman]
random:
  target.displacement: {sphere: [0.02, 0.08]}
  seed: {integer: [1, 1000000]}
