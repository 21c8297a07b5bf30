# The paper's "PRIMER vs PARM*" table: one drone flying diagonally past one trefoil (re-randomized
# every episode), the planners' latency fixed as in training (0.15 s), 30 s limit.
name: paper_single
# Its target is a paired cost gap within 7 % of PARM*'s cost; with 20 seeds that gap's standard
# error is itself 6-7 % of the cost, so the full run flies 100.
seeds: 100
env:
  scenario: single_trefoil
  max_time: 30.0
  compute_latency: 0.15
planners:
  - {name: parm_star, trajs: 1}
  - {name: primer, trajs: 6}
quick:
  seeds: 2
