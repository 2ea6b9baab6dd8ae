# Fig 17 on the Bullet point object: Algorithm 2 (adaptive Jacobian, eqs 53 and 58) servoes the
# pixel of a single marker (eq 42). Section 6.4: P = 6 offline samples spread like Fig 16,
# k_s = 3e-5, K_2 = 300 I, Gamma_2 = diag(0.5 I_6, 1e-4 I_5). The target is the marker's pixel
# with the gripper moved by `displacement`, read on a copy of the plant.
name: point_adaptive
description: one marker's pixel, adaptive law of section 5 (Fig 17, Bullet)
scene: ../scenes/point.yaml
plant: bullet
period: 0.004
duration: 40
small_val: 1.0            # px
seed: 1
tracker:
  type: ideal
  noise: 0.0
features:
  - {type: point, marker: 0}
target:
  displacement: [0.0, 0.06, 0.04]   # m, gripper
estimator:
  type: none
controller:
  law: adaptive
  ks: 3.0e-5
  K2: 300
  Gamma2: [0.5, 1.0e-4]
  # Fig 16's six x(t_j) relative to their mean, halved (m).
  samples:
    - [0.03615, 0.0159, -0.02325]
    - [0.00715, -0.0411, -0.00625]
    - [-0.02585, -0.0341, 0.02075]
    - [-0.01335, 0.0054, -0.00125]
    - [0.01165, 0.0414, 0.00475]
    - [-0.01585, 0.0124, 0.00525]
  approach_gain: 2.0
robot:
  arm: ideal
  velocity_limits: [0.05, 0.05, 0.05]
outputs:
  video: true
  video_fps: 30
