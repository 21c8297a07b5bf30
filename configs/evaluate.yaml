# python -m primer_il.evaluate [env=GROUP] [env.FIELD=...] [planner=primer|parm|parm_star] [planner.FIELD=...]
defaults:
  - evaluate_schema
  - env: single_trefoil
  - planner: primer
  - _self_
