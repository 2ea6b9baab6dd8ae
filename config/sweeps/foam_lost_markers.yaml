# Fig 8b's task with markers lost: each run hides one random marker for 1 s at a random time of
# the servo phase (tracker.occlusion) and drops markers at random per frame (tracker.dropout),
# with eq 70's filtered difference or the Kalman velocity observer for s-dot.
name: foam_lost_markers
description: foam three angles, a 1 s occlusion and dropout 0-0.3, difference vs Kalman s-dot
base: ../foam_three_angles.yaml
seed: 1
samples: 30
set:
  outputs.video: false
  outputs.plots: false
  outputs.log: false
  outputs.oracle_period: 2.0
  tracker.occlusion.duration: 1.0
grid:
  tracker.dropout: [0, 0.1, 0.3]
  controller.sdot_observer.type: [difference, kalman]
random:
  target.displacement: {sphere: [0.02, 0.08]}
  tracker.occlusion.marker: {integer: [0, 5]}
  tracker.occlusion.start: {uniform: [6, 20]}
