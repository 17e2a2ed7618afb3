# Paper simulation 4 (docs/scenarios.md) with a post standing in the branch the global optimum
# takes without it: a disc of radius 4 cm at (0.24, -0.24) m, taller than the arm's stacked links.
# Without avoidance GLOBAL's motion and LSV's pass through it; with it, every planner keeps clear
# and GLOBAL has to find the best motion in the branches left (docs/collisions.md).
robot:
  urdf: ../../robots/space3dof.urdf
  ee_frame: ee
  task: xy
  q_init: [0.0, 0.327, -0.754]
scene:
  - {name: post, shape: cylinder, radius: 0.04, length: 0.4, xyz: [0.24, -0.24, 0.07]}
path:
  type: line
  direction: [-0.92388, -0.38268]
  length: 0.70
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
