"""Flights of a student with the selection's clearance preference (``Repairs.clearance``).

    python docs/results/checks/s27/fly.py CELL FIRST LAST OUT.json CHECKPOINT|shipped CLEARANCE [MARGIN]

CELL as in ../s24/watch.py (``single``: paper_single's trefoil; ``1`` / ``3``: paper_multi's
exchanges, measured latency). CLEARANCE (m, 0: off) is the room the pick keeps from the predicted
obstacles where a candidate can; MARGIN (m, default unset) is ``prediction_margin``, which every
pick must keep. The checkpoint flies alone (no companion; the shipped planner has one since
these flights), everything else as the planner's defaults. Writes every episode's metrics, with
``blind``, to OUT.json and prints one line.
"""

import json
import sys

sys.path.insert(0, "docs/results/checks/s24")
from watch import env_kwargs, fly_watched, summary

from primer_il.evaluate import build_planner

cell, first, last, out, checkpoint = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
clearance = float(sys.argv[6])
margin = float(sys.argv[7]) if len(sys.argv) > 7 else None
checkpoint = None if checkpoint == "shipped" else checkpoint
planner = build_planner(
    "primer", checkpoint=checkpoint, clearance=clearance, prediction_margin=margin, companions=[]
)
res = fly_watched(planner, env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
label = f"{cell} {first}..{last - 1} {checkpoint or 'shipped'} clearance {clearance}"
print(summary(label + (f" margin {margin}" if margin is not None else ""), res), flush=True)
