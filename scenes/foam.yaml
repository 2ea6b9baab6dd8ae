# Fig 6b: a soft foam sheet, 2 x 18 x 30 cm (the caption's 2 x 18 x 30 read as cm), hanging
# vertically with its top edge clamped. A metal rod on the end-effector, coming from behind,
# is pinned through the sheet at its lower centre (the rod's tip holds the nodes around it).
# Six markers on the camera-facing side: two near-vertical lines (left, right) and one
# near-horizontal line (eq 66). World = robot base frame, metres.
name: foam
description: foam sheet, top edge clamped, pushed by a rod on the end-effector (Fig 6b)
simulation:
  tick: 0.004
  substeps: 1
  gravity: [0, 0, -9.81]
  cg_tolerance: 1.0e-6
  cg_max_iterations: 6      # the cap binds during motion (see docs/scenes.md)
  newton_iterations: 1
  collision_margin: 0.001
object:
  centre: [0.5, 0.15, -0.03]
  size: [0.02, 0.18, 0.30]   # thickness (x, toward the camera), width (y), height (z)
  nodes: [2, 6, 9]           # 3.6 x 3.75 cm cells in the sheet's plane, one element through 2 cm
material:
  model: neo_hookean
  young_modulus: 5.0e4   # Pa, polyurethane foam
  poisson_ratio: 0.25
  density: 30            # kg/m^3
  damping: 0             # s; backward Euler's own dissipation keeps it quasi-static
fixtures:
  - name: top_edge
    min: [-0.01, -0.09, 0.15]
    max: [0.01, 0.09, 0.15]
effector:
  type: rod
  anchor: [-0.01, 0, -0.1125] # rod tip on the back face: x0 = (0.49, 0.15, -0.1425)
  min: [-0.01, -0.02, -0.1125]  # the rod tip holds the 2 x 2 nodes around it, through the sheet
  max: [0.01, 0.02, -0.1125]
  rod_radius: 0.005
  rod_axis: [-1, 0, 0]        # from the tip back to the end-effector
  rod_length: 0.15
markers:
  - name: left_top
    position: [0.01, -0.06, 0.10]
  - name: left_bottom
    position: [0.01, -0.06, 0.02]
  - name: right_top
    position: [0.01, 0.06, 0.10]
  - name: right_bottom
    position: [0.01, 0.06, 0.02]
  - name: low_left
    position: [0.01, -0.05, -0.06]
  - name: low_right
    position: [0.01, 0.05, -0.06]
camera:
  width: 640
  height: 480
  fx: 600
  fy: 600
  cx: 320
  cy: 240
  eye: [1.25, -0.05, 0.17]
  target: [0.5, 0.15, -0.03]
  up: [0.05, 0, 1]
  noise: 0.0
  frame_rate: 30           # Hz, the paper's Logitech C210; the tracker holds its last measurement between frames
