# Panda, 3D position task (7 DOF, redundancy 4): a 0.25 m line sideways and down
# from the SRDF "default" pose, fingers locked.
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
path:
  type: line
  direction: [0.0, 1.0, -0.5]
  length: 0.25
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
