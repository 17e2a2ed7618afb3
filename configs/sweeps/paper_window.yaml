# The four paper sims over a grid of PMKE's prediction step dT and update interval I,
# with every planner beside it (GLOBAL: the best a motion can do). 4 x (3 + 3 x 2) = 36 tasks.
#   pmke sweep configs/sweeps/paper_window.yaml --out runs/sweeps/paper_window
configs: ../paper/sim*.yaml
planners: [lsv, wpinv, pmke, global]
baseline: wpinv
grid:
  planner.pmke.prediction_step: [0.5, 1.0, 2.0]   # s
  planner.pmke.update_interval: [0.5, 1.0]        # s
