"""The shipped student with and without the selection's local search (experts.refinement).

    python docs/results/checks/s23/refine_ab.py CELL FIRST LAST on|off|on:CLEARANCE OUT.json [ENV_JSON]

CELL is ``single`` (``paper_single``'s trefoil with the env's fixed latency, 0.15 s, as in
docs/results/checks/s22/single_8000_compare.txt) or ``1`` / ``3`` (drones in ``paper_multi``'s
exchange: measured latency, deconfliction on); ENV_JSON changes env fields, e.g.
'{"track_growth": 0.6}'. ``on`` is the search of rule.txt (32 trials per round, no clearance),
``on:0.2`` that of rule2.txt (the same with 0.2 m clearance). Writes every
episode's metrics to OUT.json and prints one line: success, mean travel and cost over the
successes, failed seeds, and the median compute time of a replanning step.
"""

import dataclasses
import json
import sys

import numpy as np
from cells import env_kwargs  # this folder (the script's own directory is on sys.path)

from experts.refinement import Refinement
from primer_il.evaluate import build_planner
from primer_il.evaluation import fly

cell, first, last, mode, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
kw = env_kwargs(cell)
kw.update(json.loads(sys.argv[6]) if len(sys.argv) > 6 else {})
planner = build_planner("primer", refine=mode != "off")
if mode != "off":  # the settings of rule.txt and rule2.txt, whatever the option's defaults now are
    clearance = float(mode[3:]) if mode.startswith("on:") else 0.0
    planner.repairs = dataclasses.replace(planner.repairs, refine=Refinement(samples=32, clearance=clearance))
res = fly(planner, kw, range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
ok = [r for r in res if r["success"] == 1]
bad = [int(r["seed"]) for r in res if r["success"] < 1]
print(
    f"{cell} {first}..{last - 1} refine {mode} {sys.argv[6:]}: {len(ok)}/{len(res)} travel "
    f"{np.mean([r['travel_time'] for r in ok]):.3f} s cost {np.mean([r['cost'] for r in ok]):.2f} "
    f"compute {np.median([r['compute_time_median_ms'] for r in res]):.2f} ms failed {bad}",
    flush=True,
)
