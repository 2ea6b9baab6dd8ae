# Fig 17's task (one marker's pixel on the Bullet point object, the adaptive law of section 5)
# towards 100 random reachable targets: the gripper moved in a random direction by 2-8 cm (the
# shipped file moves it 7.2 cm). Algorithm 2 as printed (theta-hat(0) = section 5.4's small
# values) and started from the samples' least-squares fit (Remark 8), on the same targets; the
# oracle every 0.2 s judges the model's J (T-hat / z-hat) over the short servo phase.
name: point_targets
description: point task, adaptive law, theta-hat(0) small or the samples' fit, 100 random reachable targets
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
  target.displacement: {sphere: [0.02, 0.08]}
