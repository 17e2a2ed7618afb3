# The paper's sims on a free-floating satellite (configs/space): WPINV minimising kinetic energy
# alone or with the base's attitude rate added, beside LSV and PMKE. 4 x (2 + 2) = 16 tasks.
#   pmke sweep configs/sweeps/space_tradeoff.yaml --out runs/sweeps/space_tradeoff
configs: ../space/sim*_free.yaml
planners: [lsv, wpinv, pmke]
baseline: lsv
grid:
  planner.wpinv.cost: ["kinetic_energy", "kinetic_energy + 1 * base_rate"]
