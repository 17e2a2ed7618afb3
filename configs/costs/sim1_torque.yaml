# Paper simulation 1 (docs/scenarios.md) with the torque cost: the integral of tau^T tau.
# The paper's arm is a space arm: no gravity. GLOBAL minimises torque; PMKE's window minimises
# kinetic energy (it does not model accelerations); compare with --cost torque.
robot:
  urdf: ../../robots/space3dof.urdf
  ee_frame: ee
  task: xy
  q_init: [0.0, 0.327, -0.754]
  gravity: [0.0, 0.0, 0.0]
path:
  type: line
  direction: [-0.92388, 0.38268]
  length: 0.10
  duration: 10.0
planner:
  name: global
  dt: 0.01
  pmke: {cost: torque}                # the window minimises it too
  global: {cost: torque}
