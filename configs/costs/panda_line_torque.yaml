# Panda on the ground (gravity -9.81 z) along configs/arms/panda_line.yaml's line, with the torque
# cost: holding the arm against gravity dominates, so the planners disagree far more than on
# kinetic energy. Compare with --cost torque.
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
  gravity: [0.0, 0.0, -9.81]
path:
  type: line
  direction: [0.0, 1.0, -0.5]
  length: 0.25
  duration: 10.0
planner:
  name: global
  dt: 0.01
  # the window minimises it too; the finer window (dT 0.5 s) finds the postures gravity loads least, and
  # needs steering that brakes toward the joint limits it holds them at (docs/pmke.md)
  pmke: {cost: torque, prediction_step: 0.5, steering_brake: 0.25}
  global: {cost: torque, time_limit: 400}   # 100-150 s here: 200-iteration polishes on 1000 steps, with the self-collision term
