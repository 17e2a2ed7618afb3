# Panda, 3D position task: a line 0.4 m long in +y from the SRDF "default" pose, beside a crate
# (12 cm cube) that the energy-optimal elbow and forearm would pass through: without avoidance
# WPINV's and PMKE's motions strike it; with it, every planner keeps clear (docs/collisions.md).
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
scene:
  - {name: crate, shape: box, size: [0.12, 0.12, 0.12], xyz: [0.15, 0.25, 0.7]}
path:
  type: line
  direction: [0.0, 1.0, 0.0]
  length: 0.4
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  global: {time_limit: 300}   # about 60-100 s alone on a 2-core machine; room for a busy one
