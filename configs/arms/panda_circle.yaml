# Panda, 3D position task (redundancy 4): a horizontal circle of radius 0.1 m
# from the SRDF "default" pose, centre 0.1 m towards the base, fingers locked.
robot:
  name: panda
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
path:
  type: circle
  radius: 0.1
  center_direction: [-1.0, 0.0, 0.0]
  normal: [0.0, 0.0, 1.0]
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
