# The paper's scenarios side by side (each a set of env fields over the env group's): the round's
# parallel environments cycle through them. python -m primer_il.train mix=paper
variants:
  - {scenario: single_trefoil}
  - {scenario: position_exchange, num_drones: 1, num_obstacles: 2, radius: 3.0, obstacle_size: 0.5}
  - {scenario: position_exchange, num_drones: 3, num_obstacles: 2, radius: 3.0, obstacle_size: 0.5}
  - {scenario: random, num_drones: 2, num_obstacles: 2}
