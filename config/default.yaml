# Fig 8b: Algorithm 1 (flow-based perspective estimator, dynamic law) servoes three line angles
# of the foam sheet (eq 66): the left and right lines from the vertical, the low line from the
# horizontal. Gains of section 6.3. The target is the deformation the sheet takes with the rod
# moved by `displacement`, read on a copy of the plant, so it is reachable.
name: default
description: the whole pipeline on the foam sheet - Bullet, rendered images, KLT tracker, Algorithm 1 (Fig 8b)
scene: ../scenes/foam.yaml
plant: bullet
period: 0.004
duration: 40
small_val: 0.005          # rad, ||dy|| at which Algorithm 1 stops (step 10)
seed: 1
tracker:
  type: klt
  image_noise: 2.0        # grey levels of sensor noise in the rendered images
features:
  - {type: angle, markers: [0, 1], reference: vertical}
  - {type: angle, markers: [2, 3], reference: vertical}
  - {type: angle, markers: [4, 5], reference: horizontal}
target:
  displacement: [0.04, 0.06, 0.03]   # m, rod tip
estimator:
  type: perspective
controller:
  law: dynamic
  Ky: 3
  D: 10
  exploration: {speed: [0.01, 0.01, 0.01], period: 2}
robot:
  arm: tx60               # v resolved into TX-60 joint velocities (eq 2 on the joints)
  velocity_limits: [0.05, 0.05, 0.05]
outputs:
  video: true
  video_fps: 30
  oracle_period: 2.0
