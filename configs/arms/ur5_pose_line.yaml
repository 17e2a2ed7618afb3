# UR5, full pose task: 6 joints for 6 task rows, no redundancy, so only LSV runs
# (PMKE is refused with a clear message). The tool keeps its orientation.
robot:
  name: ur5
  task: pose
  q_init: [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]
path:
  type: line
  direction: [0.0, 1.0, 0.0]
  length: 0.2
  duration: 10.0
planner:
  name: lsv
  dt: 0.01
