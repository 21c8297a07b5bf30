# Expert and student compute on the same single-trefoil observations (one process, one thread),
# then the student's full replanning step per drone in position exchanges of 1, 8 and 32 drones.
name: speed
env:
  scenario: single_trefoil
  max_time: 30.0
  compute_latency: 0.15
observations: 100
expert_trajs: [1, 6]
batch_drones: [1, 8, 32]
swarm_time: 8.0
radius_per_drone: 0.25
quick:
  observations: 10
  expert_trajs: [1]
  batch_drones: [1, 8]
  swarm_time: 3.0
