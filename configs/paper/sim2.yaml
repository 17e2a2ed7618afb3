# Paper simulation 2 (SCENARIOS.md): circle of radius 0.05 m, one clockwise turn,
# centre 0.05 m in -x from the start, T = 10 s.
robot:
  urdf: ../../robots/space3dof.urdf
  ee_frame: ee
  task: xy
  q_init: [0.0, 0.327, -0.754]
  gravity: [0.0, 0.0, 0.0]   # a space arm (it would not load its joints anyway: they turn about z)
path:
  type: circle
  radius: 0.05
  center_offset: [-0.05, 0.0]
  turns: 1
  clockwise: true
  duration: 10.0
planner:
  name: pmke_paper           # what `pmke run` uses: the paper's PMKE; `pmke compare` runs any planner
  dt: 0.01                   # IK step, s, shared by every planner
  pmke_paper:                # PMKE as the paper has it, Table 1 and Table 2 (pmke: the improved PMKE)
    prediction_step: 1.0     # dT, s
    horizon: 2               # h
    update_interval: 0.5     # I, s
