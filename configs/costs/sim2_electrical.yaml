# Paper simulation 2 (docs/scenarios.md) with the electrical cost: copper losses plus mechanical
# power of the joint motors, braking energy not recovered. The motors are assumptions (docs/costs.md):
# small servos, 0.05 N m/A, 2 ohm, 1:100 harmonic drives, some viscous friction.
robot:
  urdf: ../../robots/space3dof.urdf
  ee_frame: ee
  task: xy
  q_init: [0.0, 0.327, -0.754]
  gravity: [0.0, 0.0, 0.0]
path:
  type: circle
  radius: 0.05
  center_offset: [-0.05, 0.0]
  turns: 1
  clockwise: true
  duration: 10.0
motors:
  torque_constant: 0.05
  resistance: 2.0
  gear_ratio: 100
  viscous: 0.001
  regeneration: false
planner:
  name: global
  dt: 0.01
  pmke: {cost: electrical}                # the window minimises it too
  global: {cost: electrical}
