# Panda, 3D position task: the hand reaches 0.25 m forward into a shelf, between two boards
# 23 cm apart, from the SRDF "default" pose. Without avoidance the wrist rises into the upper
# board on the way in; with it, every planner keeps clear (docs/collisions.md).
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
scene:
  - {name: lower_board, shape: box, size: [0.3, 0.6, 0.02], xyz: [0.6, 0.0, 0.41]}
  - {name: upper_board, shape: box, size: [0.3, 0.6, 0.02], xyz: [0.6, 0.0, 0.66]}
  - {name: back, shape: box, size: [0.02, 0.6, 0.26], xyz: [0.76, 0.0, 0.53]}
path:
  type: line
  direction: [1.0, 0.0, 0.0]
  length: 0.25
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  global: {time_limit: 300}   # about 60-100 s alone on a 2-core machine; room for a busy one
