"""The shipped planner with the clearance pass as fixed in ``s28``, or as ``s27`` shipped it.

    python docs/results/checks/s28/ab.py CELL FIRST LAST OUT.json fixed|s27

``s27``'s clearance pass excused a box whose *grown* copy the start was inside, so within 0.1 m
of an obstacle's inflated box it passed a pick that runs into that box as feasible.
``s27`` restores that pass here (the excused slots taken from the grown boxes), for this
comparison only. CELL as in ../s24/watch.py. Writes every episode's metrics to OUT.json and
prints one line.
"""

import json
import sys

sys.path.insert(0, "docs/results/checks/s24")
from watch import env_kwargs, fly_watched, summary

import experts.selection as selection
from primer_il.evaluate import build_planner

cell, first, last, out, variant = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
if variant not in ("fixed", "s27"):
    raise SystemExit(f"variant must be fixed or s27, got {variant!r}")
if variant == "s27":
    fixed_pick = selection._pick_snapped

    def s27_pick(scene, actions, cfg, repairs, inside):
        return fixed_pick(scene, actions, cfg, repairs, selection._slots_inside(scene, cfg))

    selection._pick_snapped = s27_pick
planner = build_planner("primer")
res = fly_watched(planner, env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(summary(f"{cell} {first}..{last - 1} shipped planner, clearance pass {variant}", res), flush=True)
