"""A student with the FOV term of its selection circular (the default) or elliptic (rule.txt).

    python docs/results/checks/s24/student_ab.py CELL FIRST LAST cone|ellipse OUT.json [CHECKPOINT]

CELL as in watch.py (the exchanges with measured latency, as ``paper_multi`` flies them);
CHECKPOINT defaults to the shipped policy. ``ellipse`` scores the candidates with
``ExpertConfig(fov_y_deg=47)``. Writes every episode's metrics to OUT.json and prints one line.
"""

import json
import sys

from watch import env_kwargs, fly_watched, summary  # this folder (on sys.path as the script's)

from experts.config import ExpertConfig
from primer_il.evaluate import build_planner

cell, first, last, mode, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
checkpoint = sys.argv[6] if len(sys.argv) > 6 else None
if mode not in ("cone", "ellipse"):
    raise SystemExit(f"mode must be cone or ellipse, got {mode!r}")
planner = build_planner("primer", checkpoint=checkpoint, companions=[], clearance=0.0)
if mode == "ellipse":
    planner.selection_config = ExpertConfig(fov_y_deg=47.0)
res = fly_watched(planner, env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(summary(f"{cell} {first}..{last - 1} {mode} {checkpoint or 'shipped'}", res), flush=True)
