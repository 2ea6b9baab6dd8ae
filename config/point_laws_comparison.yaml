# Figs 20-24: the adaptive (eqs 53, 58), dynamic (eqs 34-36) and static (eq 73) laws on the
# same point task of the Bullet point object, with the gains of section 6.5 (D = 5 I, K_y = 3,
# lambda = 0.4, alpha = 20 px) and of section 6.4 for the adaptive law. Each member is this file
# with its `set` overrides; the flow-based members use the perspective estimator (eq 27).
name: point_laws_comparison
description: adaptive, dynamic and static laws on one point task (Figs 20-24, Bullet)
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
  type: perspective
controller:
  law: dynamic
  Ky: 3
  D: 5
  alpha: [20, 20]
  lambda: 0.4
  exploration: {speed: [0.01, 0.01, 0.01], period: 2}
  ks: 3.0e-5
  K2: 300
  Gamma2: [0.5, 1.0e-4]
  samples:
    - [0.03615, 0.0159, -0.02325]
    - [0.00715, -0.0411, -0.00625]
    - [-0.02585, -0.0341, 0.02075]
    - [-0.01335, 0.0054, -0.00125]
    - [0.01165, 0.0414, 0.00475]
    - [-0.01585, 0.0124, 0.00525]
robot:
  arm: ideal
  velocity_limits: [0.05, 0.05, 0.05]
outputs:
  video: true
  video_fps: 30
  oracle_period: 1.0
compare:
  by: controller
  members:
    - name: adaptive
      set: [controller.law=adaptive, estimator.type=none]
    - name: dynamic
      set: [controller.law=dynamic]
    - name: static
      set: [controller.law=static]
