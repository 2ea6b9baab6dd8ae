# Fig 17's task (the adaptive law of section 5) towards 100 random reachable targets beyond the
# samples' few centimetres around x(0): the gripper moved in a random direction by 8-16 cm.
# Algorithm 2 as printed (theta-hat(0) small) and started from the samples' fit (Remark 8), on
# the same targets; the oracle every 0.2 s judges the model's J (T-hat / z-hat).
name: point_far_targets
description: point task, adaptive law, theta-hat(0) small or the samples' fit, 100 random reachable targets 8-16 cm away
base: ../point_adaptive.yaml
seed: 1
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 0.2
grid:
  controller.theta0: [small, fit]
random:
  target.displacement: {sphere: [0.08, 0.16]}
