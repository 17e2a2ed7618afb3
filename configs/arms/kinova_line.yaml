# Kinova Gen2 (j2s6s200), 3D position task (redundancy 3): a 0.2 m line from
# the SRDF "arm_up" pose (joint 3 written as -1.5707 + 2 pi to sit inside its limits).
robot:
  name: kinova
  task: xyz
  q_init: [1.5707, 2.618, 4.712485, 3.1415, 2.618, 0.0]
path:
  type: line
  direction: [1.0, 0.0, -0.5]
  length: 0.2
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
