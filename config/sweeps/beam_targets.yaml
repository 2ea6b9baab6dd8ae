# Fig 8a's task (curvature and angle of the Bullet beam, flow-based perspective estimator,
# dynamic law) towards 100 random reachable targets: the gripper moved in a random direction by
# 2-7 cm (the shipped file moves it 6.3 cm).
name: beam_targets
description: beam curvature and angle, shipped estimator and law, 100 random reachable targets, without and with re-excitation
base: ../beam_curvature_angle.yaml
seed: 1
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 2.0
grid:
  # 0: the paper's Algorithm 1; 1: re-excitation after 1 s of damped ticks (controller.reexcite)
  controller.reexcite.after: [0, 1.0]
random:
  target.displacement: {sphere: [0.02, 0.07]}
