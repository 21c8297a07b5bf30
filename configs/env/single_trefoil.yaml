# The paper's single-obstacle case: one drone flying diagonally past one trefoil, re-randomized
# (trefoil centre, scale, phase) every episode. Episodes are cut at 15 s (the expert needs ~6 s).
# Training flights take 0.15 s per plan, so a drone replans every 0.2 s: the states a round
# labels are less alike than at every 0.1 s step, for the same number of expert solves.
scenario: single_trefoil
max_time: 15.0
compute_latency: 0.15
