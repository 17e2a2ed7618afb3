# UR5 on the ground (gravity -9.81 z) along configs/arms/ur5_line.yaml's line, with the electrical
# cost. The motors are assumptions (docs/costs.md): 0.1 N m/A, 0.5 ohm, 1:101 (UR's harmonic-drive
# ratio), no regeneration. Compare with --cost electrical.
robot:
  name: ur5
  task: xyz
  q_init: [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]
  gravity: [0.0, 0.0, -9.81]
path:
  type: line
  direction: [0.0, 1.0, 0.3]
  length: 0.3
  duration: 10.0
motors:
  torque_constant: 0.1
  resistance: 0.5
  gear_ratio: 101
  regeneration: false
planner:
  name: global
  dt: 0.01
  pmke: {cost: electrical}                # the window minimises it too
  global: {cost: electrical, time_limit: 150}   # 30 s alone here; 200-iteration polishes on 1000 steps
