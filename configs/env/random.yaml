# Randomized training episodes: random start, goal 4-8 m away, obstacles across the path.
scenario: random
num_drones: 1
num_obstacles: 2
max_time: 15.0
