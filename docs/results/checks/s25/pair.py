"""Pair two sets of episode files by seed (``student_ab.py`` output): B minus A.

    python docs/results/checks/s25/pair.py LABEL A.json B.json

Cost, its terms and travel time are paired over the seeds where both succeeded (a collided
episode's cost is dominated by its final term far from the goal); blind time over all seeds.
Prints one line; +- is the standard error of the mean paired difference.
"""

import json
import sys

import numpy as np

TERMS = ("cost", "cost_time", "cost_final", "cost_fov", "travel_time")


def _by_seed(path: str) -> dict[int, dict]:
    with open(path) as f:
        return {int(r["seed"]): r for r in json.load(f)}


def _mean_se(x: list[float]) -> str:
    x = np.asarray(x)
    return f"{x.mean():+.3f} +- {x.std(ddof=1) / np.sqrt(len(x)):.3f}"


label, a_path, b_path = sys.argv[1], sys.argv[2], sys.argv[3]
a, b = _by_seed(a_path), _by_seed(b_path)
if a.keys() != b.keys():
    raise SystemExit(f"the files hold different seeds: {len(a)} and {len(b)}")
both = [s for s in a if a[s]["success"] == 1 and b[s]["success"] == 1]
parts = [f"{label}: {len(both)} pairs"]
parts += [f"{t} {_mean_se([b[s][t] - a[s][t] for s in both])}" for t in TERMS]
parts.append(f"blind {_mean_se([b[s]['blind'] - a[s]['blind'] for s in a])}")
fails_a = sum(a[s]["success"] < 1 for s in a)
fails_b = sum(b[s]["success"] < 1 for s in b)
parts.append(f"failures {fails_a} -> {fails_b}")
print("; ".join(parts))
