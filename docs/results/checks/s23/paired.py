"""Paired per-seed differences between two sets of flights (JSON lists of episode metrics, or an
``evaluate output=`` file with ``episodes``), over the seeds both flew successfully.

    python docs/results/checks/s23/paired.py A.json B.json

Prints each one's successes, then A - B in cost and its terms (mean +- one standard error),
travel time, and the cost difference as a percentage of B's mean cost on those seeds.
"""

import json
import sys

import numpy as np

TERMS = ("cost", "cost_time", "cost_final", "cost_fov", "cost_yaw", "travel_time")


def episodes(path: str) -> dict[int, dict]:
    data = json.load(open(path))
    rows = data["episodes"] if isinstance(data, dict) else data
    return {int(r["seed"]): r for r in rows}


a, b = episodes(sys.argv[1]), episodes(sys.argv[2])
both = sorted(s for s in set(a) & set(b) if a[s]["success"] == 1 and b[s]["success"] == 1)
won = [sum(r["success"] == 1 for r in x.values()) for x in (a, b)]
print(f"A {won[0]}/{len(a)}, B {won[1]}/{len(b)}; paired on {len(both)}")
for key in TERMS:
    d = np.array([a[s][key] - b[s][key] for s in both])
    print(f"  {key:12s} A - B {d.mean():+.3f} +- {d.std(ddof=1) / np.sqrt(len(d)):.3f}")
ref = np.mean([b[s]["cost"] for s in both])
d = 100 * np.array([a[s]["cost"] - b[s]["cost"] for s in both]) / ref
print(
    f"  cost A - B in % of B's mean ({ref:.2f}): {d.mean():+.1f} +- {d.std(ddof=1) / np.sqrt(len(d)):.1f} %"
)
