# Panda, full pose task (6 rows, redundancy 1): the hand keeps its orientation
# while it moves 0.3 m sideways from the SRDF "default" pose. With one degree of
# redundancy near this pose LSV is close to optimal; PMKE saves little here.
robot:
  name: panda
  task: pose
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
path:
  type: line
  direction: [0.5, -1.0, 0.0]
  length: 0.3
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
