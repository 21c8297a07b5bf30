# The paper's "PRIMER vs PARM*" table: one drone flying diagonally past one trefoil (re-randomized
# every episode), the planners' latency fixed as in training (0.15 s), 30 s limit.
name: paper_single
env:
  scenario: single_trefoil
  max_time: 30.0
  compute_latency: 0.15
planners:
  - {name: parm_star, trajs: 1}
  - {name: primer, trajs: 6}
quick:
  seeds: 2
