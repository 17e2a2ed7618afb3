# Panda on a free-flying spacecraft: 20 kg, a 0.6 x 0.6 x 0.4 m box (I = m (a^2 + b^2) / 12 about each
# axis) under the arm's mount, its centre of mass 0.2 m below it, as configs/space/panda_free.yaml's. The
# hand goes 0.5 m down and out past the spacecraft's edge, to the height of its top face, 10 cm beyond
# its side (where the base starts: the arm's reaction turns it on the way). The energy-optimal forearm
# and wrist would cut the edge: without avoidance LSV, PMKE and GLOBAL strike the spacecraft; with it,
# every planner keeps clear of its own base (docs/collisions.md).
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
  base: {type: free, mass: 20.0, inertia: [0.867, 0.867, 1.2], com: [0.0, 0.0, -0.2], size: [0.6, 0.6, 0.4]}
path:
  type: line
  direction: [0.2, 0.0, -1.0]
  length: 0.5
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  global: {time_limit: 150}
