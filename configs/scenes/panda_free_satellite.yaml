# Panda on a free-flying spacecraft (configs/space/panda_free.yaml's 20 kg, 0.4 m cube under the
# arm's mount): the hand reaches down along the spacecraft's side, to 1 cm below its top face's
# height, 13 cm out from its side. Without avoidance the forearm strikes the spacecraft; with it, every planner keeps
# clear of its own base (docs/collisions.md).
robot:
  name: panda
  ee_frame: panda_hand_tcp
  task: xyz
  q_init: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]
  base: {type: free, mass: 20.0, inertia: [0.533, 0.533, 0.533], com: [0.0, 0.0, -0.2], size: [0.4, 0.4, 0.4]}
path:
  type: line
  direction: [-0.05, 0.0, -1.0]
  length: 0.52
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  global: {time_limit: 150}
