"""The shipped student on the single trefoil with its selection also offering each candidate
retimed only part of the way to its limits (a prototype, not in the package).

    python docs/results/checks/s22/graded_retime.py FIRST LAST [ALPHA,ALPHA...]

Without ALPHA the planner is the shipped one. With it, besides the usual copy retimed by the
candidate's peak ratio r (sped up to the limits when r < 1), the selection is offered copies
retimed by r**ALPHA for each ALPHA where r < 1. Prints success, mean travel and cost.
"""

import sys

import numpy as np

import experts.selection as sel
from primer_il.evaluate import build_planner
from primer_il.evaluation import fly

first, last = int(sys.argv[1]), int(sys.argv[2])
alphas = [float(a) for a in sys.argv[3].split(",")] if len(sys.argv) > 3 else []
plain = sel.retimed


def graded(actions, factor, shrink=False):
    parts = [plain(actions, factor, shrink)]
    parts += [plain(actions, np.where(factor < 1.0, factor**a, factor), shrink) for a in alphas]
    return np.concatenate(parts)


if alphas:
    sel.retimed = graded
kw = dict(scenario="single_trefoil", max_time=30.0, compute_latency=0.15)
res = fly(build_planner("primer"), kw, range(first, last))
ok = [r for r in res if r["success"]]
print(
    f"alphas {alphas}: {len(ok)}/{len(res)}, travel {np.mean([r['travel_time'] for r in ok]):.3f} s, "
    f"cost {np.mean([r['cost'] for r in ok]):.2f}"
)
