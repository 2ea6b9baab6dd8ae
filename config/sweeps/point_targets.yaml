# Fig 17's task (one marker's pixel on the Bullet point object, the adaptive law of section 5)
# towards 100 random reachable targets: the gripper moved in a random direction by 2-8 cm (the
# shipped file moves it 7.2 cm).
name: point_targets
description: point task, shipped adaptive law, 100 random reachable targets
base: ../point_adaptive.yaml
seed: 1
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
random:
  target.displacement: {sphere: [0.02, 0.08]}
