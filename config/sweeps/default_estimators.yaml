# The default experiment (Bullet foam, three angles, TX-60, KLT on rendered images at the
# camera's 30 fps, dynamic law) with each estimator on the same 100 random reachable targets,
# image noise of 2-4 grey levels and noise seeds: the paper's perspective estimator (eq 27 on
# eq 70's flow), its least-squares form on the filtered regression (perspective_ls), Broyden
# and the affine estimator.
name: default_estimators
description: default experiment, the four estimators side by side, 100 targets, noise 2-4
base: ../default.yaml
seed: 8
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
grid:
  estimator.type: [perspective, perspective_ls, broyden, affine]
random:
  target.displacement: {sphere: [0.02, 0.08]}
  tracker.image_noise: {uniform: [2.0, 4.0]}
  seed: {integer: [1, 1000000]}
