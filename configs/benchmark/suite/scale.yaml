# Position exchanges of 1..32 drones among 2..16 trefoil obstacles, flown by PRIMER (and by PARM*
# with one trajectory for swarms of at most expert_max_drones). The circle grows with the swarm
# (radius max(3 m, radius_per_drone x drones)) so the starts stay apart.
name: scale
env:
  scenario: position_exchange
  latency_mode: measured
  deconfliction: true
  max_time: 30.0
drones: [1, 3, 8, 16, 32]
obstacles: [2, 4, 8, 16]
radius_per_drone: 0.25
expert_max_drones: 1
quick:
  seeds: 1
  drones: [1, 3, 8]
  obstacles: [2, 4]
  expert_max_drones: 1
