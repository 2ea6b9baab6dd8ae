# Fig 8b's task (three line angles of the Bullet foam sheet, flow-based perspective estimator,
# dynamic law, the paper's gains) towards 100 random reachable targets: the rod tip moved in a
# random direction by 2-8 cm (the shipped file moves it 7.8 cm), y* read on a copy of the plant.
name: foam_targets
description: foam three angles, shipped estimator and law, 100 random reachable targets, without and with re-excitation
base: ../foam_three_angles.yaml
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
  target.displacement: {sphere: [0.02, 0.08]}
