# The shipped foam task on sheets 0.3 to 3 times as stiff (Young's modulus log-uniform), each
# with a random target: the gains are the paper's, tuned for none of them.
name: foam_stiffness
description: foam three angles, Young's modulus x 0.3-3 and random targets
base: ../foam_three_angles.yaml
seed: 3
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 2.0
random:
  target.displacement: {sphere: [0.02, 0.08]}
  scene_set.material.young_modulus: {log_uniform: [0.3, 3], relative: scale}
