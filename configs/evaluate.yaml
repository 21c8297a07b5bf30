# python -m primer_il.evaluate checkpoint=PATH [planner=primer|parm|parm_star] [scenario=...] ...
defaults:
  - evaluate_schema
  - _self_
