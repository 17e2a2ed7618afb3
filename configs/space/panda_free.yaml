# Panda on a free-flying body in 3D (a 6-DOF free-flyer base), along configs/arms/panda_line.yaml's
# line. Assumed base: 20 kg, a 0.4 m cube (I = m a^2 / 6 = 0.533 kg m^2 about each axis), about
# the Panda's own 18 kg: a small servicing spacecraft, light enough for the arm to tip it.
# Its centre of mass is 0.2 m below the arm's mount. The momentum starts at zero; no gravity.
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
  base: {type: free, mass: 20.0, inertia: [0.533, 0.533, 0.533], com: [0.0, 0.0, -0.2], size: [0.4, 0.4, 0.4]}
path:
  type: line
  direction: [0.0, 1.0, -0.5]
  length: 0.25
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  global: {time_limit: 150}   # 20-50 s on a free base (docs/space.md)
