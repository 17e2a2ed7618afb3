# Paper simulation 4 (SCENARIOS.md): 0.70 m line at 202.5 deg, T = 10 s.
robot:
  urdf: ../../robots/space3dof.urdf
  ee_frame: ee
  task: xy
  q_init: [0.0, 0.327, -0.754]
  gravity: [0.0, 0.0, 0.0]   # a space arm (it would not load its joints anyway: they turn about z)
path:
  type: line
  direction: [-0.92388, -0.38268]
  length: 0.70
  duration: 10.0
planner:
  name: pmke_paper           # what `pmke run` uses: the paper's PMKE; `pmke compare` runs any planner
  dt: 0.01                   # IK step, s, shared by every planner
  pmke_paper:                # PMKE as the paper has it, Table 1 and Table 2 (pmke: the improved PMKE)
    prediction_step: 1.0     # dT, s
    horizon: 2               # h
    update_interval: 0.5     # I, s
