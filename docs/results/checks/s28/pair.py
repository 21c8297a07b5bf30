"""Two sets of the same seeds side by side: successes, and the paired cost and travel gaps over
the seeds both flew successfully (mean +- standard error).

    python docs/results/checks/s28/pair.py A.json B.json
"""

import json
import sys

import numpy as np

a, b = (json.load(open(p)) for p in sys.argv[1:3])
by_a, by_b = ({int(r["seed"]): r for r in rows} for rows in (a, b))
if set(by_a) != set(by_b):
    raise SystemExit("the two files hold different seeds")
both = [s for s in by_a if by_a[s]["success"] == 1 and by_b[s]["success"] == 1]
print(f"{sys.argv[1]}: {sum(r['success'] == 1 for r in a)}/{len(a)}, {sys.argv[2]}: "
      f"{sum(r['success'] == 1 for r in b)}/{len(b)}")  # fmt: skip
print("failed only in A:", sorted(s for s in by_a if by_a[s]["success"] < 1 <= by_b[s]["success"]))
print("failed only in B:", sorted(s for s in by_a if by_b[s]["success"] < 1 <= by_a[s]["success"]))
for key in ("cost", "travel_time"):
    d = np.array([by_b[s][key] - by_a[s][key] for s in both])
    print(f"{key} B - A over {len(d)} seeds: {d.mean():+.3f} +- {d.std(ddof=1) / np.sqrt(len(d)):.3f}")
