# The three estimators (perspective eq 27, Broyden, affine) crossed with the two flow laws
# (dynamic eqs 34-36, static eq 73) on the same 100 random targets of foam_targets.yaml.
name: foam_estimators_laws
description: foam three angles, estimators x flow laws, the same 100 random targets
base: ../foam_three_angles.yaml
seed: 1
samples: 100
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 2.0
grid:
  estimator.type: [perspective, broyden, affine]
  controller.law: [dynamic, static]
random:
  target.displacement: {sphere: [0.02, 0.08]}
