"""One planner with two networks' candidates: the shipped policy's and CHECKPOINT's (its companion).

    python docs/results/checks/s27/union.py CELL FIRST LAST OUT.json CHECKPOINT CLEARANCE

Each due drone's candidates are both networks' (each with its mirrored ones: 24 in all), and the
shipped planner's selection, with ``clearance`` CLEARANCE (m), picks among them
(``StudentPlanner(companions=...)``; first written with the second network patched in by hand,
which flew the same episodes). CELL as in ../s24/watch.py. Writes every episode's metrics, with
``blind``, to OUT.json and prints one line.
"""

import json
import sys

sys.path.insert(0, "docs/results/checks/s24")
from watch import env_kwargs, fly_watched, summary

from primer_il.evaluate import build_planner

cell, first, last, out, checkpoint = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
clearance = float(sys.argv[6])
planner = build_planner("primer", clearance=clearance, companions=[checkpoint])
res = fly_watched(planner, env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(summary(f"{cell} {first}..{last - 1} shipped + {checkpoint} clearance {clearance}", res), flush=True)
