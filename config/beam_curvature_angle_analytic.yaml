# Fig 8a on core's analytic stand-in of the scene (the paper's local model, eqs 3 and 6, with
# the paper's webcam-class camera): Algorithm 1 (flow-based perspective estimator, dynamic law,
# gains of section 6.3) servoes the curvature through markers 0-1-2 (eq 63 row 1, signed) and
# the angle of the line 0-2 from the vertical (eq 63 row 2). The stand-in's own target gives the
# paper's initial error, which the Bullet scene cannot reach with the same markers and gains (see
# beam_curvature_angle.yaml). The scene file names the stand-in and its markers.
name: beam_curvature_angle_analytic
description: Fig 8a on the analytic stand-in, the paper's initial error
scene: ../scenes/beam.yaml
plant: analytic          # the analytic stand-in (eqs 3, 6)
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
  scene_target: true      # the stand-in's target: Delta y(0) as in the paper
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
