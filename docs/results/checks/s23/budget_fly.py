"""The shipped student with the local search at a given number of trials per round.

    python docs/results/checks/s23/budget_fly.py SAMPLES CELL FIRST LAST OUT.json

SAMPLES 0 is the search off; otherwise ``Refinement(samples=SAMPLES)`` (8 rounds, 0.2 m of
clearance). CELL as in refine_ab.py. Writes the episodes to OUT.json and prints one line.
"""

import dataclasses
import json
import sys

import numpy as np
from cells import env_kwargs  # this folder (the script's own directory is on sys.path)

from experts.refinement import Refinement
from primer_il.evaluate import build_planner
from primer_il.evaluation import fly

samples, cell, first, last, out = (
    int(sys.argv[1]),
    sys.argv[2],
    int(sys.argv[3]),
    int(sys.argv[4]),
    sys.argv[5],
)
kw = env_kwargs(cell)
planner = build_planner("primer", refine=samples > 0)
if samples:
    planner.repairs = dataclasses.replace(planner.repairs, refine=Refinement(samples=samples))
res = fly(planner, kw, range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
ok = [r for r in res if r["success"] == 1]
travel, cost = np.mean([r["travel_time"] for r in ok]), np.mean([r["cost"] for r in ok])
print(f"{samples} {cell}: {len(ok)}/{len(res)} travel {travel:.3f} cost {cost:.2f}", flush=True)
