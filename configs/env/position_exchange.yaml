# Position exchange on a 3 m circle (the paper's multi-agent benchmark), 3 drones + 2 obstacles.
scenario: position_exchange
num_drones: 3
num_obstacles: 2
max_time: 20.0
