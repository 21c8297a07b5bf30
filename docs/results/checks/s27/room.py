"""Exploratory: room around the obstacles as a soft term of the selection's score (a prototype).

    python docs/results/checks/s27/room.py CELL FIRST LAST OUT.json COMPANION|none GROW WEIGHT

Each candidate's ranking cost gets WEIGHT times its penetration (m, summed over the samples as the
collision term is) of the obstacles' boxes grown by GROW (m) beyond the selection's own. Whether
a candidate is feasible is still judged with the selection's boxes, so this changes which
feasible candidate is picked, never whether one is. The shipped policy, with COMPANION's
candidates beside its own unless ``none``. CELL as in ../s24/watch.py.
"""

import dataclasses
import json
import sys

sys.path.insert(0, "docs/results/checks/s24")
from watch import env_kwargs, fly_watched, summary

import experts.selection as selection
from primer_il.evaluate import build_planner

cell, first, last, out, companion = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
grow, weight = float(sys.argv[6]), float(sys.argv[7])
plain = selection._measure


def measure(scene, actions, cfg, between=True):
    m = plain(scene, actions, cfg, between)
    roomy = dataclasses.replace(cfg, prediction_margin=cfg.prediction_margin + grow)
    lacking = plain(scene, actions, roomy, between=False).collision
    return m._replace(cost=m.cost + weight * lacking)


selection._measure = measure
planner = build_planner("primer", companions=[] if companion == "none" else [companion], clearance=0.0)
res = fly_watched(planner, env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(summary(f"{cell} {first}..{last - 1} shipped + {companion} room {grow} x {weight}", res), flush=True)
