# UR5, 3D position task (redundancy 3): a 0.3 m line sideways and up.
robot:
  name: ur5
  task: xyz
  q_init: [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]
path:
  type: line
  direction: [0.0, 1.0, 0.3]
  length: 0.3
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
