# Fig 8a on the Bullet beam: Algorithm 1 (flow-based perspective estimator, dynamic law) servoes
# the curvature through markers 0-1-2 (eq 63 row 1, signed) and the angle of the line 0-2 from
# the vertical (eq 63 row 2). Gains of section 6.3. The target is the shape the beam takes with
# the gripper moved by `displacement`, read on a copy of the plant, so it is reachable.
name: beam_curvature_angle
description: curvature and angle of the beam, flow-based estimator, dynamic law (Fig 8a, Bullet)
scene: ../scenes/beam.yaml
plant: bullet
period: 0.004
duration: 40
small_val: 0.005          # ||dy|| (curvature and rad mixed, as the paper's norm)
seed: 1
tracker:
  type: ideal
  noise: 0.0
features:
  - {type: curvature, markers: [0, 1, 2], sign: signed}
  - {type: angle, markers: [0, 2], reference: vertical}
target:
  displacement: [0.0, 0.06, 0.02]   # m, gripper
estimator:
  type: perspective
controller:
  law: dynamic
  Ky: 3
  D: 10
  exploration: {speed: [0.01, 0.01, 0.01], period: 2}
robot:
  arm: ideal
  velocity_limits: [0.05, 0.05, 0.05]
outputs:
  video: true
  video_fps: 30
  oracle_period: 1.0
