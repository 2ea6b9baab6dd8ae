# The point task of Figs 17 and 20-24 with the flow-based path (Algorithm 1: dynamic law, the
# gains of section 6.5) and the whole pipeline: the TX-60, the KLT on rendered images with 2-4
# grey levels of sensor noise at the camera's 30 fps, towards 100 random reachable targets,
# with each estimator on the same targets and noise.
name: point_flow_klt
description: point task, dynamic law, TX-60, KLT on noisy images, four estimators, 100 targets
base: ../point_adaptive.yaml
seed: 7
samples: 100
set:
  controller.law: dynamic
  controller.Ky: 3
  controller.D: 5
  controller.alpha: [20, 20]
  controller.lambda: 0.4
  controller.exploration: {speed: [0.01, 0.01, 0.01], period: 2}
  tracker.type: klt
  robot.arm: tx60
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 0.5
grid:
  estimator.type: [perspective, perspective_ls, broyden, affine]
random:
  target.displacement: {sphere: [0.02, 0.08]}
  tracker.image_noise: {uniform: [2.0, 4.0]}
  seed: {integer: [1, 1000000]}
