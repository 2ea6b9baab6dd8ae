# Fig 6a: a compliant "linear" object, 4 x 5 x 40 cm (the caption's 4 x 5 x 40 read as cm),
# hanging vertically: its top 4 cm are clamped, its bottom 4 cm are held by the gripper on the
# end-effector. Three markers on the camera-facing side for the curvature and the angle of the
# line through the first and last (eq 63). World = robot base frame, metres.
name: beam
description: compliant beam, top clamped, bottom end in the gripper (Fig 6a)
simulation:
  tick: 0.004            # s, the paper's servo period
  substeps: 1
  gravity: [0, 0, -9.81]
  cg_tolerance: 1.0e-6
  cg_max_iterations: 6      # the cap binds during motion (see docs/scenes.md)
  newton_iterations: 1
  collision_margin: 0.001
object:
  centre: [0.49, 0.155, 0.055]
  size: [0.04, 0.05, 0.40]   # thickness (x, toward the camera), width (y), length (z)
  nodes: [3, 3, 11]          # 3 nodes (2 elements) through the thickness and the width
material:
  model: neo_hookean
  young_modulus: 1.0e5   # Pa, a soft silicone rubber
  poisson_ratio: 0.3
  density: 200           # kg/m^3
  damping: 0              # s; backward Euler's own dissipation keeps it quasi-static
fixtures:
  - name: clamp
    min: [-0.02, -0.025, 0.16]
    max: [0.02, 0.025, 0.20]
effector:
  type: gripper
  anchor: [0, 0, -0.20]      # the bottom end's centre is at x0 = (0.49, 0.155, -0.145)
  min: [-0.02, -0.025, -0.20]
  max: [0.02, 0.025, -0.16]
markers:                     # on the face x = +0.02, at 5 %, 30 % and 55 % of the free length
  - name: m1                 # below the clamp, where the bending is largest
    position: [0.02, 0, 0.14]
  - name: m2
    position: [0.02, 0, 0.06]
  - name: m3
    position: [0.02, 0, -0.02]
camera:                      # a 640 x 480 webcam 0.8 m away, tilted off every world axis
  width: 640
  height: 480
  fx: 600
  fy: 600
  cx: 320
  cy: 240
  eye: [1.24, -0.045, 0.255]
  target: [0.49, 0.155, 0.055]
  up: [0.05, 0, 1]
  noise: 0.0
  frame_rate: 30           # Hz, the paper's Logitech C210; the tracker holds its last measurement between frames
