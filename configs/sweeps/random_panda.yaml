# 20 random reachable Panda xyz lines and circles (benchmarks/random_panda.py's family),
# LSV, WPINV and PMKE on each: 60 tasks.
#   pmke sweep configs/sweeps/random_panda.yaml --out runs/sweeps/random_panda
family:
  robot: panda
  task: xyz
  count: 20
  seed: 1
  shapes: [line, circle]
  size: [0.05, 0.3]        # m
  duration: 10             # s
  q_center: [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398]   # the SRDF's default pose
  spread: 0.4              # rad
planners: [lsv, wpinv, pmke]
baseline: wpinv
