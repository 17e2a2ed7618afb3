# Paper simulation 1 on the free-floating satellite of sim1_free.yaml, with the torque cost: the
# integral of tau^T tau, the joint torques that move the arm with the base free (the base's own
# acceleration from zero momentum; Pinocchio's RNEA on the floating model). Every planner's
# IK step is the same as for kinetic energy; PMKE's window and GLOBAL minimise the torques.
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
  pmke: {cost: torque}                # the window minimises it too
  global: {cost: torque, time_limit: 150}
