# The paper's single-obstacle case: one drone flying diagonally past one trefoil, re-randomized
# (trefoil centre, scale, phase) every episode. Episodes are cut at 15 s (the expert needs ~6 s).
scenario: single_trefoil
max_time: 15.0
