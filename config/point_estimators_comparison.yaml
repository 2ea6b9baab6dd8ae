# Figs 25-29 (section 6.6): no closed-loop control. The end-effector deforms the point object
# along a feed-forward path while an online estimator reconstructs the deformation flow,
# m(t) = J-hat(t) x-dot(t), compared with the measured flow y-dot(t). One member per estimator:
# the perspective estimator of this paper (eq 27, Gamma_1 of eq 68), the Broyden update
# (Gamma_B = 0.02) and the affine-camera estimator (Gamma_A = 1e4). The plant is deterministic,
# so the three members see the same motion and the same measurements. The camera noise is
# that of a webcam tracker (0.1 px), which is what makes the estimators differ in smoothness.
name: point_estimators_comparison
description: perspective, Broyden and affine estimators on a feed-forward path (Figs 25-29)
scene: ../scenes/point.yaml
plant: bullet
period: 0.004
duration: 30
small_val: 1.0            # px (not used: there is no convergence to judge)
seed: 1
tracker:
  type: ideal
  noise: 0.1              # px
features:
  - {type: point, marker: 0}
estimator:
  type: perspective
controller:
  law: feedforward
  exploration: {speed: [0.01, 0.01, 0.01], period: 2}
  path:
    amplitude: [0.02, 0.03, 0.02]   # m
    period: [12, 9, 15]             # s
robot:
  arm: ideal
  velocity_limits: [0.05, 0.05, 0.05]
outputs:
  video: true
  video_fps: 30
  oracle_period: 1.0
compare:
  by: estimator
  members:
    - name: perspective
      set: [estimator.type=perspective]
    - name: broyden
      set: [estimator.type=broyden]
    - name: affine
      set: [estimator.type=affine]
