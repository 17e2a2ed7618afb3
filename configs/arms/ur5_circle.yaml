# UR5, 3D position task (6 DOF, redundancy 3): a horizontal circle of radius
# 0.1 m, centre 0.1 m towards the base, one counter-clockwise turn.
robot:
  name: ur5
  ee_frame: tool0
  task: xyz
  q_init: [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]
path:
  type: circle
  radius: 0.1
  center_direction: [-1.0, 0.0, 0.0]
  normal: [0.0, 0.0, 1.0]
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
