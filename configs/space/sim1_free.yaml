# Paper simulation 1 (docs/scenarios.md) with the arm on a free-floating spacecraft.
# Assumed base: a small satellite body of 10 kg, 0.3 m a side (Izz = m a^2 / 6 = 0.15 kg m^2),
# about five times the arm's 1.5 kg: heavy enough to be a spacecraft, light enough for the
# arm's motion to turn it visibly. Its centre of mass is 0.15 m behind the shoulder. The momentum starts at zero; no gravity.
robot:
  urdf: ../../robots/space3dof.urdf
  ee_frame: ee
  task: xy
  q_init: [0.0, 0.327, -0.754]
  base: {type: free, mass: 10.0, inertia: [0.15], com: [-0.15, 0.0, 0.0], size: [0.3, 0.3, 0.1]}
path:
  type: line
  direction: [-0.92388, 0.38268]
  length: 0.10
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  global: {time_limit: 150}   # 20-50 s on a free base (docs/space.md)
