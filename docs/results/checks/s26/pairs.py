"""Each episode file paired with a reference file, by term, on the seeds both flew successfully.

    python docs/results/checks/s26/pairs.py REFERENCE.json OTHER.json [OTHER.json ...]

The files are ``primer_il.evaluate`` outputs or the check scripts' episode lists. Printed per
file: the pairs, its failures, and the mean +- standard error of its cost, of the cost's time,
final and FOV terms and of the travel time minus the reference's.
"""

import json
import sys

import numpy as np


def load(path: str) -> dict[int, dict]:
    data = json.load(open(path))
    episodes = data["episodes"] if isinstance(data, dict) else data
    return {int(e["seed"]): e for e in episodes}


ref = load(sys.argv[1])
for path in sys.argv[2:]:
    other = load(path)
    seeds = [s for s in other if s in ref and ref[s]["success"] and other[s]["success"]]
    parts = [path.split("/")[-1], f"n={len(seeds)} fail={sum(1 for e in other.values() if not e['success'])}"]
    for key in ("cost", "cost_time", "cost_final", "cost_fov", "travel_time"):
        d = np.array([other[s][key] - ref[s][key] for s in seeds])
        parts.append(f"{key.removeprefix('cost_')} {d.mean():+.2f}+-{d.std(ddof=1) / np.sqrt(len(d)):.2f}")
    print(" | ".join(parts))
